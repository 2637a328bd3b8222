# Deceptive point robot: a U-shaped trap, open towards the start, in the way of straight progress, at the
# paper's proportions. The geometry is in units of the reach (max_steps × speed = 35 m): the Humanoid trap of
# Conti et al. 2018 that the paper uses, side walls from x = 2.5 m to the front wall at 5.5 m,
# 3 m apart, for a Humanoid whose ES policies walk about 35 m. Reports `escaped` (final x past the front wall).
defaults:
  - /base/point@_here_
  - _self_
name: deceptive_point
task:
  make_env:
    trap:
      _target_: qe.envs.TrapShape
      opening: 0.0714286     # side walls start at x = 0.0714 × reach (2.5 / 35) ...
      depth: 0.0857143       # ... and end at the front wall, 0.0857 × reach further (3 / 35)
      width: 0.0857143       # the walls are 0.0857 × reach apart (3 / 35): width / reach ≈ 0.09, as the paper's
  extra_keys: [escaped]
