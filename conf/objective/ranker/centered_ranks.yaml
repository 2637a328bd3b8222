# One objective, centered ranks over all P offspring jointly.
_target_: qe.algorithm.rankers.ScalarRanker
mode: centered_ranks
