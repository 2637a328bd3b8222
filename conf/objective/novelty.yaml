# NS-ES (Conti et al. 2018): novelty against an archive of past policies' BCs, centered ranks, with a
# meta-population of agents chosen by novelty.
defaults:
  - part@objectives.novelty: novelty
  - ranker@ranker: centered_ranks
  - override /strategy@_global_.strategy: meta_population   # the top-level strategy group, chosen by this method
  - _self_
name: novelty
label: NS-ES
color: "#8c564b"
