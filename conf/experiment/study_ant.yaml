# @package _global_
# Reduced study, Ant (docs/studies/): ES, E-ES, QE-ES × Ant, directional, deceptive × 5 seeds;
# P = 100, 40 generations, episodes cut at 200 steps (3.3 s): about 35M env steps in all (1.8% of one
# paper run's env steps). Run with
#   python train.py -m +experiment=study_ant hydra/launcher=joblib hydra.launcher.n_jobs=2
defaults:
  - override /logger: local
population: 100
generations: 40
progress: false
env:
  task:
    max_steps: 200
    batch_size: 13
hydra:
  sweeper:
    params:
      objective: es,evolvability,quality_evolvability
      env: ant,directional_ant,deceptive_ant
      seed: range(5)
