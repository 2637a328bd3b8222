# A training run: a method (objective), a task (env) and a strategy, composed from the groups below;
# `python train.py --help` lists every group's options. Every key below reaches a part that checks it.
defaults:
  - strategy: es                      # how offspring are drawn and the centre moved (a method may choose its own)
  - objective: quality_evolvability   # the method: its objectives and their ranker
  - env: deceptive_point              # the task (robots, point robots, a function, any gymnasium id)
  - optimizer: adam                   # the step the centre takes along the ES gradient
  - logger: wandb                     # the tracker (wandb runs offline unless logger.mode=online)
  - scale: laptop                     # sets population and generations
  - _self_
  # Chosen on the command line beside the groups above (`python train.py --help` lists them too):
  #   +experiment=NAME                           # a preset sweep (run with -m), the paper's grids and the studies
  #   archive@env.archive=NAME                   # the task's archive over the BC (its env chooses grid)
  #   objective/ranker@objective.ranker=NAME     # how the objectives' scores become utilities (its method chooses)

seed: 0                   # the run's randomness: θ0, the offspring drawn, every episode
population: ???           # offspring per generation (set by scale)
generations: ???          # generations to run (set by scale)
sigma: 0.02               # the noise's standard deviation σ (the paper's)
mirrored: true            # θ_i = μ ± σ ε_j: P/2 noise vectors and their negatives
center_episodes: 5        # noiseless episodes measuring each centre: center_fitness, novelty
workers: auto             # evaluation processes (a gloo group on this machine); auto = every core
worker_timeout_s: 600     # a rank silent or stuck this long ends the run, named in one line
resume: auto              # auto: continue if the run directory holds a checkpoint | true: must | false: refuse one | other_code: must, and continue one that other code wrote
progress: true            # progress bar
portable: false           # true: the AVX2 kernels on every CPU, so a seed gives the same numbers on any x86-64 machine with AVX2 (command line only)

noise:                    # the Gaussian noise the perturbations are read from, in every process
  _target_: qe.algorithm.noise.NoiseTable
  size: 10000000          # float32 values (40 MB), rebuilt from `seed` by every process
  seed: 42

obs_norm:                 # running observation statistics (OpenAI ES / E-ES)
  clip: 5.0
  min_var: 0.01

qd:                       # every run's QD measures: its measured centres' archive (env.archive)
  heatmap_every: 50       # its heatmap every this many generations and the last (archive/gen_NNNNN.png, and W&B); 0: none

output:                   # what the run directory keeps besides metrics.jsonl and checkpoint.pt
  population_every: 10    # offspring fitness/BC snapshots (population/*.npz); the last generation always
  histogram: true         # final_positions.png: 2-D histogram of the last generation's final (x, y)
  keep_checkpoints: 3     # checkpoints/gen_NNNNN.pt: the last few, as hard links of checkpoint.pt

hydra:
  help:
    app_name: train.py
    template: ${qe_help:}   # the text of --help, made by qe.run.usage from these files' own comments
    header: "QE-ES ${qe_version:}: Evolution Strategies that select for evolvability (python train.py key=value ...)"
  output_subdir: null     # .hydra/ is written by the app once the run is accepted (a refused command changes nothing)
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${objective.name}_${env.name}_s${seed}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}_${objective.name}_${env.name}_s${seed}
  job:
    chdir: false
  job_logging:
    loggers:
      OpenGL:               # PyOpenGL (loaded with mujoco, which TorchRL imports) logs at INFO on import: kept
        level: WARNING      # out of cli.log, which a refused command must leave as it was
