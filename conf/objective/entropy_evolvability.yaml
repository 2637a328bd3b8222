# Evolvability ES, entropy ("MaxEnt"): the KDE-entropy ascent weights, used directly as utilities as in
# the E-ES code (objective/ranker@objective.ranker=centered_ranks ranks them instead).
defaults:
  - part@objectives.entropy_evolvability: entropy_evolvability
  - ranker@ranker: raw
  - _self_
name: entropy_evolvability
label: E-ES (entropy)
color: "#d62728"
