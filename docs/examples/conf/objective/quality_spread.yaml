defaults:
  - part@objectives.fitness: fitness
  - ranker@ranker: nsga2
  - _self_
name: quality_spread
label: QS-ES
color: "#e07b39"
objectives:
  spread: {_target_: docs.examples.spread.Spread}
