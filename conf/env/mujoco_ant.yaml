# Ant (gymnasium's MuJoCo Ant-v5): fitness = final torso x, BC = final torso (x, y).
defaults:
  - /base/mujoco@_here_
  - _self_
name: mujoco_ant
id: qe/MujocoAnt-v0
paper_generations: 200
