"""Objectives: (fitness, BC, extras) of one generation -> per-offspring scores, higher is better."""

from .base import Objective
from .entropy import EntropyEvolvability, kde_entropy
from .fitness import Fitness
from .variance import VarianceEvolvability

__all__ = ["Objective", "Fitness", "VarianceEvolvability", "EntropyEvolvability", "kde_entropy"]
