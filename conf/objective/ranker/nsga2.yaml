# QE-ES: NSGA-II fronts, then crowding distance (normalised over the population, as in the QE-ES code).
_target_: qe.algorithm.rankers.NSGA2Ranker
normalization: population   # population (the QE-ES code's) | front (textbook NSGA-II): the range crowding distances are divided by
crowding: true              # false: each front ordered by index alone (an ablation of the crowding order)
