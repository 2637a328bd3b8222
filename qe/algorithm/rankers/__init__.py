"""Rankers: a score matrix S (P × k) -> utilities u (P,) in [−0.5, 0.5], best highest."""

from .base import Ranker
from .nsga2 import NSGA2Ranker, crowding_distance, pareto_fronts
from .scalar import ScalarRanker
from .weighted import AdaptiveWeightedRanker, WeightedRanker

__all__ = [
    "Ranker",
    "ScalarRanker",
    "NSGA2Ranker",
    "WeightedRanker",
    "AdaptiveWeightedRanker",
    "crowding_distance",
    "pareto_fronts",
]
