# NSRA-ES: w · ranks(fitness) + (1 − w) · ranks(novelty), w starting at 1 and moving towards novelty by
# delta after `patience` generations without a better centre fitness, back on improvement (the public
# NSRA-ES implementations' values; the paper's own were not available to check).
_target_: qe.algorithm.rankers.AdaptiveWeightedRanker
delta: 0.05
patience: 10
initial_weight: 1.0
