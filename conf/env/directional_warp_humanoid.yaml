# Directional Humanoid on MuJoCo Warp (env=directional_mujoco_humanoid's task, the Newton solver):
# fitness = final centre-of-mass (x, y) · direction.
defaults:
  - /base/mujoco@_here_
  - _self_
name: directional_warp_humanoid
id: qe/DirectionalMujocoHumanoid-v0
paper_generations: 800
task:
  make_env:
    _target_: qe.envs.warp.make_warp_env
    device: cpu         # the warp device: cuda:0, or cuda:local_rank (one GPU per torchrun rank)
  batch_size: 16        # the worlds; on a GPU thousands (env.task.batch_size=4096)
