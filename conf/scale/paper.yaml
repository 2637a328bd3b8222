# @package _global_
# The paper's settings: P = 10,000, σ = 0.02, Adam lr 0.01, L2 0.005, mirrored sampling,
# centered ranks; Ant 200 and Humanoid 800 generations (each env config's `paper_generations`).
population: 10000
generations: ${env.paper_generations}
sigma: 0.02
mirrored: true
optimizer:
  lr: 0.01
  weight_decay: 0.005
