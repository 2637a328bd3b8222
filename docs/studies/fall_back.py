"""The fall-back study's numbers, read from finished runs (``docs/studies/fall-back.md``).

``python -m docs.studies.fall_back DIR [DIR ...] --out OUT`` writes ``OUT/fall_back.json``, every run's
escaped fraction by generation (``OUT/escaped_curves.png``) and, for every run that fell back,
``OUT/fall_back_<run>.png``, and prints the tables. It reads what the point robot's runs record: the
metrics rows (``escaped_frac``, ``outside_frac``, ``distance_mean``, the unicycle's saturation shares,
``identical_bc_share``, ``evolvability``, ``grad_norm``) and, where the run kept every generation's
population (``output.population_every=1``), each offspring's final position, utility and noise. It is a
study's code: it knows the trap, which the framework does not.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import torch
from omegaconf import OmegaConf

from qe.algorithm.rankers.nsga2 import NSGA2Ranker, crowding_distance, pareto_fronts
from qe.analysis.outcomes import MOSTLY, selection_of, wilson
from qe.analysis.render import centre_policy
from qe.analysis.runs import NoRuns, Run, find_runs
from qe.analysis.trust import rebuild
from qe.envs.point import PointState, PointWorld, TrapShape
from qe.evaluation.records import Evaluation
from qe.run.outputs import read_checkpoint

#: how a generation counts as "out" under each measure, from its metrics row and the front wall's far face
MEASURES = {
    "past the wall": lambda row, wall: row["escaped_frac"] >= MOSTLY,
    "outside the U": lambda row, wall: row["outside_frac"] >= MOSTLY,
    "mean distance": lambda row, wall: row["distance_mean"] > wall,
}
#: where an offspring's final position lies, in the order the tables give them
PLACES = ("past the wall", "beside the U", "in the U", "short of the U", "behind the start")
WINDOW = 10  # generations before a run's peak and after its fall that the diagnosis reads
COLLAPSED = 0.99  # a population with at least this share of identical BCs has collapsed


def wall_x(run: Run) -> float:
    """The front wall's far face: the largest x of the trap's boxes."""
    return max(box[1] for box in run.geometry()["boxes"])


def trap_outline(run: Run) -> tuple[float, float, float]:
    """(the side walls' start, the front wall's far face, the outer half-width) of the U."""
    boxes = np.array(run.geometry()["boxes"])
    return float(boxes[:, 0].min()), float(boxes[:, 1].max()), float(np.abs(boxes[:, 2:]).max())


def places(run: Run, bc: np.ndarray) -> np.ndarray:
    """Each final position's place (an index into ``PLACES``)."""
    x0, x1, w = trap_outline(run)
    x, y = bc[:, 0], np.abs(bc[:, 1])
    within = (x >= x0) & (x <= x1) & (y <= w)
    out = np.full(len(bc), PLACES.index("short of the U"))
    out[x > x1] = PLACES.index("past the wall")
    out[(x > x0) & (x <= x1) & (y > w)] = PLACES.index("beside the U")
    out[within] = PLACES.index("in the U")
    out[x < 0] = PLACES.index("behind the start")
    return out


def world_of(run: Run, dynamics: str | None = None) -> PointWorld:
    """The run's point robot, from its config's plain values (``dynamics``: in place of the config's, for
    runs made before the clamped robot had its own name)."""
    make_env = OmegaConf.to_container(OmegaConf.create(run.config).env.task.make_env, resolve=True)
    settings = {k: v for k, v in make_env.items() if k[0] != "_"}
    settings["dynamics"] = dynamics or settings["dynamics"]
    trap = settings.pop("trap", None)
    trap = TrapShape(**{k: v for k, v in trap.items() if not k.startswith("_")}) if trap else None
    return PointWorld(**settings, trap=trap)


def at_start(world: PointWorld, n: int) -> PointState:
    """``n`` of the world's robots at the start of episode seed 0."""
    return PointState.initial(world.directions(torch.zeros(n, dtype=torch.int64)), world.counters)


def with_outside(run: Run) -> list[dict]:
    """The run's rows, ``outside_frac`` recomputed from each saved population by the robot's own
    ``outside`` (so that runs made before its definition changed are measured as the new ones)."""
    world, rows = world_of(run), [dict(row) for row in run.rows]
    for g, arrays in run.populations():
        rows[g]["outside_frac"] = float(world.outside(np.asarray(arrays["bc"], np.float32)).mean())
    return rows


