"""The paper's figures from finished runs: ``python -m qe.analysis.report DIR... [--out OUT]``.

DIR is a run directory or any folder above runs (a Hydra multirun). Writes to OUT (default DIR/report):
per run, the 2-D histogram of the last generation's final (x, y) (walls drawn on deceptive tasks); per task,
learning curves of the population mean fitness (mean ± std over seeds) per method and box + strip plots of
the last generation's population mean per method; and ``summary.md``, a table per task and method. Runs of a
task that differ in trap width (a trap sweep) are reported per width, and the trap-size law figure and
table (``qe.analysis.outcomes``) are added.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from omegaconf import OmegaConf  # noqa: E402

from .outputs import METRICS, read_rows  # noqa: E402
from .plots import final_position_histogram  # noqa: E402
from .trap_law import sweep_figure, sweep_rows, sweep_table, trap_width  # noqa: E402
from .trust import UntrustedConfig  # noqa: E402

METHODS = {  # config name → (the paper's label, colour), in the paper's order
    "es": ("ES", "#1f77b4"),
    "evolvability": ("E-ES", "#ff7f0e"),
    "entropy_evolvability": ("E-ES (entropy)", "#d62728"),
    "quality_evolvability": ("QE-ES", "#2ca02c"),
    "quality_entropy_evolvability": ("QE-ES (entropy)", "#9467bd"),
    "novelty": ("NS-ES", "#8c564b"),
    "novelty_fitness": ("NSR-ES", "#e377c2"),
    "novelty_fitness_adaptive": ("NSRA-ES", "#7f7f7f"),
    "quality_novelty": ("QN-ES", "#bcbd22"),
    "quality_evolvability_novelty": ("QEN-ES", "#17becf"),
}


def label(method: str) -> str:
    return METHODS.get(method, (method, None))[0]


def colour(method: str) -> str | None:
    return METHODS.get(method, (None, None))[1]


def method_order(methods) -> list[str]:
    known = [m for m in METHODS if m in methods]
    return known + sorted(m for m in methods if m not in METHODS)


@dataclass
class Run:
    """One finished (or stopped) run: its config names, its metrics rows and its last population."""

    path: Path
    method: str
    task: str
    seed: int
    rows: list[dict]
    width: float | None = None  # trap width / reach, where the task's trap is given relative to the reach

    @property
    def final(self) -> dict:
        return self.rows[-1]

    def last_population(self) -> dict[str, np.ndarray] | None:
        files = sorted((self.path / "population").glob("gen_*.npz"))
        if not files:
            return None
        with np.load(files[-1]) as data:
            return {k: data[k] for k in data.files}


def find_runs(dirs: list[Path]) -> list[Run]:
    """Every directory under ``dirs`` with a metrics.jsonl and Hydra's .hydra/config.yaml. A line of
    metrics.jsonl that is not a row (cut short by a kill, or damaged) is left out, and named on stderr."""
    runs = []
    for metrics in sorted({m for d in dirs for m in Path(d).rglob(METRICS)}):
        path = metrics.parent
        config = path / ".hydra" / "config.yaml"
        rows, skipped = read_rows(metrics)
        if skipped:
            lines = ", ".join(map(str, skipped))
            print(f"warning: {metrics}: left out line {lines} (not a metrics row: cut short or damaged)",
                  file=sys.stderr)  # fmt: skip
        if not config.exists() or not rows:
            continue
        cfg = OmegaConf.load(config)
        run = Run(path, str(cfg.objective.name), str(cfg.env.name), int(cfg.seed), rows, trap_width(path))
        runs.append(run)
    return runs


def swept_tasks(runs: list[Run]) -> set[str]:
    """Tasks whose runs differ in trap width: a trap sweep."""
    widths: dict[str, set] = {}
    for run in runs:
        widths.setdefault(run.task, set()).add(run.width)
    return {task for task, ws in widths.items() if len(ws) > 1}


def group(runs: list[Run]) -> dict[str, dict[str, list[Run]]]:
    """task → method → runs (sorted by seed); a swept task is split by width, as ``<task>_w<width>``."""
    swept = swept_tasks(runs)
    out: dict[str, dict[str, list[Run]]] = {}
    for run in sorted(runs, key=lambda r: (r.task, r.width or 0.0, r.method, r.seed)):
        task = f"{run.task}_w{run.width:g}" if run.task in swept else run.task
        out.setdefault(task, {}).setdefault(run.method, []).append(run)
    return out


def trap_law(runs: list[Run], out_dir: Path, trusted: tuple[str, ...] = ()) -> tuple[dict, list[str]]:
    """The trap-size law of every swept task: rows per (width, method), a figure and a table."""
    summary, sections = {}, []
    for task in sorted(swept_tasks(runs)):
        by_width: dict[float, dict[str, list[Run]]] = {}
        for run in sorted(runs, key=lambda r: (r.method, r.seed)):
            if run.task == task:
                by_width.setdefault(run.width, {}).setdefault(run.method, []).append(run)
        by_width = {w: {m: by_width[w][m] for m in method_order(by_width[w])} for w in by_width}
        rows = sweep_rows(by_width, label, trusted=trusted)
        figure = sweep_figure(task, rows, colour, out_dir)
        summary[task] = rows
        sections += [sweep_table(task, rows), f"![{task} trap-size law]({figure.name})", ""]
    return summary, sections


def run_histogram(run: Run, task: str, out_dir: Path) -> Path | None:
    """The last generation's final (x, y) of one run, as ``runs/<task>_<method>_s<seed>.png`` (``task`` as
    grouped: a swept task's name carries the width)."""
    pop = run.last_population()
    if pop is None or pop["bc"].ndim != 2 or pop["bc"].shape[1] != 2:
        return None
    title = f"{label(run.method)} on {task}, seed {run.seed}, generation {run.final['generation']}"
    path = out_dir / "runs" / f"{task}_{run.method}_s{run.seed}.png"
    return final_position_histogram(pop["bc"], path, walls=pop.get("walls"), title=title)


