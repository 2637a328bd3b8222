# A MAP-Elites grid over a task's BC, final (x, y) (every run's QD measures, qe.run.qd, and the ME-ES
# methods' archive): ME-ES's deceptive Humanoid's, 91 × 91 cells over [−50, 50]² m, for a reach of about
# 35 m as the point robot's. A task whose BC spans other ranges sets its own (env/mujoco_ant_maze.yaml);
# `archive@env.archive=cvt` takes a centroidal Voronoi tessellation instead.
_target_: qe.algorithm.archive.grid
_partial_: true
dims: [91, 91]
ranges: [[-50, 50], [-50, 50]]
qd_score_offset: -50      # the QD score is Σ (elite fitness − offset), as pyribs': below the fitness of any elite here
