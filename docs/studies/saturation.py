"""Do the PyBullet robots reach the clip's flat region? From finished runs (``docs/studies/fall-back.md``).

``python -m docs.studies.saturation DIR [DIR ...] --out OUT`` writes ``OUT/saturation.json`` and prints a
table: per run, the largest population mean over its generations of the share of steps on which every
actuator's action was past ±1 (``all_saturated_mean``: on such a step no small change of the policy moves
the robot differently), the share of actuator-steps past ±1 (``saturated_mean``) at the first and the last
generation and at its largest, the largest share of offspring with an identical BC, and the final
evolvability and fitness. It reads the rows of runs made with ``env.task.make_env.diagnostics=true``
(``+experiment=saturation``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from qe.analysis.runs import NoRuns, Run, find_runs

THRESHOLD = 0.01  # the prediction: every generation's share of all-saturated steps below 1%


def run_summary(run: Run) -> dict:
    """One run's saturation figures, from its metrics rows."""
    rows = run.rows
    all_sat = [r["all_saturated_mean"] for r in rows]
    sat = [r["saturated_mean"] for r in rows]
    return {
        "run": run.path.name,
        "method": run.label,
        "task": run.task,
        "seed": run.seed,
        "generations": run.generations,
        "all_saturated_max": max(all_sat),
        "all_saturated_max_generation": all_sat.index(max(all_sat)),
        "saturated_first": sat[0],
        "saturated_last": sat[-1],
        "saturated_max": max(sat),
        "identical_bc_share_max": max(r["identical_bc_share"] for r in rows),
        "evolvability_last": rows[-1]["evolvability"],
        "fitness_last": rows[-1]["fitness_mean"],
    }


def study(dirs: list[Path]) -> dict:
    """Every run's figures and whether the prediction held in every generation of every run."""
    runs = [r for r in find_runs(dirs) if "all_saturated_mean" in r.final]
    if not runs:
        raise NoRuns(dirs)
    rows = [run_summary(r) for r in runs]
    return {"runs": rows, "below_threshold_everywhere": all(r["all_saturated_max"] < THRESHOLD for r in rows)}


def markdown(rows: list[dict]) -> str:
    head = ("run", "every actuator saturated, largest", "actuator-steps saturated: first / last / largest",
            "identical BCs, largest", "evolvability, final", "fitness, final")  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = (
            f"{r['method']} {r['task']} {r['seed']}",
            f"{r['all_saturated_max']:.4f} (gen {r['all_saturated_max_generation']})",
            f"{r['saturated_first']:.4f} / {r['saturated_last']:.4f} / {r['saturated_max']:.4f}",
            f"{r['identical_bc_share_max']:.3f}",
            f"{r['evolvability_last']:.3g}",
            f"{r['fitness_last']:.3f}",
        )
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dirs", nargs="+", type=Path)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    try:
        result = study(args.dirs)
    except NoRuns as e:
        print(f"error: {e}", file=sys.stderr)
        raise SystemExit(2) from None
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "saturation.json").write_text(json.dumps(result, indent=1))
    print(markdown(result["runs"]))
    print(f"every generation of every run below {THRESHOLD}: {result['below_threshold_everywhere']}")


if __name__ == "__main__":
    main()
