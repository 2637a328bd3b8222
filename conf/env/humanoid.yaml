# Humanoid (pybullet MJCF, envs/bullet/): fitness = final torso x, BC = final torso (x, y).
defaults:
  - /base/walker@_here_
  - _self_
name: humanoid
id: qe/Humanoid-v0
paper_generations: 800
