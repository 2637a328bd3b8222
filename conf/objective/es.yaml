# ES (Salimans et al. 2017): fitness, centered ranks.
defaults:
  - part@objectives.fitness: fitness
  - ranker@ranker: centered_ranks
  - _self_
name: es
label: ES
color: "#1f77b4"
