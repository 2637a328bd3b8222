# Quality novelty: fitness and novelty, NSGA-II ranking (the QE authors' later code, "quality_innovation").
name: quality_novelty
agents: 1                 # meta-population M (Conti et al.); > 1 needs an objective named novelty
objectives:
  fitness:
    _target_: objectives.Fitness
  novelty:
    _target_: objectives.Novelty
    k: 10
    archive_add: center
ranker:
  _target_: qe.rankers.NSGA2Ranker
  normalization: population
