# Deceptive Humanoid: a U-shaped trap of static boxes open towards the start; reports `escaped`.
defaults:
  - /base/walker@_here_
  - _self_
name: deceptive_humanoid
id: qe/DeceptiveHumanoid-v0
paper_generations: 800
info_keys: [fitness, bc, escaped]
task:
  extra_keys: [escaped]
