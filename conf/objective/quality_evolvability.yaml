# Quality Evolvability ES (QE-ES): fitness and variance evolvability, NSGA-II ranking.
defaults:
  - part@objectives.fitness: fitness
  - part@objectives.evolvability: evolvability
  - ranker@ranker: nsga2
  - _self_
name: quality_evolvability
label: QE-ES
color: "#2ca02c"
