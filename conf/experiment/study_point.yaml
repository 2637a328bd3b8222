# @package _global_
# Reduced study, point robot (docs/results.md): ES, E-ES, QE-ES × point, directional, deceptive × 5 seeds
# at the laptop scale (P = 1,000, 200 generations, σ 0.02): 27 minutes on 2 cores with
#   python train.py -m +experiment=study_point hydra/launcher=joblib hydra.launcher.n_jobs=2
defaults:
  - override /scale: laptop
  - override /logger: local
progress: false
hydra:
  sweeper:
    params:
      objective: es,evolvability,quality_evolvability
      env: point,directional_point,deceptive_point
      seed: range(5)
