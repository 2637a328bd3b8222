# torch Adam on −g with coupled L2 (the decay is added to the gradient before the moments).
_target_: torch.optim.Adam
_partial_: true
lr: 0.01
betas: [0.9, 0.999]
eps: 1.0e-08
weight_decay: 0.005
