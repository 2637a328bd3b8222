# Deceptive MuJoCo Humanoid: Conti et al.'s U-shaped trap (three static boxes added to Humanoid-v5's model,
# open towards the start); fitness = final centre-of-mass x, BC = its final (x, y); reports `escaped`.
defaults:
  - /base/mujoco@_here_
  - _self_
name: deceptive_mujoco_humanoid
id: qe/DeceptiveMujocoHumanoid-v0
paper_generations: 800
info_keys: [fitness, bc, escaped]
task:
  extra_keys: [escaped]
