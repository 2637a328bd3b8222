# The Ant with 60% of its torque (docs/examples/tasks.py), trained as the paper's Ant is.
defaults:
  - /base/walker@_here_
  - _self_
name: low_power_ant
id: docs.examples.tasks:examples/LowPowerAnt-v0
paper_generations: 200
