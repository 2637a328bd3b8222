# Conti et al. 2018's meta-population: `agents` centres, each generation one chosen by the novelty of its
# centre's BC and updated; each centre is measured when created and after each of its updates.
_target_: qe.algorithm.meta.MetaPopulation
agents: 5
novelty: novelty          # the method's objective whose archive scores the agents
