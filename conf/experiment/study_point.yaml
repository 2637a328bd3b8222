# @package _global_
# Point-robot study (docs/studies/): ES, E-ES, QE-ES × point, directional, deceptive × 10 seeds at the
# laptop scale (P = 1,000, 200 generations, σ 0.02), 90 runs, with
#   python train.py -m +experiment=study_point hydra/launcher=joblib hydra.launcher.n_jobs=2 hydra.sweep.dir=multirun/study_point
defaults:
  - override /scale: laptop
  - override /logger: local
progress: false
env:
  task:
    make_env:
      dynamics: clamped_unicycle  # the robot this study was measured on (the configs' is soft_reversing_unicycle: docs/studies/fall-back.md)
    batch_size: 1005      # every episode of a generation in one wave (one worker per job); changes the speed only
hydra:
  sweeper:
    params:
      objective: es,evolvability,quality_evolvability
      env: point,directional_point,deceptive_point
      seed: range(10)
