# @package _global_
# Do the PyBullet robots reach the clip's flat region (docs/studies/fall-back.md)? ES and QE-ES × the
# deceptive Ant and Humanoid × 3 seeds at the Ant study's budget (P = 100, 40 generations, 200-step
# episodes), each episode reporting the share of its steps on which every actuator's action was past ±1
# (all_saturated) and the share of actuator-steps past ±1 (saturated), with
#   python train.py -m +experiment=saturation hydra/launcher=joblib hydra.launcher.n_jobs=2 hydra.sweep.dir=multirun/saturation
defaults:
  - override /logger: local
population: 100
generations: 40
progress: false
env:
  info_keys: [fitness, bc, escaped, all_saturated, saturated]
  task:
    make_env:
      diagnostics: true
    max_steps: 200
    batch_size: 13
    extra_keys: [escaped, all_saturated, saturated]
hydra:
  sweeper:
    params:
      objective: es,quality_evolvability
      env: deceptive_ant,deceptive_humanoid
      seed: range(3)
