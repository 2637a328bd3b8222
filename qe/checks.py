"""The checks a part's constructor makes of its arguments, each failing in one line that names the value.

A config's plain values are checked here and nowhere else: every value reaches a constructor (the
strategy, the task, the trainer, the launch settings, ...), which checks it with these helpers. A failed
check is a ``ValueError`` whose message starts with ``name=value``; ``qe.run.config.named`` puts the
config key in front of the name, so the line a user reads names the key they set.
"""

from __future__ import annotations

import inspect
import math
import numbers
import re
from collections.abc import Iterable
from typing import Any

import numpy as np


def refuse(name: str, value: Any, allowed: str) -> ValueError:
    """The ``ValueError`` a failed check raises: ``name=value is not allowed; it must be allowed``.

    Args:
        name: the setting's name.
        value: the value given.
        allowed: what the setting takes, in words (``an integer >= 1``).

    Returns:
        The error, for the caller to raise.
    """
    return ValueError(f"{name}={value!r} is not allowed; it must be {allowed}")


def is_integer(value: Any) -> bool:
    """Whether ``value`` is an integer (a Python or numpy one) and not a bool.

    Args:
        value: any value.

    Returns:
        True for an integer that is not a bool.
    """
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def integer(name: str, value: Any, low: int | None = None) -> int:
    """An int (not a bool), at least ``low``.

    Args:
        name: the setting's name, for the message.
        value: the value given.
        low: the least value allowed; None: no bound.

    Returns:
        ``value``, as a Python int.

    Raises:
        ValueError: ``value`` is not an integer, is a bool, or is below ``low``.
    """
    if not is_integer(value) or (low is not None and value < low):
        raise refuse(name, value, "an integer" + (f" >= {low}" if low is not None else ""))
    return int(value)


def real(name: str, value: Any, low: float | None = None, strict: bool = False) -> float:
    """A finite number (not a bool), at least ``low`` (above it with ``strict``).

    Args:
        name: the setting's name, for the message.
        value: the value given.
        low: the bound; None: no bound.
        strict: whether ``value`` must be above ``low`` rather than at least it.

    Returns:
        ``value`` as a float.

    Raises:
        ValueError: ``value`` is not a finite number, is a bool, or is out of bounds.
    """
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)
    try:
        ok = ok and math.isfinite(value)
    except OverflowError:  # an integer too large for a float (10**400)
        ok = False
    if ok and low is not None:
        ok = value > low if strict else value >= low
    if not ok:
        bound = "" if low is None else f" {'>' if strict else '>='} {low:g}"
        raise refuse(name, value, f"a finite number{bound}")
    return float(value)


def boolean(name: str, value: Any) -> bool:
    """``value``, if it is a bool (not 0 or 1, nor a string).

    Args:
        name: the setting's name, for the message.
        value: the value given.

    Returns:
        ``value``.

    Raises:
        ValueError: ``value`` is not a bool.
    """
    if not isinstance(value, bool):
        raise refuse(name, value, "true or false")
    return value


def choice(name: str, value: Any, options: Iterable[Any]) -> Any:
    """``value``, if it is one of ``options``.

    Args:
        name: the setting's name, for the message.
        value: the value given.
        options: the values allowed.

    Returns:
        ``value``.

    Raises:
        ValueError: ``value`` is not among ``options``.
    """
    options = list(options)
    if value not in options:
        raise refuse(name, value, f"one of {options}")
    return value


def within(prefix: str, error: ValueError) -> ValueError:
    """A nested part's failed check, named below ``prefix`` (``obs_norm`` + ``clip=…`` →
    ``obs_norm.clip=…``; a message that names no setting: ``obs_norm: …``).

    Args:
        prefix: the nested part's dotted key (``obs_norm``).
        error: the part's failed check.

    Returns:
        A ``ValueError`` whose message starts with the key below ``prefix``.
    """
    text = str(error)
    return ValueError(f"{prefix}.{text}" if re.match(r"\w+[=.]", text) else f"{prefix}: {text}")


def settings(cls) -> list[str]:
    """The keyword arguments ``cls`` takes, in order (what its config node may set).

    Args:
        cls (type): a part's class (or any callable).

    Returns:
        The names of its positional-or-keyword and keyword-only parameters.
    """
    params = inspect.signature(cls).parameters.values()
    return [p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]


def keyword_error(prefix: str, cls, error: TypeError, given: Iterable[str] = ()) -> ValueError | None:
    """A ``TypeError`` from calling ``cls`` with a config node's keys, in one line naming the key (an
    unknown one, or one it requires) and the settings its node may hold (those not ``given`` by the code
    that builds it); None for any other ``TypeError``.

    Args:
        prefix: the node's dotted key, for the message.
        cls (type): the class called.
        error: the ``TypeError`` the call raised.
        given: the arguments the building code passes itself, left out of the settings named.

    Returns:
        A ``ValueError`` in one line, or None where the ``TypeError`` is not about ``cls``'s own arguments.
    """
    text = str(error)
    name = getattr(cls, "__qualname__", getattr(cls, "__name__", ""))
    init = getattr(getattr(cls, "__init__", None), "__qualname__", "")  # a base's, where cls inherits it
    own = (f"{name}.__init__(", f"{name}(", *((f"{init}(",) if init.endswith(".__init__") else ()))
    if not text.startswith(own):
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
    an unknown key or a missing one is a ``ValueError`` naming it there.

    Args:
        prefix: the node's dotted key (``env.task.obs_norm``).
        cls (type): the part's class.
        *args (Any): its positional arguments, passed by the building code.
        **kwargs (Any): its keyword arguments, the node's keys among them.

    Returns:
        (Any): The part built.

    Raises:
        ValueError: a failed check, an unknown key or a missing one, named below ``prefix``.
    """
    try:
        return cls(*args, **kwargs)
    except ValueError as err:
        raise within(prefix, err) from None
    except TypeError as err:
        named = keyword_error(prefix, cls, err, settings(cls)[: len(args)])
        if named is None:
            raise
        raise named from None