def learning_curves(task: str, by_method: dict[str, list[Run]], out_dir: Path) -> Path:
    """Population mean fitness per generation: mean ± std over the seeds of each method."""
    fig, ax = plt.subplots(figsize=(6, 4))
    for method in method_order(by_method):
        runs = by_method[method]
        n = min(len(r.rows) for r in runs)
        curves = np.array([[row["fitness_mean"] for row in r.rows[:n]] for r in runs])
        gens = [row["generation"] for row in runs[0].rows[:n]]
        mean, std = curves.mean(axis=0), curves.std(axis=0)
        ax.plot(gens, mean, color=colour(method), label=f"{label(method)} ({len(runs)} runs)")
        ax.fill_between(gens, mean - std, mean + std, color=colour(method), alpha=0.2, linewidth=0)
    ax.set_xlabel("generation")
    ax.set_ylabel("population mean fitness")
    ax.set_title(task)
    ax.legend()
    fig.tight_layout()
    return _save(fig, out_dir / f"{task}_learning_curves.png")


def final_box_strip(task: str, by_method: dict[str, list[Run]], out_dir: Path) -> Path:
    """Box plot and the runs as points: the last generation's population mean fitness per method."""
    methods = method_order(by_method)
    values = [[r.final["fitness_mean"] for r in by_method[m]] for m in methods]
    fig, ax = plt.subplots(figsize=(1.6 + 1.3 * len(methods), 4))
    box = ax.boxplot(values, patch_artist=True, widths=0.5, showfliers=False, medianprops={"color": "k"})
    ax.set_xticks(range(1, len(methods) + 1), [label(m) for m in methods])
    rng = np.random.default_rng(0)
    for i, (method, vals) in enumerate(zip(methods, values, strict=True), start=1):
        box["boxes"][i - 1].set(facecolor=colour(method) or "0.8", alpha=0.35)
        ax.scatter(i + rng.uniform(-0.12, 0.12, len(vals)), vals, color=colour(method), zorder=3, s=18)
    ax.set_ylabel("last generation's population mean fitness")
    ax.set_title(task)
    fig.tight_layout()
    return _save(fig, out_dir / f"{task}_final_fitness.png")


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def summary_rows(by_method: dict[str, list[Run]]) -> list[dict]:
    """Per method: runs, final fitness mean ± std over runs, final evolvability, and where the task has a
    trap, the mean final escaped fraction, the runs whose final population is mostly past the wall and
    the runs that had any offspring past it in any generation."""
    out = []
    for method in method_order(by_method):
        runs = by_method[method]
        fitness = np.array([r.final["fitness_mean"] for r in runs])
        evolvability = np.array([r.final["evolvability"] for r in runs])
        row = {
            "method": label(method),
            "runs": len(runs),
            "generations": min(r.final["generation"] + 1 for r in runs),
            "fitness_mean": float(fitness.mean()),
            "fitness_std": float(fitness.std()),
            "evolvability_mean": float(evolvability.mean()),
            "evolvability_std": float(evolvability.std()),
        }
        if all("escaped_frac" in r.final for r in runs):
            finals = np.array([r.final["escaped_frac"] for r in runs])
            row["escaped_frac_mean"] = float(finals.mean())
            row["runs_escaped"] = int((finals >= 0.5).sum())
            row["runs_ever_escaped"] = sum(any(x["escaped_frac"] > 0 for x in r.rows) for r in runs)
        out.append(row)
    return out


