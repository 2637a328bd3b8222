# Quality Evolvability ES (QE-ES): fitness and variance evolvability, NSGA-II ranking
# (fronts, then crowding; crowding normalised over the population as in the QE-ES code).
name: quality_evolvability
agents: 1                 # meta-population M (Conti et al.); > 1 needs an objective named novelty
objectives:
  fitness:
    _target_: objectives.Fitness
  evolvability:
    _target_: objectives.VarianceEvolvability
    centered_bc_ranks: false
ranker:
  _target_: qe.rankers.NSGA2Ranker
  normalization: population
