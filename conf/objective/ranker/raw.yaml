# One objective, its scores used directly as utilities (the E-ES code's MaxEnt weights).
_target_: qe.algorithm.rankers.ScalarRanker
mode: raw
