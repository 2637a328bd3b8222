# Directional Ant on MuJoCo Warp (env=directional_mujoco_ant's task): one of 8 directions per episode
# (+2 observations); fitness = final (x, y) · direction.
defaults:
  - /base/warp@_here_
  - _self_
name: directional_warp_ant
id: qe/DirectionalMujocoAnt-v0
paper_generations: 200
