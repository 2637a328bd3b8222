# @package _global_
# The trap-size law (docs/studies/): ES, QE-ES, E-ES and the entropy QE-ES × the deceptive point robot with
# traps from the paper's proportions (width / reach 3/35 ≈ 0.086) to one as wide as the first point trap
# (0.7), opening and depth as the paper's × 10 seeds, P = 1,000, 200 generations: 160 runs, with
#   python train.py -m +experiment=trap_sweep hydra/launcher=joblib hydra.launcher.n_jobs=2 hydra.sweep.dir=multirun/trap_sweep
#   python -m qe.analysis.report multirun/trap_sweep --by env.task.make_env.trap.width
defaults:
  - override /env: deceptive_point
  - override /scale: laptop
  - override /logger: local
progress: false
env:
  task:
    make_env:
      dynamics: clamped_unicycle  # the robot this study was measured on (the configs' is soft_reversing_unicycle: docs/studies/fall-back.md)
    batch_size: 1005      # every episode of a generation in one wave (one worker per job); changes the speed only
hydra:
  sweep:
    subdir: ${hydra.job.num}_${objective.name}_w${env.task.make_env.trap.width}_s${seed}
  sweeper:
    params:
      objective: es,quality_evolvability,evolvability,quality_entropy_evolvability
      env.task.make_env.trap.width: 0.0857143,0.2,0.4,0.7
      seed: range(10)
