# @package _global_
# The replication's sensitivity arms (docs/studies/replication.md, pre-registered): ES and QE-ES on every
# other robot the code offers (envs/point/dynamics.py), at the paper's trap, P = 1,000, 200 generations, σ 0.02,
# fresh seeds 1000–1009. The configs' robot (soft_reversing_unicycle) is the main arms' seeds 1000–1009,
# not run again. 80 runs, with
#   python train.py -m +experiment=replication_variants hydra/launcher=joblib hydra.launcher.n_jobs=2 hydra.sweep.dir=multirun/replication_variants
#   python -m docs.studies.replication --runs multirun/replication_variants --table variants
defaults:
  - override /env: deceptive_point
  - override /scale: laptop
  - override /logger: local
progress: false
env:
  task:
    batch_size: 1005      # every episode of a generation in one wave (one worker per job); changes the speed only
hydra:
  sweep:
    subdir: ${hydra.job.num}_${objective.name}_${env.task.make_env.dynamics}_s${seed}
  sweeper:
    params:
      objective: es,quality_evolvability
      env.task.make_env.dynamics: clamped_unicycle,unicycle,reversing_unicycle,velocity
      seed: range(1000,1010)
