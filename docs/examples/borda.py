"""A ranker of one's own: Borda's count, the sum of each objective's centered ranks, ranked again."""

from torch import Tensor

from qe.algorithm.rankers import Ranker
from qe.shaping import centered_ranks


class BordaRanker(Ranker):
    """u = centered_ranks(Σ_j centered_ranks(S_:,j)): every objective counts alike, whatever its scale."""

    objectives = (2, None)  # at least two columns: a config that gives one is refused

    def __call__(self, scores: Tensor) -> Tensor:
        s = self._as_matrix(scores)
        return centered_ranks(centered_ranks(s).sum(dim=1))
