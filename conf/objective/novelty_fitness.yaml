# NSR-ES (Conti et al. 2018): the mean of the centered ranks of fitness and novelty, meta-population.
defaults:
  - part@objectives.fitness: fitness
  - part@objectives.novelty: novelty
  - ranker@ranker: weighted
  - override /strategy@_global_.strategy: meta_population   # the top-level strategy group, chosen by this method
  - _self_
name: novelty_fitness
label: NSR-ES
color: "#e377c2"
