# ME-ES explore (Colas et al. 2020): a MAP-Elites archive, each parent's 10 ES generations ranking
# novelty against every measured centre's BC alone; parents by the novelty-biased rule. Novelty
# with squared distances, as ME-ES's code.
defaults:
  - part@objectives.novelty: novelty
  - ranker@ranker: centered_ranks
  - override /strategy@_global_.strategy: map_elites   # the top-level strategy group, chosen by this method
  - _self_
objectives:
  novelty:
    distance: squared
phases:                   # the strategy's phases, in turn, and the objectives each ranks
  explore: [novelty]
name: me_es_explore
label: ME-ES explore
color: "#6b6ecf"
