# Humanoid (gymnasium's MuJoCo Humanoid-v5): fitness = final centre-of-mass x, BC = its final (x, y).
defaults:
  - /base/mujoco@_here_
  - _self_
name: mujoco_humanoid
id: qe/MujocoHumanoid-v0
paper_generations: 800
