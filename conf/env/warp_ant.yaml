# Ant on MuJoCo Warp (qe.envs.warp, the [gpu] extra): gymnasium's Ant-v5 as env=mujoco_ant, its K episodes the
# K worlds of one mujoco_warp.Data. fitness = final torso x, BC = final torso (x, y).
defaults:
  - /base/mujoco@_here_
  - _self_
name: warp_ant
id: qe/MujocoAnt-v0
paper_generations: 200
task:
  make_env:
    _target_: qe.envs.warp.make_warp_env
    device: cpu         # the warp device: cuda:0, or cuda:local_rank (one GPU per torchrun rank)
  batch_size: 16        # the worlds; on a GPU thousands (env.task.batch_size=4096)
