# NSR-ES: the mean of the objectives' centered ranks.
_target_: qe.algorithm.rankers.WeightedRanker
weights: [0.5, 0.5]
