"""The checks a part's constructor makes of its arguments, each failing in one line that names the value.

A config's plain values are checked here and nowhere else: every value reaches a constructor (the
strategy, the task, the trainer, the launch settings, ...), which checks it with these helpers. A failed
check is a ``ValueError`` whose message starts with ``name=value``; ``qe.run.config.named`` puts the
config key in front of the name, so the line a user reads names the key they set.
"""

from __future__ import annotations

import inspect
import math
import re
from collections.abc import Iterable
from typing import Any


def refuse(name: str, value: Any, allowed: str) -> ValueError:
    return ValueError(f"{name}={value!r} is not allowed; it must be {allowed}")


def is_integer(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def integer(name: str, value: Any, low: int | None = None) -> int:
    """An int (not a bool), at least ``low``."""
    if not is_integer(value) or (low is not None and value < low):
        raise refuse(name, value, "an integer" + (f" >= {low}" if low is not None else ""))
    return value


def real(name: str, value: Any, low: float | None = None, strict: bool = False) -> float:
    """A finite number (not a bool), at least ``low`` (above it with ``strict``)."""
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    if ok and low is not None:
        ok = value > low if strict else value >= low
    if not ok:
        bound = "" if low is None else f" {'>' if strict else '>='} {low:g}"
        raise refuse(name, value, f"a finite number{bound}")
    return float(value)


def boolean(name: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise refuse(name, value, "true or false")
    return value


def choice(name: str, value: Any, options: Iterable[Any]) -> Any:
    options = list(options)
    if value not in options:
        raise refuse(name, value, f"one of {options}")
    return value


def within(prefix: str, error: ValueError) -> ValueError:
    """A nested part's failed check, named below ``prefix`` (``obs_norm`` + ``clip=…`` →
    ``obs_norm.clip=…``; a message that names no setting: ``obs_norm: …``)."""
    text = str(error)
    return ValueError(f"{prefix}.{text}" if re.match(r"\w+[=.]", text) else f"{prefix}: {text}")


def settings(cls) -> list[str]:
    """The keyword arguments ``cls`` takes, in order (what its config node may set)."""
    params = inspect.signature(cls).parameters.values()
    return [p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]


def keyword_error(prefix: str, cls, error: TypeError, given: Iterable[str] = ()) -> ValueError | None:
    """A ``TypeError`` from calling ``cls`` with a config node's keys, in one line naming the key (an
    unknown one, or one it requires) and the settings its node may hold (those not ``given`` by the code
    that builds it); None for any other ``TypeError``."""
    text = str(error)
    name = getattr(cls, "__qualname__", getattr(cls, "__name__", ""))
    if not text.startswith((f"{name}.__init__(", f"{name}(")):
        return None  # raised deeper, by what the part called
    unknown = re.search(r"unexpected keyword argument '(\w+)'", text)
    if unknown:
        takes = [s for s in settings(cls) if s not in set(given)]
        return ValueError(f"unknown config key {prefix}.{unknown.group(1)}; {cls.__name__} takes {takes}")
    missing = re.findall(r"'(\w+)'", text) if "required" in text and "argument" in text else []
    if missing:
        return ValueError(f"{prefix} lacks {', '.join(missing)}, which {cls.__name__} requires")
    return None


def nested(prefix: str, cls, *args, **kwargs):
    """``cls(*args, **kwargs)`` for a part built from a config node below ``prefix``: a failed check,
    an unknown key or a missing one is a ``ValueError`` naming it there."""
    try:
        return cls(*args, **kwargs)
    except ValueError as err:
        raise within(prefix, err) from None
    except TypeError as err:
        named = keyword_error(prefix, cls, err, settings(cls)[: len(args)])
        if named is None:
            raise
        raise named from None
