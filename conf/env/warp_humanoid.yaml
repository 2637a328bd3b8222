# Humanoid on MuJoCo Warp (qe.envs.warp, the [gpu] extra): gymnasium's Humanoid-v5 as env=mujoco_humanoid
# but with the Newton solver (MuJoCo Warp has no PGS), its K episodes the K worlds of one mujoco_warp.Data.
# fitness = final centre-of-mass x, BC = its final (x, y).
defaults:
  - /base/mujoco@_here_
  - _self_
name: warp_humanoid
id: qe/MujocoHumanoid-v0
paper_generations: 800
task:
  make_env:
    _target_: qe.envs.warp.make_warp_env
    device: cpu         # the warp device: cuda:0, or cuda:local_rank (one GPU per torchrun rank)
  batch_size: 16        # the worlds; on a GPU thousands (env.task.batch_size=4096)
