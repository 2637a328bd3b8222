# Deceptive Ant: a U-shaped trap of static boxes open towards the start; reports `escaped`.
defaults:
  - /base/walker@_here_
  - _self_
name: deceptive_ant
id: qe/DeceptiveAnt-v0
paper_generations: 200
info_keys: [fitness, bc, escaped]
task:
  extra_keys: [escaped]
