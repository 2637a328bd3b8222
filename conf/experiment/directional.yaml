# @package _global_
# The directional claim on the configs' robot (docs/studies/fall-back.md): ES and QE-ES × 10 seeds on the
# directional point robot at the paper's proportions, P = 1,000, 200 generations, with
#   python train.py -m +experiment=directional hydra/launcher=joblib hydra.launcher.n_jobs=2 hydra.sweep.dir=multirun/directional_reversing
# and continued to the paper's Humanoid budget by the same command with generations=800 (a resume).
defaults:
  - override /env: directional_point
  - override /scale: laptop
  - override /logger: local
progress: false
env:
  task:
    batch_size: 1005      # every episode of a generation in one wave (one worker per job); changes the speed only
hydra:
  sweeper:
    params:
      objective: es,quality_evolvability
      seed: range(10)
