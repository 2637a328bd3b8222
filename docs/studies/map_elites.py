"""An archive of policies beside one search distribution, from finished runs (``docs/studies/map-elites.md``).

``python -m docs.studies.map_elites DIR [DIR ...] --out OUT`` writes ``OUT/map_elites.json`` and prints a
table per trap width: per method, the runs that escaped (some measured centre ends beyond ``ESCAPE_X``,
the front wall's far side; a 95% Wilson interval), those whose last centre ends there, and the final
coverage, QD score and best fitness of the archive of measured centres (mean ± std over the runs), and
each seed's best fitness beside QE-ES's final centre fitness. It reads the rows every run writes
(``qe.run.qd``): ``+experiment=map_elites_point``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from qe.analysis.outcomes import wilson
from qe.analysis.runs import NoRuns, Run, find_runs

ESCAPE_X = 6.0  # m: past the front wall (5.5 m; a robot pressed against it ends at 5.45 m)
MEASURES = ("coverage", "qd_score", "best_fitness")


def width_of(run: Run) -> float:
    return float(run.config["env"]["task"]["make_env"]["trap"]["width"])


def run_summary(run: Run) -> dict:
    """One run's escape and final QD measures, from its metrics rows."""
    last = run.rows[-1]
    return {
        "run": run.path.name,
        "method": run.label,
        "seed": run.seed,
        "width": width_of(run),
        "generations": run.generations,
        "env_steps": last["env_steps"],
        "escaped": last["best_fitness"] > ESCAPE_X,
        "ends_out": last["center_fitness"] > ESCAPE_X,
        "first_escape": next((r["generation"] for r in run.rows if r["best_fitness"] > ESCAPE_X), None),
        "center_fitness": last["center_fitness"],
        **{key: last[key] for key in MEASURES},
    }


def method_rows(runs: list[dict]) -> dict:
    """Per method (in the order met): runs, escapes with their interval, and each measure's spread."""
    out: dict[str, dict] = {}
    for method in dict.fromkeys(r["method"] for r in runs):
        mine = [r for r in runs if r["method"] == method]
        k, n, ends = sum(r["escaped"] for r in mine), len(mine), sum(r["ends_out"] for r in mine)
        row = {"runs": n, "generations": min(r["generations"] for r in mine), "escaped": k,
               "escaped_ci95": list(wilson(k, n)), "ends_out": ends, "ends_out_ci95": list(wilson(ends, n)),
               "env_steps": int(np.mean([r["env_steps"] for r in mine]))}  # fmt: skip
        for key in MEASURES:
            values = np.array([r[key] for r in mine])
            row[key] = {
                "mean": float(values.mean()),
                "std": float(values.std()),
                "median": float(np.median(values)),
            }
        out[method] = row
    return out


def summarise(runs: list[Run]) -> dict:
    """Every run's summary and, per trap width, the methods' rows and each seed's best fitness beside
    QE-ES's final centre fitness (the archive keeping what QE-ES falls back from)."""
    each = sorted((run_summary(r) for r in runs), key=lambda r: (r["width"], r["method"], r["seed"]))
    by_width = {}
    for width in sorted({r["width"] for r in each}):
        mine = [r for r in each if r["width"] == width]
        qe = {r["seed"]: r["center_fitness"] for r in mine if r["method"] == "QE-ES"}
        kept = {
            m: sum(r["best_fitness"] >= qe[r["seed"]] for r in mine if r["method"] == m and r["seed"] in qe)
            for m in dict.fromkeys(r["method"] for r in mine)
        }
        by_width[str(width)] = {"methods": method_rows(mine), "best_vs_qe_es_final_centre": kept}
    return {"runs": each, "by_width": by_width}


def table(summary: dict) -> str:
    """A markdown table per trap width: escapes and the final QD measures, method by method."""
    lines = []
    for width, got in summary["by_width"].items():
        lines += [
            f"trap width / reach {width}",
            "",
            "| method | runs | generations | env steps | escaped (95% CI) | final centre out | coverage "
            "| QD score | best fitness |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for method, row in got["methods"].items():
            n, (lo, hi) = row["runs"], row["escaped_ci95"]
            cells = [f"{row[k]['mean']:.4g} ± {row[k]['std']:.2g}" for k in MEASURES]
            lines.append(
                f"| {method} | {n} | {row['generations']} | {row['env_steps'] / 1e6:.1f} M | "
                f"{row['escaped']}/{n} ({lo:.2f}–{hi:.2f}) | {row['ends_out']}/{n} | "
                + " | ".join(cells)
                + " |"
            )
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(
        prog="python -m docs.studies.map_elites", description=__doc__.splitlines()[0]
    )
    parser.add_argument("dirs", nargs="+", type=Path, help="run or multirun directories")
    parser.add_argument("--out", type=Path, required=True, help="where map_elites.json is written")
    args = parser.parse_args(argv)
    try:
        runs = find_runs(args.dirs)
        if not runs:
            raise NoRuns(args.dirs)
    except NoRuns as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    missing = [r.path.name for r in runs if "best_fitness" not in r.rows[-1]]
    if missing:
        print(
            f"error: {missing[0]} has no QD measures (best_fitness): a run of an earlier version",
            file=sys.stderr,
        )
        sys.exit(2)
    summary = summarise(runs)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "map_elites.json").write_text(json.dumps(summary, indent=1))
    print(table(summary))
    return summary


if __name__ == "__main__":
    main()
