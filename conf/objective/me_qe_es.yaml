# ME-QE-ES: QE-ES as the emitter of ME-ES's archive (the QE paper's "archive of evolvable individuals"):
# each parent's 10 ES generations rank fitness and variance evolvability by NSGA-II, parents by ME-ES's
# exploit rule (best-or-recent). The novelty archive of measured centres' BCs is kept but ranks nothing.
defaults:
  - part@objectives.fitness: fitness
  - part@objectives.evolvability: evolvability
  - part@objectives.novelty: novelty
  - ranker@ranker: nsga2
  - override /strategy@_global_.strategy: map_elites   # the top-level strategy group, chosen by this method
  - _self_
objectives:
  novelty:
    distance: squared
phases:                   # the strategy's phase and the objectives it ranks
  exploit: [fitness, evolvability]
name: me_qe_es
label: ME-QE-ES
color: "#637939"
