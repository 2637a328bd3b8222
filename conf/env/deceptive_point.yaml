# Deceptive point robot: a U-shaped trap, open towards the start, in the way of straight progress.
name: deceptive_point
paper_generations: 200
task:
  _target_: qe.tasks.EnvTask
  make_env:
    _target_: envs.PointEnv
    _partial_: true
    max_steps: 100        # steps per episode
    speed: 0.1            # distance per step at |a| = 1
    compliance: 0.5       # a robot pressing into a wall reports 0.5 × the blocked move inside it
    directional: false
    trap:
      _target_: envs.Trap
      opening_x: 1.0      # side walls run from x = opening_x ...
      depth: 3.0          # ... to the front wall at x = opening_x + depth
      half_width: 3.5     # side walls at y = ±half_width
      thickness: 0.2
  max_steps: ${.make_env.max_steps}
  batch_size: 500         # robots stepped together per worker (one batched env, one batched matmul per layer)
  obs_record_prob: 0.01   # chance an episode's observations update the running statistics
  extra_keys: [escaped]
  policy:
    hidden: [32, 32]
    activation: tanh
    output_init_scale: 0.01   # start near zero actions: like the robots, the initial policies do not yet move
