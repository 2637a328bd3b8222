# @package _global_
# The paper's Humanoid grid: ES, E-ES, QE-ES × Humanoid, directional, deceptive × 10 seeds;
# P = 10,000, σ 0.02, 800 generations. One command, for a cluster (each job: one node, every core):
#   python train.py -m +experiment=paper_humanoid hydra/launcher=submitit_slurm hydra.launcher.cpus_per_task=64
# The authors' runs took 1–2 days each on 120 cores.
defaults:
  - override /scale: paper
hydra:
  sweeper:
    params:
      objective: es,evolvability,quality_evolvability
      env: humanoid,directional_humanoid,deceptive_humanoid
      seed: range(10)
