# @package _global_
# The trap-size law (docs/results.md): ES, QE-ES, E-ES and the entropy QE-ES × the deceptive point robot with
# traps from the paper's proportions (width / reach 3/35 ≈ 0.086) to one as wide as the first point trap
# (0.7), opening and depth as the paper's × 10 seeds, P = 1,000, 200 generations. 1.5–5 min a run on one
# core: 160 runs, about 3–4 hours on 2 cores (measured: 113 min for ES + QE-ES and 115 for the other two
# before issue 15's faster loop; after it ES + QE-ES at the three wider traps, 60 runs, 50 min, and the
# entropy QE-ES, 40 runs, 29 min) with
#   python train.py -m +experiment=trap_sweep hydra/launcher=joblib hydra.launcher.n_jobs=2 hydra.sweep.dir=multirun/trap_sweep
#   python -m qe.report multirun/trap_sweep
defaults:
  - override /env: deceptive_point
  - override /scale: laptop
  - override /logger: local
progress: false
env:
  task:
    batch_size: 1005      # P + 5 centre episodes in one wave (one worker per job); changes the speed only
hydra:
  sweep:
    subdir: ${hydra.job.num}_${objective.name}_w${env.task.make_env.trap.width}_s${seed}
  sweeper:
    params:
      objective: es,quality_evolvability,evolvability,quality_entropy_evolvability
      env.task.make_env.trap.width: 0.0857143,0.2,0.4,0.7
      seed: range(10)
