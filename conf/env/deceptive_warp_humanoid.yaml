# Deceptive Humanoid on MuJoCo Warp (env=deceptive_mujoco_humanoid's task, the Newton solver): Conti
# et al.'s trap; fitness = final centre-of-mass x, BC = its final (x, y); reports `escaped`.
defaults:
  - /base/mujoco@_here_
  - _self_
name: deceptive_warp_humanoid
id: qe/DeceptiveMujocoHumanoid-v0
paper_generations: 800
info_keys: [fitness, bc, escaped]
task:
  make_env:
    _target_: qe.envs.warp.make_warp_env
    device: cpu         # the warp device: cuda:0, or cuda:local_rank (one GPU per torchrun rank)
  batch_size: 16        # the worlds; on a GPU thousands (env.task.batch_size=4096)
  extra_keys: [escaped]
