"""The trap-size law: escape against trap width / reach, from a sweep's runs (``python -m qe.analysis.report``).

Runs of one deceptive task that differ in ``env.task.make_env.trap.width`` (the trap's width as a fraction
of the robot's reach, ``conf/experiment/trap_sweep.yaml``) form a sweep. Per method and width: the runs whose
final population is mostly past the wall (with a 95% Wilson interval), the mean final escaped fraction (± std
over seeds), and the runs that fell back (a generation mostly past the wall, the last one not).

Why QE-ES falls back is measured on the saved populations (``population/gen_*.npz``): each generation with
offspring on both sides of the wall is re-ranked with the run's own objectives and ranker, and the trapped
offspring's share of the top tenth of utilities is set against their share of the population. Where a
majority is out, a top share above the population share means selection pulls the centre back towards
the trap.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from omegaconf import OmegaConf  # noqa: E402

from .selection import Selection  # noqa: E402
from .tasks import Evaluation  # noqa: E402
from .trust import build_trusted  # noqa: E402

WIDTH_KEY = "env.task.make_env.trap.width"
MOSTLY = 0.5  # a population is "mostly past the wall" from this escaped fraction on
TOP = 0.1  # the top tenth of utilities


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a proportion k / n (95% for z = 1.96); (0, 1) for n = 0."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def trap_width(path: Path) -> float | None:
    """The run's trap width / reach, from its ``.hydra/config.yaml`` (None: no relative trap)."""
    value = OmegaConf.select(OmegaConf.load(path / ".hydra" / "config.yaml"), WIDTH_KEY)
    return None if value is None else float(value)


def trapped_top_share(run_path: Path, trusted: tuple[str, ...] = ()) -> list[dict]:
    """Per saved generation with offspring on both sides of the wall: the trapped offspring's share of
    the population and of the top tenth of utilities, under the run's own objectives and ranker (rebuilt
    from the run's config only from the project's classes and ``trusted``, ``qe.analysis.trust``)."""
    cfg = OmegaConf.load(run_path / ".hydra" / "config.yaml")
    objectives = {
        name: build_trusted(node, f"objective.objectives.{name}", trusted)
        for name, node in cfg.objective.objectives.items()
    }
    selection = Selection(objectives, build_trusted(cfg.objective.ranker, "objective.ranker", trusted))
    out = []
    for snap in sorted((run_path / "population").glob("gen_*.npz")):
        with np.load(snap) as data:
            arrays = {k: torch.as_tensor(data[k]) for k in data.files if k != "walls"}
        escaped = arrays.pop("escaped").bool()
        if escaped.all() or not escaped.any():
            continue
        ev = Evaluation(
            indices=torch.arange(escaped.numel()),
            fitness=arrays.pop("fitness").double(),
            bc=arrays.pop("bc").double(),
            extras={"escaped": escaped, **arrays},
        )
        utilities = selection.utilities(ev, int(snap.stem.split("_")[1]))
        top = torch.argsort(utilities, descending=True, stable=True)[: max(1, int(TOP * utilities.numel()))]
        out.append(
            {
                "generation": int(snap.stem.split("_")[1]),
                "trapped_share": float((~escaped).double().mean()),
                "trapped_top_share": float((~escaped[top]).double().mean()),
            }
        )
    return out


def sweep_rows(
    runs_by_width: dict[float, dict[str, list]],
    label: Callable[[str], str],
    with_fall_back: bool = True,
    trusted: tuple[str, ...] = (),
) -> list[dict]:
    """One row per (width, method): the numbers of the figure and the table."""
    rows = []
    for width in sorted(runs_by_width):
        for method, runs in runs_by_width[width].items():
            finals = np.array([r.final["escaped_frac"] for r in runs])
            ever = [max(x["escaped_frac"] for x in r.rows) >= MOSTLY for r in runs]
            fell = [e and f < MOSTLY for e, f in zip(ever, finals, strict=True)]
            k, n = int((finals >= MOSTLY).sum()), len(runs)
            row = {
                "width_over_reach": width,
                "objective": method,
                "method": label(method),
                "runs": n,
                "runs_escaped": k,
                "runs_escaped_ci95": list(wilson(k, n)),
                "escaped_frac_mean": float(finals.mean()),
                "escaped_frac_std": float(finals.std()),
                "runs_ever_mostly_escaped": int(sum(ever)),
                "runs_fell_back": int(sum(fell)),
                "fitness_mean": float(np.mean([r.final["fitness_mean"] for r in runs])),
            }
            if with_fall_back:
                shares = [
                    s for r in runs for s in trapped_top_share(r.path, trusted) if s["trapped_share"] < MOSTLY
                ]
                row["majority_out_snapshots"] = len(shares)
                over = sum(s["trapped_top_share"] > s["trapped_share"] for s in shares)
                row["trapped_over_represented"] = over
                for key in ("trapped_share", "trapped_top_share"):
                    row[f"{key}_mean"] = float(np.mean([s[key] for s in shares])) if shares else None
            rows.append(row)
    return rows


def sweep_figure(task: str, rows: list[dict], colour: Callable[[str], str | None], out_dir: Path) -> Path:
    """Per method against width / reach: (a) runs mostly past the wall, (b) mean final escaped fraction."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    for objective in dict.fromkeys(r["objective"] for r in rows):
        mine = [r for r in rows if r["objective"] == objective]
        method = mine[0]["method"]
        x = np.array([r["width_over_reach"] for r in mine])
        frac = np.array([r["runs_escaped"] / r["runs"] for r in mine])
        lo, hi = np.array([r["runs_escaped_ci95"] for r in mine]).T
        c = colour(objective)
        a.errorbar(x, frac, yerr=[frac - lo, hi - frac], color=c, marker="o", capsize=3, label=method)
        mean = np.array([r["escaped_frac_mean"] for r in mine])
        std = np.array([r["escaped_frac_std"] for r in mine])
        b.errorbar(x, mean, yerr=std, color=c, marker="o", capsize=3, label=method)
    a.set_ylabel("runs ending mostly past the wall (95% Wilson)")
    b.set_ylabel("final escaped fraction (mean ± std over seeds)")
    for ax in (a, b):
        ax.set_xlabel("trap width / reach")
        ax.set_ylim(-0.05, 1.05)
        ax.legend()
    fig.suptitle(f"{task}: escape against trap size")
    fig.tight_layout()
    path = out_dir / f"{task}_trap_law.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def sweep_table(task: str, rows: list[dict]) -> str:
    head = [
        "width / reach", "method", "runs mostly escaped (95% CI)", "final escaped fraction",
        "ever mostly escaped", "fell back", "final fitness",
        "majority out: trapped share of population / of top 10% (snapshots over-represented)",
    ]  # fmt: skip
    lines = [f"### {task}: trap-size law", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        lo, hi = r["runs_escaped_ci95"]
        shares = "—"
        if r.get("trapped_share_mean") is not None:
            pop, top = r["trapped_share_mean"], r["trapped_top_share_mean"]
            over, n = r["trapped_over_represented"], r["majority_out_snapshots"]
            shares = f"{pop:.2f} / {top:.2f} ({over} of {n})"
        cells = [
            f"{r['width_over_reach']:.3f}",
            r["method"],
            f"{r['runs_escaped']}/{r['runs']} ({lo:.2f}–{hi:.2f})",
            f"{r['escaped_frac_mean']:.3f} ± {r['escaped_frac_std']:.3f}",
            f"{r['runs_ever_mostly_escaped']}/{r['runs']}",
            f"{r['runs_fell_back']}/{r['runs']}",
            f"{r['fitness_mean']:.2f}",
            shares,
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
