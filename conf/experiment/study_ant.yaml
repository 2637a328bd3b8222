# @package _global_
# Reduced study, Ant (docs/results.md): ES, E-ES, QE-ES × Ant, directional, deceptive × 5 seeds;
# P = 50, 10 generations, episodes cut at 200 steps (3.3 s): 4.0M env steps in all, 16 minutes on 2 cores
# (0.2% of one paper run's). A 2-hour study: population=100 generations=37 (about 7.5× the steps). Run with
#   python train.py -m +experiment=study_ant hydra/launcher=joblib hydra.launcher.n_jobs=2
defaults:
  - override /logger: local
population: 50
generations: 10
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
