# @package _global_
# Why QE-ES falls back (docs/studies/fall-back.md): ES and QE-ES × 10 seeds at the paper's proportions,
# P = 1,000, 200 generations, every generation's population kept with its utilities and noise, and the
# point robot's measures of escape and of its flat regions, with
#   python train.py -m +experiment=fall_back hydra/launcher=joblib hydra.launcher.n_jobs=2 hydra.sweep.dir=multirun/fall_back
#   python -m docs.studies.fall_back multirun/fall_back --out docs/results/fall_back
defaults:
  - override /env: deceptive_point
  - override /scale: laptop
  - override /logger: local
progress: false
output:
  population_every: 1
env:
  task:
    make_env:
      diagnostics: true   # the robot's distance, outside and saturation shares (extra_keys below)
    batch_size: 1005      # every episode of a generation in one wave (one worker per job); changes the speed only
    extra_keys: [escaped, outside, distance, throttle_saturated, steer_saturated, at_rest]
hydra:
  sweeper:
    params:
      objective: es,quality_evolvability
      seed: range(10)
