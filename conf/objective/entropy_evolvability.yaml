# Evolvability ES, entropy ("MaxEnt"): the KDE-entropy ascent weights w, used directly as utilities as
# in the E-ES code (objective.ranker.mode=centered_ranks ranks them instead).
name: entropy_evolvability
agents: 1                 # meta-population M (Conti et al.); > 1 needs an objective named novelty
objectives:
  entropy_evolvability:
    _target_: objectives.EntropyEvolvability
    bandwidth: 1.0
ranker:
  _target_: qe.rankers.ScalarRanker
  mode: raw
