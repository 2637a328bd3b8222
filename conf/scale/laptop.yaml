# @package _global_
# Sized for a laptop: the default job (QE-ES on deceptive_point) runs in minutes on 2 cores.
population: 1000
generations: 200
