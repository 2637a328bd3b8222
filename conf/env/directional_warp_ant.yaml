# Directional Ant on MuJoCo Warp (env=directional_mujoco_ant's task): one of 8 directions per episode
# (+2 observations); fitness = final (x, y) · direction.
defaults:
  - /base/mujoco@_here_
  - _self_
name: directional_warp_ant
id: qe/DirectionalMujocoAnt-v0
paper_generations: 200
task:
  make_env:
    _target_: qe.envs.warp.make_warp_env
    device: cpu         # the warp device: cuda:0, or cuda:local_rank (one GPU per torchrun rank)
  batch_size: 16        # the worlds; on a GPU thousands (env.task.batch_size=4096)
