# Ant (pybullet MJCF), SPEC §2: fitness = final torso x, BC = final torso (x, y).
defaults:
  - /base/walker@_here_
  - _self_
name: ant
id: qe/Ant-v0
paper_generations: 200
