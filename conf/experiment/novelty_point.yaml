# @package _global_
# Novelty beside evolvability on the deceptive point robot (docs/studies/): ES, QE-ES and
# Conti et al.'s NS-ES, NSR-ES and NSRA-ES (M = 5 agents each) × 10 seeds at the laptop scale (P = 1,000,
# 200 generations, σ 0.02), the settings of the ES / QE-ES precondition study. 50 runs, with
#   python train.py -m +experiment=novelty_point hydra/launcher=joblib hydra.launcher.n_jobs=2 hydra.sweep.dir=multirun/novelty_point
#   python -m qe.analysis.report multirun/novelty_point
# (the quality-novelty variants are one override away: objective=quality_novelty,quality_evolvability_novelty).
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
  sweeper:
    params:
      objective: es,quality_evolvability,novelty,novelty_fitness,novelty_fitness_adaptive
      seed: range(10)
