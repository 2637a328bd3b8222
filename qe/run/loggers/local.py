"""No tracker: the run directory (metrics.jsonl, population/, checkpoint.pt, PNGs) is the record."""

from __future__ import annotations

from .base import Logger


class LocalLogger(Logger):
    """Records nothing beyond the run directory, which every run writes anyway."""
