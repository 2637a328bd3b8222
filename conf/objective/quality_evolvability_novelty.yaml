# Quality evolvability novelty: fitness, variance evolvability and novelty, NSGA-II ranking (the QE authors'
# later code, "quality_evo_var_innovation").
name: quality_evolvability_novelty
agents: 1                 # meta-population M (Conti et al.); > 1 needs an objective named novelty
objectives:
  fitness:
    _target_: objectives.Fitness
  evolvability:
    _target_: objectives.VarianceEvolvability
    centered_bc_ranks: false
  novelty:
    _target_: objectives.Novelty
    k: 10
    archive_add: center
ranker:
  _target_: qe.rankers.NSGA2Ranker
  normalization: population
