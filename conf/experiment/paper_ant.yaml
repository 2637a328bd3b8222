# @package _global_
# The paper's Ant grid: ES, E-ES, QE-ES × Ant, directional Ant, deceptive Ant × 10 seeds;
# P = 10,000, σ 0.02, 200 generations. One command, for a cluster (each job: one node, every core):
#   python train.py -m +experiment=paper_ant hydra/launcher=submitit_slurm hydra.launcher.cpus_per_task=64
# The authors' runs took 6–12 h each on 120 cores.
defaults:
  - override /scale: paper
hydra:
  sweeper:
    params:
      objective: es,evolvability,quality_evolvability
      env: ant,directional_ant,deceptive_ant
      seed: range(10)