def measure_counts(runs: list[Run]) -> dict:
    """Per measure: the runs ever out, ending out (with its 95% Wilson interval) and falling back (ever
    out, not at the end)."""
    out = {}
    for name, is_out in MEASURES.items():
        ever = ends = 0
        for run in runs:
            flags = [is_out(row, wall_x(run)) for row in run.rows]
            ever += any(flags)
            ends += flags[-1]
        low, high = wilson(ends, len(runs))
        out[name] = {"runs": len(runs), "ever_out": ever, "ends_out": ends, "ends_out_low": low,
                     "ends_out_high": high, "fell_back": ever - ends}  # fmt: skip
    return out


def stretches(flags: list[bool]) -> list[tuple[int, int]]:
    """The (first, last + 1) generations of each stretch of consecutive generations flagged."""
    out, start = [], None
    for g, flag in enumerate([*flags, False]):
        if flag and start is None:
            start = g
        elif not flag and start is not None:
            out.append((start, g))
            start = None
    return out


def escape_history(run: Run) -> dict:
    """How a run's escapes (stretches mostly past the wall) went: how many, the first one's start, the
    share of generations mostly out from then on, and whether the run ends out."""
    flags = [row["escaped_frac"] >= MOSTLY for row in run.rows]
    spans = stretches(flags)
    first = spans[0][0] if spans else None
    return {
        "escapes": len(spans),
        "first_out": first,
        "out_share_after_first": float(np.mean(flags[first:])) if spans else 0.0,
        "longest_escape": max((b - a for a, b in spans), default=0),
        "ends_out": flags[-1],
    }


def dead_zone(run: Run, dynamics: str | None = None) -> dict:
    """The run's flat regions: its largest share of identical BCs, when (if ever) the population
    collapsed for good, and the saturation shares and evolvability then and at the end."""
    rows = run.rows
    identical = [row["identical_bc_share"] for row in rows]
    collapse = None
    for g in range(len(rows) - 1, -1, -1):
        if identical[g] < COLLAPSED:
            break
        collapse = g
    keys = ("throttle_saturated_mean", "steer_saturated_mean", "at_rest_mean", "evolvability", "grad_norm")
    at = rows[collapse] if collapse is not None else None
    return {
        "run": run.path.name,
        "method": run.label,
        "seed": run.seed,
        "identical_bc_share_max": max(identical),
        "collapse_generation": collapse,
        **{f"{k}_at_collapse": (at[k] if at else None) for k in keys},
        **{f"{k}_final": rows[-1][k] for k in keys},
        "centre": centre_actions(run, dynamics) if collapse is not None else None,
    }


def centre_actions(run: Run, dynamics: str | None = None) -> dict:
    """The final centre's own episode (noiseless, on the run's robot, with its observation statistics):
    its first action, the share of steps with the throttle at or below zero and with the steering beyond
    ±1, and where it ends."""
    world = world_of(run, dynamics)
    state = read_checkpoint(run.path / "checkpoint.pt")
    policy, norm = centre_policy(run.config, state, world.obs_dim, world.act_dim)
    mean, std = norm.frozen()
    s, actions = at_start(world, 1), []
    for _ in range(world.max_steps):
        action = policy(norm.normalize(world.results(s)["observation"], mean, std))[0].clone()
        actions.append(action)
        world.advance(s, action[None])
    a = torch.stack(actions).double()
    return {
        "first_action": a[0].tolist(),
        "throttle_at_or_below_zero": float((a[:, 0] <= 0).double().mean()),
        "steer_beyond_one": float((a[:, 1].abs() >= 1).double().mean()),
        "final_position": world.results(s)["bc"][0].tolist(),
    }


def run_summary(run: Run) -> dict:
    """One run's line: the escaped fraction (final, largest), the other two measures at the end, the
    shares of identical BCs and of steps at rest in the first and last generations, and the evolvability."""
    first, last = run.rows[0], run.rows[-1]
    return {
        "run": run.path.name, "method": run.label, "seed": run.seed,
        "escaped_final": last["escaped_frac"], "escaped_max": max(r["escaped_frac"] for r in run.rows),
        "outside_final": last["outside_frac"], "distance_final": last["distance_mean"],
        "identical_first": first["identical_bc_share"], "identical_final": last["identical_bc_share"],
        "at_rest_first": first["at_rest_mean"], "at_rest_final": last["at_rest_mean"],
        "fitness_final": last["fitness_mean"], "evolvability_final": last["evolvability"],
        **escape_history(run),
    }  # fmt: skip


