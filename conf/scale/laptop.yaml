# @package _global_
# Sized for a laptop: the default job (QE-ES on deceptive_point) takes a few minutes on 2 cores.
population: 1000
generations: 200
sigma: 0.02
