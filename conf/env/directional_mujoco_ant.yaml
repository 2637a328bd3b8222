# Directional MuJoCo Ant: one of 8 directions per episode (+2 observations); fitness = final (x, y) · direction.
defaults:
  - /base/mujoco@_here_
  - _self_
name: directional_mujoco_ant
id: qe/DirectionalMujocoAnt-v0
paper_generations: 200
