# @package _global_
# An archive of policies beside one search distribution (docs/studies/map-elites.md): ES, QE-ES, NS-ES
# (M = 5 agents), ME-ES explore, exploit and explore-exploit, and ME-QE-ES × the paper's trap and the
# trap-size sweep's widest (width / reach 0.7) × 10 seeds, P = 1,000, 200 generations (20 parents of 10
# ES generations for the ME methods), every centre measured over ME-ES's 30 episodes. 140 runs, with
#   python train.py -m +experiment=map_elites_point hydra/launcher=joblib hydra.launcher.n_jobs=2 hydra.sweep.dir=multirun/map_elites_point
#   python -m qe.analysis.report multirun/map_elites_point --by env.task.make_env.trap.width
defaults:
  - override /env: deceptive_point
  - override /scale: laptop
  - override /logger: local
progress: false
center_episodes: 30       # ME-ES's code's 30 noiseless episodes of each centre, for every method alike
env:
  task:
    batch_size: 1030      # a generation's offspring and centre episodes in one wave (one worker per job); changes the speed only
hydra:
  sweep:
    subdir: ${hydra.job.num}_${objective.name}_w${env.task.make_env.trap.width}_s${seed}
  sweeper:
    params:
      objective: es,quality_evolvability,novelty,me_es_explore,me_es_exploit,me_es_explore_exploit,me_qe_es
      env.task.make_env.trap.width: 0.0857143,0.7
      seed: range(10)
