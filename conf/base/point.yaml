# Shared by the point-robot envs (env/point.yaml and the others): a unicycle that starts at rest facing +x
# (envs/point/), 500 robots stepped together per worker behind one TorchRL env.
defaults:
  - /archive@archive: grid   # the archive over the BC (conf/archive/: grid or cvt)
  - _self_
paper_generations: 200
task:
  _target_: qe.evaluation.tasks.EnvTask
  make_env:
    _target_: qe.envs.PointEnv
    _partial_: true
    dynamics: soft_reversing_unicycle  # soft_reversing_unicycle: hard speed limits, a reverse gear, softsign controls | reversing_unicycle: the same with clipped controls | clamped_unicycle: hard limits, no reverse (rests under a negative throttle; the earlier studies') | unicycle: tanh controls, speed with momentum both ways | velocity: the earliest free robot
    max_steps: 350        # steps per episode; the reach is max_steps × speed = 35 m, the paper's Humanoid's walk
    speed: 0.1            # top speed, metres per step
    accel: 0.01           # unicycle: speed += accel × (throttle − speed / top speed) a step, a 10-step time constant; clamped: the most it changes a step
    turn_rate: 0.05       # heading change per step at full steer (rad): a quarter turn takes 32 steps
    compliance: 0.5       # a robot pressing into a wall reports 0.5 × the blocked move inside it
    wall_thickness: 0.2   # metres; above the top speed, so no robot tunnels through a wall
    diagnostics: false    # true: each step also reports distance, outside and the controls' saturation shares (for env.task.extra_keys; they cost step time)
    directional: false
    trap: null
  max_steps: ${.make_env.max_steps}
  batch_size: 503         # robots stepped together per worker: P = 1,000 and the centre episodes in one wave on 2 workers
  obs_record_prob: 0.01   # chance an episode's observations update the running statistics
  obs_norm: ${obs_norm}     # the running observation statistics' clip and min_var (top-level obs_norm)
  extra_keys: []
  policy:
    hidden: [32, 32]
    activation: tanh
    output_init_scale: 0.01   # start near zero actions: like the robots, the initial policies do not yet move
