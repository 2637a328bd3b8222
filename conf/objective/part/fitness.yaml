# F_i, the task's fitness.
_target_: qe.objectives.Fitness
