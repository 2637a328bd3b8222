"""Seeds as pure functions of small integers, so every process derives the same randomness."""

from __future__ import annotations

import torch
from torch import Tensor

MASK64 = 0xFFFFFFFFFFFFFFFF

# Streams keep the uses of one (seed, generation) pair independent of each other.
NOISE_STREAM, RECORD_STREAM, EPISODE_STREAM, CENTER_STREAM, INIT_STREAM, AGENT_STREAM = range(6)


def hash_ints(*values: int) -> int:
    """A stable 63-bit mix (splitmix64 rounds) of a sequence of integers."""
    h = 0x9E3779B97F4A7C15
    for v in values:
        h = ((h ^ (int(v) & MASK64)) * 0xBF58476D1CE4E5B9) & MASK64
        h ^= h >> 31
        h = (h * 0x94D049BB133111EB) & MASK64
        h ^= h >> 29
    return h & 0x7FFFFFFFFFFFFFFF


def generator(seed: int, generation: int, stream: int) -> torch.Generator:
    """A torch RNG that depends only on (run seed, generation, stream)."""
    return torch.Generator().manual_seed(hash_ints(seed, generation, stream))


def episode_seeds(seed: int, generation: int, indices: Tensor, stream: int = EPISODE_STREAM) -> Tensor:
    """One 31-bit episode seed per offspring index: episode i of generation g is the same anywhere."""
    return torch.tensor(
        [hash_ints(seed, generation, stream, i) & 0x7FFFFFFF for i in indices.tolist()], dtype=torch.int64
    )
