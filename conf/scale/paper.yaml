# @package _global_
# The paper's scale: P = 10,000 and each env's own generations (its `paper_generations`: Ant 200,
# Humanoid 800); σ = 0.02, mirrored sampling, Adam lr 0.01 and L2 0.005 are the paper's at every scale.
population: 10000
generations: ${env.paper_generations}