def summary_table(task: str, rows: list[dict]) -> str:
    trap = all("escaped_frac_mean" in r for r in rows)
    head = ["method", "runs", "generations", "final fitness (mean ± std)", "final evolvability"]
    if trap:
        head += ["final escaped fraction", "runs mostly escaped", "runs ever escaped"]
    lines = [f"### {task}", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [
            r["method"],
            str(r["runs"]),
            str(r["generations"]),
            f"{r['fitness_mean']:.3f} ± {r['fitness_std']:.3f}",
            f"{r['evolvability_mean']:.3f} ± {r['evolvability_std']:.3f}",
        ]
        if trap:
            n = r["runs"]
            cells += [
                f"{r['escaped_frac_mean']:.3f}",
                f"{r['runs_escaped']}/{n}",
                f"{r['runs_ever_escaped']}/{n}",
            ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def report(dirs: list[Path], out_dir: Path, trusted: tuple[str, ...] = ()) -> dict:
    """Write every figure and summary.md for the runs under ``dirs``; returns the summary per task.
    ``trusted``: ``_target_``s of the user's own that the runs' objectives and rankers may name
    (``qe.analysis.trust``)."""
    runs = find_runs(dirs)
    if not runs:
        raise SystemExit(
            f"no runs (a metrics.jsonl beside .hydra/config.yaml) under {[str(d) for d in dirs]}"
        )
    out_dir.mkdir(parents=True, exist_ok=True)
    summary, sections = {}, ["# Summary", "", f"{len(runs)} runs from {', '.join(str(d) for d in dirs)}.", ""]
    for task, by_method in group(runs).items():
        curves = learning_curves(task, by_method, out_dir)
        box = final_box_strip(task, by_method, out_dir)
        hists = [
            p for runs_ in by_method.values() for p in (run_histogram(r, task, out_dir) for r in runs_) if p
        ]
        summary[task] = summary_rows(by_method)
        sections += [summary_table(task, summary[task]), f"![{task} learning curves]({curves.name})"]
        sections += [f"![{task} final fitness]({box.name})", ""]
        sections += [f"![{p.stem}](runs/{p.name})" for p in hists] + [""]
    law, law_sections = trap_law(runs, out_dir, trusted)
    if law:
        summary["trap_law"] = law
        sections += law_sections
    (out_dir / "summary.md").write_text("\n".join(sections))
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=1))
    return summary


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m qe.analysis.report", description=__doc__.splitlines()[0])
    parser.add_argument("dirs", nargs="+", type=Path, help="run or multirun directories")
    parser.add_argument("--out", type=Path, help="where to write (default: the first DIR/report)")
    parser.add_argument(
        "--trust",
        action="append",
        default=[],
        metavar="TARGET",
        help="a _target_ of yours that the runs' objectives and rankers may name (repeatable)",
    )
    args = parser.parse_args(argv)
    out = args.out or args.dirs[0] / "report"
    try:
        report(args.dirs, out, tuple(args.trust))
    except UntrustedConfig as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    print(f"wrote {out / 'summary.md'}")


if __name__ == "__main__":
    main()
