# Directional Ant: one of 8 directions per episode (+2 observations); fitness = final (x, y) · direction.
defaults:
  - /base/walker@_here_
  - _self_
name: directional_ant
id: qe/DirectionalAnt-v0
paper_generations: 200
