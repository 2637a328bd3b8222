# The paper's Adam on −g with coupled L2 (the decay is added to the gradient before the moments): torch's
# Adam with the paper's values, which are the signature's defaults (qe.algorithm.es.adam); named here so
# that a sweep can set them (optimizer.lr=...).
_target_: qe.algorithm.es.adam
_partial_: true
lr: 0.01
betas: [0.9, 0.999]
eps: 1.0e-08
weight_decay: 0.005
