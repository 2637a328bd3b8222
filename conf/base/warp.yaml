# Shared by the MuJoCo Warp envs (env/warp_ant.yaml and the others; `pip install -e '.[gpu]'`): the MuJoCo
# robots' tasks (qe.envs.mujoco.MujocoTask's semantics) as N worlds of one mujoco_warp.Data on one device,
# the paper's 2 × 256 tanh policies evaluated there too, N at once (qe.evaluation.tasks.DeviceEnvTask).
defaults:
  - /archive@archive: grid   # the archive over the BC (conf/archive/: grid or cvt)
  - _self_
kwargs: {}                # gymnasium.make's keyword arguments for the task (+env.kwargs.terminate_when_unhealthy=false)
info_keys: [fitness, bc]
task:
  _target_: qe.evaluation.tasks.DeviceEnvTask
  make_env:
    _target_: qe.envs.warp.make_warp_env
    _partial_: true
    env_id: ${env.id}
    info_keys: ${env.info_keys}
    gym_kwargs: ${env.kwargs}
    device: cpu           # the device: cuda:0, or cuda:local_rank (one GPU per torchrun rank); cpu for checks
    nconmax: 64           # the contacts allocated a world, and the constraint rows: a wave whose worlds
    njmax: 256            # outgrow them stops with a line saying so (MuJoCo Warp would drop the excess)
  max_steps: 1000         # gymnasium's own time limit (1000 steps) ends episodes at the same step
  batch_size: 16          # N, the worlds a wave of episodes runs in; on a GPU thousands (env.task.batch_size=4096)
  obs_record_prob: 0.01
  obs_norm: ${obs_norm}     # the running observation statistics' clip and min_var (top-level obs_norm)
  extra_keys: []
  policy:
    hidden: [256, 256]
    activation: tanh
    output_init_scale: 1.0    # torch.nn.Linear's initialisation for every layer (as the QE-ES code)
