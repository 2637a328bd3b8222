# OpenES (Salimans et al. 2017): one centre μ, P mirrored offspring around it, Adam on −g; the centre's
# episodes run beside the offspring's each generation. The noise table, the optimizer and the task's θ0
# are the run's (`noise`, `optimizer`, `env.task`).
_target_: qe.algorithm.open_es.OpenES
population: ${population}
sigma: ${sigma}
mirrored: ${mirrored}
center_episodes: ${center_episodes}
seed: ${seed}
