# Any gymnasium env through TorchRL's GymEnv wrapper, one episode at a time: env.id=<gymnasium id>.
# The env must report `fitness` and `bc` in its info; list further per-episode keys in info_keys.
name: gym
id: qe/DeceptivePoint-v0
info_keys: [fitness, bc, escaped]
paper_generations: 200
task:
  _target_: qe.evaluation.tasks.EnvTask
  make_env:
    _target_: qe.evaluation.tasks.make_torchrl_gym_env
    _partial_: true
    env_id: ${env.id}
    info_keys: ${env.info_keys}
  max_steps: 1000         # cap; the env's own time limit ends episodes first
  batch_size: 1
  obs_record_prob: 0.01
  obs_norm: ${obs_norm}     # the running observation statistics' clip and min_var (top-level obs_norm)
  extra_keys: [escaped]
  policy:
    hidden: [32, 32]
    activation: tanh
    output_init_scale: 1.0
