# Directional MuJoCo Humanoid: one of 8 directions per episode (+2 observations); fitness = final (x, y) · direction.
defaults:
  - /base/mujoco@_here_
  - _self_
name: directional_mujoco_humanoid
id: qe/DirectionalMujocoHumanoid-v0
paper_generations: 800
