# QE-ES with the entropy form of evolvability: fitness and the MaxEnt weights, NSGA-II ranking.
defaults:
  - part@objectives.fitness: fitness
  - part@objectives.entropy_evolvability: entropy_evolvability
  - ranker@ranker: nsga2
  - _self_
name: quality_entropy_evolvability
label: QE-ES (entropy)
color: "#9467bd"
