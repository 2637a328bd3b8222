# OpenES (Salimans et al. 2017): one centre μ, P mirrored offspring around it, Adam on −g; the centre's
# episodes run beside the offspring's each generation. Its sampling (`population`, `sigma`, `mirrored`,
# `center_episodes`, `seed`, `noise`), the optimizer and the task's θ0 are the run's, built once and
# given to every strategy (qe.run.build).
_target_: qe.algorithm.open_es.OpenES
