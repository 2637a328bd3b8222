# Humanoid on MuJoCo Warp (qe.envs.warp, the [gpu] extra): gymnasium's Humanoid-v5 as env=mujoco_humanoid
# but with the Newton solver (MuJoCo Warp has no PGS), its K episodes the K worlds of one mujoco_warp.Data.
# fitness = final centre-of-mass x, BC = its final (x, y).
defaults:
  - /base/warp@_here_
  - _self_
name: warp_humanoid
id: qe/MujocoHumanoid-v0
paper_generations: 800
