# ES (Salimans et al. 2017): fitness, centered ranks.
name: es
objectives:
  fitness:
    _target_: objectives.Fitness
ranker:
  _target_: qe.rankers.ScalarRanker
  mode: centered_ranks
