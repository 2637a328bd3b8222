# Evolvability ES, variance ("MaxVar"): rank EVO_i = Σ_d (BC_i,d − mean BC_d)², as in the QE-ES paper's
# algorithm. The E-ES code's variant: objective.objectives.evolvability.centered_bc_ranks=true
# objective.ranker.mode=raw (Σ_d r̃_i,d² of per-dimension BC ranks, used directly as utilities).
name: evolvability
agents: 1                 # meta-population M (Conti et al.); > 1 needs an objective named novelty
objectives:
  evolvability:
    _target_: objectives.VarianceEvolvability
    centered_bc_ranks: false
ranker:
  _target_: qe.rankers.ScalarRanker
  mode: centered_ranks
