"""Every run's Quality-Diversity measures: the archive of every centre it measured.

Each policy a run measures (ES's θ_t each generation, each agent of a meta-population, each new centre of
ME-ES) is offered, as (its episodes' mean BC, their mean return), to an archive over the task's grid
(``env.archive``) with MAP-Elites' rule, so that ES, QE-ES, the novelty methods and ME-ES are measured
alike: coverage (the share of cells filled), QD score (Σ over elites of fitness − offset, pyribs'),
the best fitness and the number of elites, per generation in the metrics and W&B, and the archive's
heatmap every ``heatmap_every`` generations (``archive/gen_NNNNN.png``, and W&B). For ME-ES it holds the
same cells and returns as the strategy's own archive, which also keeps each elite's θ.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import torch
from ribs.archives import ArchiveBase

from qe import checks
from qe.algorithm import archive as archives
from qe.evaluation.records import Evaluation
from qe.parts import Generation, Part, Run, RunEnd

from .figures import archive_heatmap


class QDMeasures(Part):
    """The archive of a run's measured centres (``archive`` makes it for a given ``solution_dim``; no θ
    is kept here, only each elite's mean BC and return) and its heatmaps.

    Args:
        archive: makes the empty archive, called with ``solution_dim=0`` (``qe.algorithm.archive.grid`` or
            ``cvt`` with the task's settings).
        heatmap_every: a heatmap every this many generations, at least 0 (0: none).
    """

    def __init__(self, archive: Callable[..., ArchiveBase], heatmap_every: int = 50) -> None:
        self.heatmap_every = checks.integer("qd.heatmap_every", heatmap_every, low=0)
        self.archive = archive(solution_dim=0)
        self._dir: Path | None = None
        self._geometry: dict | None = None

    def start(self, run: Run) -> None:
        """Where the heatmaps go (the main rank's run directory alone) and the task's geometry they draw.

        Args:
            run: the run.
        """
        self._dir = run.dir if run.is_main else None
        self._geometry = run.geometry

    def observe(self, center: Evaluation, generation: int) -> None:
        """The centre's mean BC and mean return, offered to the archive (a centre with no valid episode is
        not).

        Args:
            center: a policy's centre episodes.
            generation: the generation it is measured for.
        """
        outcome = archives.mean_outcome(center)
        if outcome is not None:
            archives.offer(self.archive, torch.zeros(0), *outcome)

    def update(self, gen: Generation) -> None:
        """The archive's heatmap, at the generations ``heatmap_every`` names, recorded in ``gen.images``.

        Args:
            gen: the generation.
        """
        if self._dir is not None and self.heatmap_every and gen.index % self.heatmap_every == 0:
            gen.images["archive"] = self.heatmap(gen.index)

    def finish(self, end: RunEnd) -> None:
        """A finished run's last heatmap (where ``update`` did not draw it).

        Args:
            end: how the run ended; only a finished one (exit code 0) is drawn.
        """
        every, last = self.heatmap_every, end.generation
        if self._dir is not None and every and end.exit_code == 0 and last >= 0 and last % every:
            end.images["archive"] = self.heatmap(last)

    def heatmap(self, generation: int) -> Path:
        """Draws the archive after ``generation``.

        Args:
            generation: the generation, in the file's name and the title.

        Returns:
            The image's path, ``archive/gen_NNNNN.png`` in the run directory.
        """
        path = self._dir / "archive" / f"gen_{generation:05d}.png"
        title = f"measured centres' archive after generation {generation}"
        return archive_heatmap(self.archive, path, self._geometry, title)

    def metrics(self) -> dict[str, float]:
        """The archive's statistics for the generation's row.

        Returns:
            ``{"archive_size", "coverage", "qd_score", "best_fitness"}`` (the best NaN while empty).
        """
        stats = self.archive.stats
        return {
            "archive_size": int(stats.num_elites),
            "coverage": float(stats.coverage),
            "qd_score": float(stats.qd_score),
            "best_fitness": float(stats.obj_max) if stats.num_elites else float("nan"),
        }

    def state_dict(self) -> dict:
        """The archive.

        Returns:
            ``{"archive": qe.algorithm.archive.state}``.
        """
        return {"archive": archives.state(self.archive)}

    def load_state_dict(self, state: dict) -> None:
        """Restores the archive, checked first (``qe.algorithm.archive.restore``).

        Args:
            state: what ``state_dict`` returned.

        Raises:
            ValueError: an archive this one could not have saved.
        """
        archives.restore(self.archive, state["archive"], "qd.archive")
