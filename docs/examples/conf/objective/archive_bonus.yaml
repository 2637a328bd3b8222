defaults:
  - ranker@ranker: centered_ranks
  - _self_
name: archive_bonus
label: AB-ES
color: "#6a3d9a"
objectives:
  fitness: {_target_: docs.examples.archive_bonus.ArchiveBonus, weight: 0.5}
