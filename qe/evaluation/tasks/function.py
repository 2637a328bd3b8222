"""Function tasks: a user's callable from (P, D) parameter vectors to fitness (P,) and BC (P, d)."""

from __future__ import annotations

import importlib
from collections.abc import Callable

import torch
from torch import Tensor

from qe import checks, stopping
from qe.evaluation.records import EpisodeError, Evaluation, Jobs, concat

from .base import Task


def import_callable(path: str) -> Callable:
    """``package.module:name`` -> the object it names, with an error that says what failed.

    Args:
        path: ``package.module:name``.

    Returns:
        The callable.

    Raises:
        ValueError: a path of another form, a module that does not import, or a name that is not a callable of
            it.
    """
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

    Args:
        fn: the callable, or its ``package.module:name``; called once with (2, D) zeros here, to check its
            output.
        dim: D, the number of parameters, at least 1.
        init_std: the standard deviation of θ0, at least 0 (0: θ0 = 0).
        chunk: the most parameter vectors passed to ``fn`` in one call, at least 1.

    Raises:
        ValueError: a setting that is not allowed, or an output of the wrong form.
    """

    def __init__(self, fn: str | Callable, dim: int, init_std: float = 1.0, chunk: int = 4096) -> None:
        self.dim = checks.integer("dim", dim, low=1)
        self.init_std = checks.real("init_std", init_std, low=0.0)  # 0: θ0 = 0
        self.chunk = checks.integer("chunk", chunk, low=1)
        self.fn_name = fn if isinstance(fn, str) else getattr(fn, "__qualname__", repr(fn))
        self.fn = import_callable(fn) if isinstance(fn, str) else fn
        # The output's shapes and dtypes are checked before any run starts; every BC keeps the probe's width.
        self.bc_dim = int(self(torch.zeros(2, self.dim))["bc"].shape[1])

    @property
    def num_params(self) -> int:
        """D, the function's input length."""
        return self.dim

    memory_items = ("the task's parameter rows of a call", "env.task.chunk")

    def memory_bytes(self) -> int:
        """A chunk's parameter rows and the noise they are built from.

        Returns:
            chunk × D × 4 bytes, twice.
        """
        return self.chunk * self.dim * 4 * 2

    def init_params(self, generator: torch.Generator) -> Tensor:
        """θ0 ~ N(0, init_std²).

        Args:
            generator: the RNG it is drawn from.

        Returns:
            A (D,) float32 tensor.
        """
        return self.init_std * torch.randn(self.dim, generator=generator)

    def __call__(self, params: Tensor) -> dict[str, Tensor]:
        """The callable's output for (n, D) parameters, checked: fitness (n,), bc (n, d), both real, and
        (n,) extras."""
        out = self.fn(params)
        n = params.shape[0]
        if not isinstance(out, dict) or "fitness" not in out or "bc" not in out:
            raise ValueError(f"function {self.fn_name} must return a dict with 'fitness' and 'bc'")
        out = {k: torch.as_tensor(v) for k, v in out.items()}
        if out["fitness"].shape != (n,):
            raise ValueError(
                f"function {self.fn_name} returned fitness of shape {tuple(out['fitness'].shape)}, "
                f"expected ({n},)"
            )
        if out["bc"].ndim != 2 or out["bc"].shape[0] != n:
            raise ValueError(
                f"function {self.fn_name} returned bc of shape {tuple(out['bc'].shape)}, expected ({n}, d)"
            )
        for key in ("fitness", "bc"):  # a cast to real would drop the imaginary part
            if out[key].is_complex():
                dtype = str(out[key].dtype).removeprefix("torch.")
                example = f", e.g. {out[key].flatten()[0].item()}" if out[key].numel() else ""
                raise ValueError(
                    f"function {self.fn_name} returned a complex {key} ({dtype}{example}): fitness and bc "
                    "must be real numbers"
                )
        for key, value in out.items():
            if key not in ("fitness", "bc") and (value.ndim == 0 or value.shape[0] != n):
                raise ValueError(
                    f"function {self.fn_name} returned {key!r} of shape {tuple(value.shape)}, "
                    f"expected ({n},) or ({n}, ...): one value per parameter vector"
                )
        return out

    def evaluate(self, jobs: Jobs, work) -> Evaluation:
        """The function's output on the jobs ``work`` hands out, ``chunk`` at a time; a non-finite fitness or
        BC marks the job ``invalid``.

        Args:
            jobs: the generation's jobs (their seeds are not used).
            work (LocalWork | StoreWork): hands out the job indices this process evaluates.

        Returns:
            The evaluation of the jobs taken, fitness and BC in float64.

        Raises:
            EpisodeError: the function raised, naming the chunk's first job.
        """
        parts = []
        while (idx := work.take(self.chunk)).numel():
            stopping.check()
            try:
                out = self(jobs.params(idx))
            except Exception as err:
                raise EpisodeError(f"function {self.fn_name}", int(idx[0]), None, err) from err
            extras = {k: v for k, v in out.items() if k not in ("fitness", "bc")}
            extras["invalid"] = ~torch.isfinite(out["fitness"]) | ~torch.isfinite(out["bc"]).all(dim=1)
            parts.append(
                Evaluation(indices=idx, fitness=out["fitness"].double(), bc=out["bc"].double(), extras=extras)
            )
        return concat(parts)
