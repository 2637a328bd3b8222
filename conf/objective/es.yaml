# ES (Salimans et al. 2017): fitness, centered ranks.
name: es
agents: 1                 # meta-population M (Conti et al.); > 1 needs an objective named novelty
objectives:
  fitness:
    _target_: objectives.Fitness
ranker:
  _target_: qe.rankers.ScalarRanker
  mode: centered_ranks
