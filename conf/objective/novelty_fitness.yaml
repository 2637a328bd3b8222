# NSR-ES (Conti et al. 2018): the mean of the centered ranks of fitness and novelty.
name: novelty_fitness
agents: 5                 # Conti et al.'s M agents: each generation one, chosen by novelty, is updated
objectives:
  fitness:
    _target_: objectives.Fitness
  novelty:
    _target_: objectives.Novelty
    k: 10
    archive_add: center
ranker:
  _target_: qe.rankers.WeightedRanker
  weights: [0.5, 0.5]
