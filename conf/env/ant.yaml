# Ant (pybullet MJCF, envs/bullet/): fitness = final torso x, BC = final torso (x, y).
defaults:
  - /base/walker@_here_
  - _self_
name: ant
id: qe/Ant-v0
paper_generations: 200
