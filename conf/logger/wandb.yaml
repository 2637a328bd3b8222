# Weights & Biases. Offline by default: the run is kept under <run dir>/wandb/ (`wandb sync` uploads it);
# logger.mode=online logs live. The W&B run id is kept in checkpoint.pt, so `resume=true` continues it.
_target_: qe.run.loggers.WandbLogger
project: qe-es
entity: null                 # your W&B user or team (online)
group: ${env.name}           # runs of one task side by side
name: ${objective.name}_${env.name}_s${seed}
tags: [ "${objective.name}", "${env.name}" ]
mode: offline                # offline | online | disabled
log_checkpoint: true         # the final checkpoint.pt as a W&B artifact
dir: null                    # where <dir>/wandb/ goes, W&B's data and cache included: null = the run directory
init_timeout_s: 30           # online: how long to try to reach W&B before logging offline instead
