# Ant on MuJoCo Warp (qe.envs.warp, the [gpu] extra): gymnasium's Ant-v5 as env=mujoco_ant, its K episodes the
# K worlds of one mujoco_warp.Data. fitness = final torso x, BC = final torso (x, y).
defaults:
  - /base/warp@_here_
  - _self_
name: warp_ant
id: qe/MujocoAnt-v0
paper_generations: 200
