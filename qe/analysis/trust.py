"""What a run directory written elsewhere may make this process build.

A run directory is data that researchers exchange, and its ``.hydra/config.yaml`` is no more trusted
than any file from the network: Hydra's ``instantiate`` calls whatever ``_target_`` a node names, so a
node such as ``_target_: torch.load`` on decoded bytes would run code. Readers of finished runs
(``qe.analysis.report``, ``qe.analysis.render``) read plain values where they can; where they must rebuild
a part (a run's objectives and ranker), every ``_target_`` in its node must be one of the project's own,
those its config files name, or one the user names on the command line (``--trust``). Anything else is
refused in one line.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from hydra.utils import instantiate
from omegaconf import DictConfig, ListConfig, OmegaConf

from qe.run.config import conf_targets, targets


class UntrustedConfig(ValueError):
    """A config node names a ``_target_`` that is neither the project's nor one the user trusts."""


def plain(node: Any) -> Any:
    """A config node as plain dicts and lists, its interpolations resolved: what would be built, so
    that a node reached through an interpolation (or ``oc.decode``) is checked as well."""
    return OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig | ListConfig) else node


def check_trusted(node: Any, where: str, trusted: Iterable[str] = ()) -> None:
    """Refuse (``UntrustedConfig``) a plain node any of whose ``_target_`` is neither the project's
    nor in ``trusted``; reads the node only."""
    allowed = set(conf_targets()) | set(trusted)
    for key, target in targets(node, where):
        if target not in allowed:
            raise UntrustedConfig(
                f"{key}={target!r} is not one of this project's classes, so it is not built from a run "
                f"directory (building it could run any code); if you trust it, pass --trust {target}"
            )


def build_trusted(node: Any, where: str, trusted: Iterable[str] = ()) -> Any:
    """The node's resolved plain form, checked (``check_trusted``), then instantiated."""
    node = plain(node)
    check_trusted(node, where, trusted)
    return instantiate(node)
