# Novelty (Conti et al. 2018): mean distance to the k nearest BCs of an archive of past policies.
_target_: qe.objectives.Novelty
k: 10                     # nearest archive entries averaged
archive_add: center       # each new policy's BC joins the archive when first measured (Conti et al.)
distance: plain           # plain: mean distance (Conti et al., QDax) | squared: mean squared distance (ME-ES's code)
