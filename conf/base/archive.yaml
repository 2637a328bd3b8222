# The MAP-Elites archive over a task's BC, final (x, y) (the ME-ES methods: conf/strategy/map_elites.yaml):
# ME-ES's deceptive Humanoid's grid, 91 × 91 cells over [−50, 50]² m, a reach of about 35 m as the
# point robot's. A task whose BC spans other ranges sets its own (env/mujoco_ant_maze.yaml).
_target_: qe.algorithm.archive.grid   # grid: a pyribs GridArchive | qe.algorithm.archive.cvt: a CVTArchive (cells, samples, seed)
_partial_: true
dims: [91, 91]
ranges: [[-50, 50], [-50, 50]]
qd_score_offset: -50      # the QD score is Σ (elite fitness − offset), as pyribs': below the fitness of any elite here
