# Quality novelty: fitness and novelty, NSGA-II ranking (the QE authors' later code, "quality_innovation").
defaults:
  - part@objectives.fitness: fitness
  - part@objectives.novelty: novelty
  - ranker@ranker: nsga2
  - _self_
name: quality_novelty
label: QN-ES
color: "#bcbd22"
