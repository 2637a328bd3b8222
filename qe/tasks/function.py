"""Function tasks: a user's callable from (P, D) parameter vectors to fitness (P,) and BC (P, d)."""

from __future__ import annotations

import importlib
from collections.abc import Callable

import torch
from torch import Tensor

from qe.es import Offspring
from qe.noise import NoiseTable
from qe.obs_norm import ObsNormalizer

from .base import Evaluation, Task


def import_callable(path: str) -> Callable:
    """``package.module:name`` -> the object it names, with an error that says what failed."""
    module_name, sep, attr = path.partition(":")
    if not sep or not module_name or not attr:
        raise ValueError(f"function {path!r} must look like 'package.module:name'")
    try:
        module = importlib.import_module(module_name)
    except ImportError as err:
        raise ValueError(f"cannot import module {module_name!r} of function {path!r}: {err}") from err
    fn = getattr(module, attr, None)
    if not callable(fn):
        raise ValueError(f"module {module_name!r} has no callable {attr!r} (function {path!r})")
    return fn


class FunctionTask(Task):
    """θ0 ~ N(0, init_std²) in D dimensions; ``fn(params (P, D)) -> {"fitness": (P,), "bc": (P, d), ...}``.

    Any other (P,)-shaped entries the callable returns are passed to objectives as extras.
    """

    def __init__(self, fn: str | Callable, dim: int, init_std: float = 1.0) -> None:
        if int(dim) < 1:
            raise ValueError(f"function task dim must be >= 1, got {dim}")
        self.fn_name = fn if isinstance(fn, str) else getattr(fn, "__qualname__", repr(fn))
        self.fn = import_callable(fn) if isinstance(fn, str) else fn
        self.dim = int(dim)
        self.init_std = float(init_std)

    @property
    def num_params(self) -> int:
        return self.dim

    def init_params(self, generator: torch.Generator) -> Tensor:
        return self.init_std * torch.randn(self.dim, generator=generator)

    def __call__(self, params: Tensor) -> Evaluation:
        out = self.fn(params)
        p = params.shape[0]
        if not isinstance(out, dict) or "fitness" not in out or "bc" not in out:
            raise ValueError(f"function {self.fn_name} must return a dict with 'fitness' and 'bc'")
        fitness, bc = torch.as_tensor(out["fitness"]), torch.as_tensor(out["bc"])
        if fitness.shape != (p,):
            raise ValueError(
                f"function {self.fn_name} returned fitness of shape {tuple(fitness.shape)}, expected ({p},)"
            )
        if bc.ndim != 2 or bc.shape[0] != p:
            raise ValueError(
                f"function {self.fn_name} returned bc of shape {tuple(bc.shape)}, expected ({p}, d)"
            )
        extras = {k: torch.as_tensor(v) for k, v in out.items() if k not in ("fitness", "bc")}
        return Evaluation(fitness=fitness.double(), bc=bc.double(), extras=extras, steps=0)

    def evaluate(
        self,
        offspring: Offspring,
        noise: NoiseTable,
        seed: int,
        generation: int,
        obs_norm: ObsNormalizer | None,
    ) -> Evaluation:
        return self(offspring.params(noise))

    def evaluate_center(
        self, center: Tensor, seed: int, generation: int, episodes: int, obs_norm: ObsNormalizer | None
    ) -> Evaluation:
        return self(center[None])
