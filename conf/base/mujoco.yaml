# Shared by the MuJoCo robot envs (env/mujoco_ant.yaml and the others; `pip install -e '.[mujoco]'`):
# gymnasium's Ant-v5 and Humanoid-v5 with the paper's task semantics (qe.envs.mujoco.MujocoTask), K copies
# stepped behind one TorchRL env, with the paper's 2 × 256 tanh policy. gymnasium.make gets env.kwargs
# (+env.kwargs.terminate_when_unhealthy=false).
defaults:
  - /archive@archive: grid   # the archive over the BC (conf/archive/: grid or cvt)
  - _self_
kwargs:
  gymnasium_step: false   # true: gymnasium's own step (the same numbers as the in-place step, slower)
info_keys: [fitness, bc]
task:
  _target_: qe.evaluation.tasks.EnvTask
  make_env:
    _target_: qe.evaluation.tasks.make_gym_env
    _partial_: true
    env_id: ${env.id}
    info_keys: ${env.info_keys}
    gym_kwargs: ${env.kwargs}
  max_steps: 1000         # gymnasium's own time limit (1000 steps) ends episodes at the same step
  batch_size: auto        # K, the envs one worker steps together: auto times each of auto_sizes at start-up
  auto_sizes: [1, 2, 4, 8]
  calibration_steps: 300  # env steps per size and round
  calibration_rounds: 4   # each size's rate is the best of its rounds, the sizes' order rotated per round
  calibration_tolerance: 0.05  # the smallest size within 5% of the fastest (the timing noise of a shared core)
  obs_record_prob: 0.01
  obs_norm: ${obs_norm}     # the running observation statistics' clip and min_var (top-level obs_norm)
  extra_keys: []
  policy:
    hidden: [256, 256]
    activation: tanh
    output_init_scale: 1.0    # torch.nn.Linear's initialisation for every layer (as the QE-ES code)
