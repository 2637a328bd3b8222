"""Experiment trackers: ``LocalLogger`` (the run directory only) and ``WandbLogger`` (Weights & Biases)."""

from .base import Logger
from .local import LocalLogger
from .wandb_logger import WandbLogger

__all__ = ["LocalLogger", "Logger", "WandbLogger"]
