# @package _global_
# Novelty beside evolvability on the deceptive Ant, as far as 2 cores allow (docs/studies/):
# ES, QE-ES and Conti et al.'s NS-ES, NSR-ES and NSRA-ES (M = 5 agents each) × 3 seeds; P = 100, σ 0.02,
# 30 generations, episodes cut at 400 steps (6.6 s; falls still end them), every generation's offspring
# kept (output.population_every=1) for the spread of their final positions. 15 runs of about 1.2 M env
# steps each, with
#   python train.py -m +experiment=novelty_ant hydra/launcher=joblib hydra.launcher.n_jobs=2 hydra.sweep.dir=multirun/novelty_ant
#   python -m qe.analysis.report multirun/novelty_ant
defaults:
  - override /env: deceptive_ant
  - override /logger: local
population: 100
generations: 30
progress: false
output:
  population_every: 1
env:
  task:
    max_steps: 400
hydra:
  sweeper:
    params:
      objective: es,quality_evolvability,novelty,novelty_fitness,novelty_fitness_adaptive
      seed: range(3)
