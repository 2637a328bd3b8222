# NSRA-ES (Conti et al. 2018): fitness and novelty with an adaptive weight, meta-population.
defaults:
  - part@objectives.fitness: fitness
  - part@objectives.novelty: novelty
  - ranker@ranker: adaptive_weighted
  - override /strategy@_global_.strategy: meta_population   # the top-level strategy group, chosen by this method
  - _self_
name: novelty_fitness_adaptive
label: NSRA-ES
color: "#7f7f7f"
