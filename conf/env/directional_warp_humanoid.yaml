# Directional Humanoid on MuJoCo Warp (env=directional_mujoco_humanoid's task, the Newton solver):
# fitness = final centre-of-mass (x, y) · direction.
defaults:
  - /base/warp@_here_
  - _self_
name: directional_warp_humanoid
id: qe/DirectionalMujocoHumanoid-v0
paper_generations: 800
