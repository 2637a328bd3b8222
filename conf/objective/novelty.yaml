# NS-ES (Conti et al. 2018): novelty against an archive of past policies' BCs, centered ranks.
name: novelty
agents: 5                 # Conti et al.'s M agents: each generation one, chosen by novelty, is updated
objectives:
  novelty:
    _target_: objectives.Novelty
    k: 10                 # nearest archive entries averaged
    archive_add: center   # each new policy's BC joins the archive when first measured (Conti et al.)
ranker:
  _target_: qe.rankers.ScalarRanker
  mode: centered_ranks
