# Entropy evolvability (E-ES "MaxEnt"): each offspring's weight in the ascent of a KDE entropy of BCs.
_target_: qe.objectives.EntropyEvolvability
bandwidth: 1.0
