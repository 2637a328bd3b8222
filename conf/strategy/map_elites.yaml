# ME-ES (Colas et al. 2020): a MAP-Elites archive over the BC (the task's grid, `env.archive`) whose
# mutation is `steps_per_parent` ES generations from an elite with a fresh optimizer; only each new centre
# is measured (`center_episodes`), joins the novelty archive and is offered to the grid. The defaults are
# ME-ES's code's; each switch below names QDax's choice beside it (docs/how-to/map-elites.md).
_target_: qe.algorithm.map_elites.MapElitesES
archive: ${env.archive}       # the task's grid: conf/env/<task>.yaml (a pyribs GridArchive or CVTArchive)
novelty: novelty              # the method's objective whose archive holds every measured centre's BC
phases: ${oc.dict.keys:objective.phases}  # in turn, a parent each: the method's phases in its order (ME-ES's code: exploit first)
steps_per_parent: 10          # ES generations from each chosen parent (the code's nb_consecutive_steps)
parent_rule: code             # code: novelty-biased explore, best-or-recent exploit | qdax: uniform among the top 5 / top 2
gradient_scale: code          # code: Σ u s ε / P (the code does not divide by σ) | sigma: Σ u s ε / (P σ) (QDax's)
