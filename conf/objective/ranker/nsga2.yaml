# QE-ES: NSGA-II fronts, then crowding distance (normalised over the population, as in the QE-ES code).
_target_: qe.algorithm.rankers.NSGA2Ranker
normalization: population
