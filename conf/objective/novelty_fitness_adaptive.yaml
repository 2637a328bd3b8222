# NSRA-ES (Conti et al. 2018): w · ranks(fitness) + (1 − w) · ranks(novelty), w starting at 1 and moving
# towards novelty by delta after `patience` generations without a better centre fitness, back on improvement.
name: novelty_fitness_adaptive
agents: 5                 # Conti et al.'s M agents: each generation one, chosen by novelty, is updated
objectives:
  fitness:
    _target_: objectives.Fitness
  novelty:
    _target_: objectives.Novelty
    k: 10
    archive_add: center
ranker:
  _target_: qe.rankers.AdaptiveWeightedRanker
  delta: 0.05
  patience: 10
  initial_weight: 1.0
