# Directional point robot: one of 8 directions per episode (+2 observations); fitness = final (x, y) · direction.
name: directional_point
paper_generations: 200
task:
  _target_: qe.tasks.EnvTask
  make_env:
    _target_: envs.PointEnv
    _partial_: true
    max_steps: 100        # steps per episode
    speed: 0.1            # distance per step at |a| = 1
    compliance: 0.5       # a robot pressing into a wall reports 0.5 × the blocked move inside it
    directional: true
    trap: null
  max_steps: ${.make_env.max_steps}
  batch_size: 500         # robots stepped together per worker (one batched env, one batched matmul per layer)
  obs_record_prob: 0.01   # chance an episode's observations update the running statistics
  extra_keys: []
  policy:
    hidden: [32, 32]
    activation: tanh
    output_init_scale: 0.01   # start near zero actions: like the robots, the initial policies do not yet move
