# Evolvability ES, variance ("MaxVar"): rank EVO_i, as in the QE-ES paper's algorithm. The E-ES code's
# variant: objective.objectives.evolvability.centered_bc_ranks=true objective/ranker@objective.ranker=raw.
defaults:
  - part@objectives.evolvability: evolvability
  - ranker@ranker: centered_ranks
  - _self_
name: evolvability
label: E-ES
color: "#ff7f0e"
