"""Reproducible Gaussian noise: a table every process rebuilds from one seed, sliced at offsets."""

from __future__ import annotations

import torch
from torch import Tensor

from qe import checks
from qe.seeding import check_seed


def check_table_size(size: int, dim: int) -> None:
    """A table of ``size`` values must hold one ``dim``-long noise vector.

    Args:
        size: the table's number of values.
        dim: the policy's number of parameters D.

    Raises:
        ValueError: ``dim`` is larger than ``size``.
    """
    if dim > size:
        raise ValueError(f"noise table of size {size} is smaller than the {dim} parameters; raise noise.size")


class NoiseTable:
    """A float32 table of N(0, 1) values built from ``seed``; ε_j = table[offset_j : offset_j + D].

    As in the E-ES / OpenAI ES code, only the offsets (small integers) need to agree across
    processes: each rebuilds the same table (``size`` × 4 bytes) from the seed.

    Args:
        size: the number of values in the table (the paper's, 10⁷: 40 MB).
        seed: the seed the table is drawn from, an integer of 64 bits (the configs' 42).
    """

    def __init__(self, size: int = 10_000_000, seed: int = 42) -> None:
        self.size = checks.integer("size", size, low=1)
        self.seed = check_seed("seed", seed)
        gen = torch.Generator().manual_seed(self.seed)
        self.table = torch.randn(self.size, generator=gen, dtype=torch.float32)
        self._copies: dict[torch.device, Tensor] = {}  # the table on other devices (``on``)

    def check_dim(self, dim: int) -> None:
        """``check_table_size`` of this table.

        Args:
            dim: the policy's number of parameters D.

        Raises:
            ValueError: the table holds fewer than ``dim`` values.
        """
        check_table_size(self.size, dim)

    def sample_offsets(self, count: int, dim: int, generator: torch.Generator) -> Tensor:
        """``count`` random offsets at which a ``dim``-long slice fits in the table.

        Args:
            count: how many offsets.
            dim: the slice's length D.
            generator: the RNG they are drawn from (``qe.seeding.generator`` on the noise stream).

        Returns:
            An int64 tensor (count,) of offsets in [0, size − dim].
        """
        self.check_dim(dim)
        return torch.randint(0, self.size - dim + 1, (count,), generator=generator, dtype=torch.int64)

    def get(self, offsets: Tensor, dim: int, device: torch.device | str | None = None) -> Tensor:
        """The noise vectors (len(offsets), dim) starting at ``offsets`` (a copy of those rows only), read
        from the table's copy on ``device`` (made on first use and kept: a GPU builds the offspring from
        it without a copy from the host per generation).

        Args:
            offsets: the slices' first indices, an integer tensor (flattened).
            dim: the slices' length D.
            device: where the rows are made; None: the CPU.

        Returns:
            A float32 tensor (len(offsets), dim), row j being table[offsets[j] : offsets[j] + dim].
        """
        table = self.on(device)
        return table.unfold(0, dim, 1)[offsets.reshape(-1).to(table.device)]

    def on(self, device: torch.device | str | None) -> Tensor:
        """The table on ``device`` (None: the CPU), copied there once.

        Args:
            device: the device.

        Returns:
            The float32 table (size,).
        """
        where = torch.device("cpu" if device is None else device)
        if where.type == "cpu":
            return self.table
        if where not in self._copies:
            self._copies[where] = self.table.to(where)
        return self._copies[where]

    def weighted_sum(self, offsets: Tensor, weights: Tensor, dim: int) -> Tensor:
        """Σ_j w_j ε_j over the noise vectors at ``offsets``, reading each slice in place (no copies).

        Args:
            offsets: the noise vectors' offsets, a 1-D integer tensor.
            weights: their weights w_j, a tensor of ``offsets``' length; a zero weight skips its slice.
            dim: the vectors' length D.

        Returns:
            A float32 tensor (dim,).
        """
        out = torch.zeros(dim, dtype=torch.float32)
        for o, w in zip(offsets.tolist(), weights.tolist(), strict=True):
            if w:
                out.add_(self.table[o : o + dim], alpha=w)
        return out