def markdown(rows: list[dict]) -> str:
    """Rows of equal keys as a markdown table, numbers to 3 decimals."""
    keys = list(rows[0])
    cell = lambda v: f"{v:.3f}" if isinstance(v, float) else str(v)  # noqa: E731
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    return "\n".join([*lines, *("| " + " | ".join(cell(r[k]) for k in keys) + " |" for r in rows)])


def returns(run: Run) -> list[tuple[int, int]]:
    """(peak, first generation below half) of every stretch mostly past the wall that ended before the
    run did: each time a population mostly out went back, whether or not it got out again."""
    escaped = np.array([row["escaped_frac"] for row in run.rows])
    return [
        (a + int(np.argmax(escaped[a:b])), b)
        for a, b in stretches(list(escaped >= MOSTLY))
        if b < len(escaped)
    ]


def fall_backs(run: Run) -> list[tuple[int, int]]:
    """(peak, fall) of the run's fall-back under "past the wall": its last return (``returns``), where the
    run ends not mostly out."""
    return returns(run)[-1:] if run.rows[-1]["escaped_frac"] < MOSTLY else []


def returns_summary(run: Run, noise) -> list[dict]:
    """``fall_back_summary`` of every return of the run (``returns``), from one pass over its snapshots."""
    spans = returns(run)
    wanted = sorted({g for peak, fall in spans for g in range(max(0, peak - WINDOW), fall)})
    by_generation = {row["generation"]: row for row in diagnose(run, wanted, noise)}
    return [
        fall_back_summary(
            {
                "run": run.path.name,
                "peak": peak,
                "fall": fall,
                "generations": [
                    by_generation[g] for g in range(max(0, peak - WINDOW), fall) if g in by_generation
                ],
            }
        )
        for peak, fall in spans
    ]


def returns_table(lines: list[dict]) -> dict:
    """Over returns: how many, and in how many of those with mixed generations in their fall the
    not-escaped were over-represented in the top tenth, the utilities weighed the escaped below their
    share, and the step pointed away from the escape."""
    fell = [x for x in lines if x["fall: generations"] > 0]
    count = lambda test: sum(1 for x in fell if test(x))  # noqa: E731
    return {
        "returns": len(lines),
        "with mixed fall generations": len(fell),
        "not escaped over-represented at the top": count(
            lambda x: x["fall: not escaped, top tenth"] > x["fall: not escaped, population"]
        ),
        "utility on escaped below their share": count(
            lambda x: x["fall: utility on escaped − their share"] < 0
        ),
        "step away from the escape (cos < 0)": count(lambda x: x["fall: cos"] < 0),
        "median fall cos": float(np.median([x["fall: cos"] for x in fell])) if fell else float("nan"),
        "median rise cos": float(np.nanmedian([x["rise: cos"] for x in fell])) if fell else float("nan"),
    }


def noise_of(run: Run):
    """The run's noise table, rebuilt from its config (the project's own class only)."""
    return rebuild(run.config, "noise", "noise")


