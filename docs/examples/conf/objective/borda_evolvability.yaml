defaults:
  - part@objectives.fitness: fitness
  - part@objectives.evolvability: evolvability
  - _self_
name: borda_evolvability
label: Borda QE-ES
color: "#b15928"
ranker: {_target_: docs.examples.borda.BordaRanker}
