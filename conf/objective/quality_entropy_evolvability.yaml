# QE-ES with the entropy form of evolvability: fitness and the MaxEnt weights, NSGA-II ranking.
name: quality_entropy_evolvability
agents: 1                 # meta-population M (Conti et al.); > 1 needs an objective named novelty
objectives:
  fitness:
    _target_: objectives.Fitness
  entropy_evolvability:
    _target_: objectives.EntropyEvolvability
    bandwidth: 1.0
ranker:
  _target_: qe.rankers.NSGA2Ranker
  normalization: population