def diagnose(run: Run, generations: list[int], noise) -> list[dict]:
    """Per saved generation in ``generations``: where the first front and the top utility tenth lie, the
    positive utility mass on escaped offspring, and cos(gradient, escaped − trapped noise direction)."""
    selection, rows = selection_of(run), []
    wanted = set(generations)
    for g, arrays in run.populations():
        if g not in wanted or "utilities" not in arrays:
            continue
        bc, u = arrays["bc"], arrays["utilities"]
        escaped = arrays["escaped"].astype(bool)
        ev = Evaluation(torch.arange(len(u)), torch.as_tensor(arrays["fitness"]), torch.as_tensor(bc))
        front = pareto_fronts(selection.scores(ev).numpy())
        top = np.argsort(-u, kind="stable")[: max(1, len(u) // 10)]
        where = places(run, bc)
        positive = np.clip(u, 0, None)
        row = {"generation": g, "escaped_share": float(escaped.mean())}
        for name, members in (("first_front", np.flatnonzero(front == 0)), ("top_tenth", top)):
            row[f"{name}_size"] = len(members)
            row[f"{name}_places"] = {p: float((where[members] == i).mean()) for i, p in enumerate(PLACES)}
        row["utility_share_escaped"] = float(positive[escaped].sum() / positive.sum())
        trapped_top = top[~escaped[top]]
        if isinstance(selection.ranker, NSGA2Ranker) and len(trapped_top):
            crowd = crowding_distance(selection.scores(ev).numpy(), front, selection.ranker.normalization)
            row["top_tenth_not_escaped_at_front_ends"] = float(np.isinf(crowd[trapped_top]).mean())
            row["first_front_not_escaped"] = float((~escaped[front == 0]).mean())
        if escaped.any() and (~escaped).any():
            eps = noise.get(torch.as_tensor(arrays["noise_offset"]), arrays["center"].shape[0]).double()
            eps = eps * torch.as_tensor(arrays["noise_sign"]).double()[:, None]
            direction = eps[torch.as_tensor(escaped)].mean(0) - eps[torch.as_tensor(~escaped)].mean(0)
            grad = (torch.as_tensor(u)[:, None] * eps).sum(0)  # the step's direction, g ∝ Σ u_i s_i ε_i
            row["cos_gradient_escape"] = float(torch.nn.functional.cosine_similarity(grad, direction, dim=0))
        rows.append(row)
    return rows


def figure(run: Run, peak: int, fall: int, path: Path) -> None:
    """Offspring final positions coloured by utility, at four generations from before the peak to the fall."""
    shown = sorted({max(0, peak - WINDOW // 2), peak, (peak + fall) // 2, fall})
    saved = dict(run.populations())
    shown = [g for g in shown if g in saved and "utilities" in saved[g]]
    if not shown:
        return
    every = np.concatenate([saved[g]["bc"] for g in shown] + [np.array(run.geometry()["boxes"])[:, [0, 2]]])
    r = float(np.abs(every).max()) * 1.05 + 1.0
    fig, axes = plt.subplots(1, len(shown), figsize=(4 * len(shown), 4.3), squeeze=False)
    for ax, g in zip(axes[0], shown, strict=True):
        bc, u = saved[g]["bc"], saved[g]["utilities"]
        for x_lo, x_hi, y_lo, y_hi in run.geometry()["boxes"]:
            ax.add_patch(plt.Rectangle((x_lo, y_lo), x_hi - x_lo, y_hi - y_lo, color="0.3"))
        sc = ax.scatter(bc[:, 0], bc[:, 1], c=u, cmap="coolwarm", s=4, vmin=-0.5, vmax=0.5)
        ax.set_title(f"gen {g}: {saved[g]['escaped'].mean():.0%} past the wall", fontsize=10)
        ax.set_aspect("equal")
        ax.set_xlim(-r, r)
        ax.set_ylim(-r, r)
    fig.colorbar(sc, ax=axes[0].tolist(), label="utility")
    fig.suptitle(f"{run.label}, seed {run.seed}: a fall-back (peak {peak}, below half at {fall})")
    fig.savefig(path, dpi=80)
    plt.close(fig)


def curves(methods: dict[str, list[Run]], path: Path) -> None:
    """The escaped fraction of every run by generation (outside the U dotted): a column per method, a row
    per seed."""
    rows = max(len(runs) for runs in methods.values())
    fig, axes = plt.subplots(rows, len(methods), figsize=(6 * len(methods), 1.1 * rows + 0.8),
                             squeeze=False, sharex=True, sharey=True)  # fmt: skip
    for col, (label, runs) in enumerate(methods.items()):
        axes[0][col].set_title(f"{label}: past the wall (outside the U dotted)", fontsize=10)
        for row, ax in enumerate(axes[:, col]):
            if row >= len(runs):
                ax.axis("off")
                continue
            run = runs[row]
            ax.plot([r["escaped_frac"] for r in run.rows], color="C0", lw=0.8)
            ax.plot([r["outside_frac"] for r in run.rows], color="C1", lw=0.6, ls=":")
            ax.axhline(MOSTLY, color="0.6", lw=0.5)
            ax.set_ylim(-0.05, 1.05)
            ax.text(0.005, 0.8, f"seed {run.seed}", transform=ax.transAxes, fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("generation")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def study(dirs: list[Path], out: Path, dynamics: str | None = None, returns_everywhere: bool = False) -> dict:
    """Every table of the study from the runs under ``dirs``; figures into ``out``. With
    ``returns_everywhere``, every return of every run is diagnosed too (``returns``), not only the last."""
    runs = find_runs(dirs)
    if not runs:
        raise NoRuns(dirs)
    for run in runs:
        run.rows = with_outside(run)
    out.mkdir(parents=True, exist_ok=True)
    methods = {}
    for run in runs:
        methods.setdefault(run.label, []).append(run)
    result = {"measures": {m: measure_counts(rs) for m, rs in methods.items()},
              "runs": [run_summary(r) for r in runs],
              "dead_zone": [dead_zone(r, dynamics) for r in runs], "fall_backs": []}  # fmt: skip
    curves(methods, out / "escaped_curves.png")
    noise = None
    for run in runs:
        for peak, fall in fall_backs(run):
            noise = noise or noise_of(run)
            window = list(range(max(0, peak - WINDOW), min(run.generations, fall + WINDOW + 1)))
            rows = diagnose(run, window, noise)
            figure(run, peak, fall, out / f"fall_back_{run.path.name}_g{peak}.png")
            result["fall_backs"].append({"run": run.path.name, "method": run.label, "seed": run.seed,
                                         "peak": peak, "fall": fall, "generations": rows})  # fmt: skip
    if returns_everywhere:
        lines = [line for run in runs for line in returns_summary(run, noise or noise_of(run))]
        result["returns"] = {"lines": lines, "table": returns_table(lines)}
    (out / "fall_back.json").write_text(json.dumps(result, indent=1))
    return result


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dirs", nargs="+", type=Path)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--dynamics", help="the runs' robot, where their config predates its name")
    parser.add_argument("--returns", action="store_true", help="diagnose every return, not only fall-backs")
    args = parser.parse_args(argv)
    try:
        result = study(args.dirs, args.out, args.dynamics, args.returns)
    except NoRuns as err:
        print(f"error: {err}", file=sys.stderr)
        raise SystemExit(2) from None
    print(
        markdown(
            [{"method": m, "measure": k, **v} for m, ms in result["measures"].items() for k, v in ms.items()]
        )
    )
    print(markdown(result["runs"]))
    collapsed = [{k: z[k] for k in ("run", "collapse_generation", "grad_norm_at_collapse")} | z["centre"]
                 for z in result["dead_zone"] if z["centre"]]  # fmt: skip
    if collapsed:
        print(markdown(collapsed))
    if result["fall_backs"]:
        print(markdown([fall_back_summary(fb) for fb in result["fall_backs"]]))
    if "returns" in result:
        print(markdown([{"measure": k, "value": v} for k, v in result["returns"]["table"].items()]))
    for fb in result["fall_backs"]:
        print(f"\n{fb['run']}: peak {fb['peak']}, below half at {fb['fall']}")
        print(markdown([diagnosis_line(g) for g in fb["generations"]]))


def fall_back_summary(fb: dict) -> dict:
    """A fall-back in one line: over the rise (the window before the peak) and the fall (from the peak to
    the generation before the first one below half), in the generations holding both escaped and
    not-escaped offspring, the mean share of the not-escaped in the population and in the top utility
    tenth, the mean positive utility mass on escaped offspring against their share, and the mean cosine
    between the step and the escape direction of the noise."""
    peak, fall = fb["peak"], fb["fall"]
    mixed = [g for g in fb["generations"] if "cos_gradient_escape" in g]
    phases = {"rise": [g for g in mixed if g["generation"] < peak],
              "fall": [g for g in mixed if peak <= g["generation"] < fall]}  # fmt: skip
    line = {"run": fb["run"], "peak": peak, "fall": fall, "fall: generations": len(phases["fall"])}
    for phase, gens in phases.items():
        mean = (lambda values: float(np.mean(values))) if gens else (lambda values: float("nan"))
        line[f"{phase}: not escaped, population"] = mean([1 - g["escaped_share"] for g in gens])
        line[f"{phase}: not escaped, top tenth"] = mean(
            [1 - g["top_tenth_places"]["past the wall"] for g in gens]
        )
        line[f"{phase}: utility on escaped − their share"] = mean(
            [g["utility_share_escaped"] - g["escaped_share"] for g in gens]
        )
        line[f"{phase}: cos"] = mean([g["cos_gradient_escape"] for g in gens])
    return line


def diagnosis_line(g: dict) -> dict:
    """One generation of a fall-back's diagnosis, flattened for a table."""
    line = {"generation": g["generation"], "escaped": g["escaped_share"], "front": g["first_front_size"]}
    for name in ("first_front", "top_tenth"):
        for place in ("past the wall", "in the U", "short of the U", "behind the start"):
            line[f"{name.replace('_', ' ')}: {place}"] = g[f"{name}_places"][place]
    line["utility on escaped"] = g["utility_share_escaped"]
    line["not escaped at front ends"] = g.get("top_tenth_not_escaped_at_front_ends", float("nan"))
    line["cos"] = g.get("cos_gradient_escape", float("nan"))
    return line


if __name__ == "__main__":
    main()
