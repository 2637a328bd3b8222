# Deceptive Humanoid on MuJoCo Warp (env=deceptive_mujoco_humanoid's task, the Newton solver): Conti
# et al.'s trap; fitness = final centre-of-mass x, BC = its final (x, y); reports `escaped`.
defaults:
  - /base/warp@_here_
  - _self_
name: deceptive_warp_humanoid
id: qe/DeceptiveMujocoHumanoid-v0
paper_generations: 800
info_keys: [fitness, bc, escaped]
task:
  extra_keys: [escaped]
