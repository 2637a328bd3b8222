# Quality evolvability novelty: fitness, variance evolvability and novelty, NSGA-II ranking (the QE
# authors' later code, "quality_evo_var_innovation").
defaults:
  - part@objectives.fitness: fitness
  - part@objectives.evolvability: evolvability
  - part@objectives.novelty: novelty
  - ranker@ranker: nsga2
  - _self_
name: quality_evolvability_novelty
label: QEN-ES
color: "#17becf"
