# ME-ES's Ant maze (env=mujoco_ant_maze's task) on MuJoCo Warp: the arena and three inner walls, the torso
# starting at (−25, −25), the goal at (35, −25) behind two walls; fitness = −(final distance to the goal),
# BC = final torso (x, y); 3,000 steps of 0.025 s, never ending early (ME-ES's settings).
defaults:
  - /base/warp@_here_
  - _self_
name: warp_ant_maze
id: qe/MujocoAntMaze-v0
paper_generations: 1000   # ME-ES's: 100 parents × 10 ES generations
task:
  max_steps: 3000         # the maze's own time limit (qe.envs.mujoco.MAZE_STEPS) ends episodes at the same step
archive:                  # ME-ES's maze grid: 10 × 10 cells over [−40, 40]²
  dims: [10, 10]
  ranges: [[-40, 40], [-40, 40]]
  qd_score_offset: -100   # the fitness is −distance to the goal, at most the arena's diagonal (99 m)
