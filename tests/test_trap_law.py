"""The trap-size law report: Wilson intervals, the re-ranking of saved populations, and a tiny real sweep."""

import json

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from objectives import Fitness, VarianceEvolvability
from qe.algorithm.rankers import NSGA2Ranker
from qe.analysis.report import METHODS, Run, label
from qe.analysis.outcomes import sweep_rows, trapped_top_share, wilson

from .conftest import POINT_FAST, sweep_and_report
from .test_report import shows_data

WIDTHS = ("0.0857143", "0.7")
SEEDS = (0, 1)


@pytest.mark.parametrize(
    "k, n, expected",
    [(0, 10, (0.0, 0.2775)), (10, 10, (0.7225, 1.0)), (5, 10, (0.2366, 0.7634)), (0, 0, (0.0, 1.0))],
)
def test_wilson_interval(k, n, expected):
    assert wilson(k, n) == pytest.approx(expected, abs=1e-4)


def test_trapped_share_of_the_top_tenth_re_ranks_with_the_runs_own_ranker(compose_cfg, tmp_path):
    (tmp_path / ".hydra").mkdir()
    OmegaConf.save(compose_cfg("objective=quality_evolvability"), tmp_path / ".hydra" / "config.yaml")
    rng = np.random.default_rng(0)
    bc = rng.normal(size=(200, 2)) * [3.0, 2.0] + [5.0, 0.0]
    escaped = bc[:, 0] > 5.6
    fitness = np.where(escaped, bc[:, 0], np.minimum(bc[:, 0], 5.45))
    (tmp_path / "population").mkdir()
    np.savez(tmp_path / "population" / "gen_00010.npz", fitness=fitness, bc=bc, escaped=escaped)
    np.savez(tmp_path / "population" / "gen_00020.npz", fitness=fitness, bc=bc, escaped=np.ones(200, bool))
    [row] = trapped_top_share(tmp_path)  # the all-escaped snapshot has nothing to compare
    f, b = torch.as_tensor(fitness), torch.as_tensor(bc)
    scores = torch.stack([Fitness()(fitness=f, bc=b), VarianceEvolvability()(fitness=f, bc=b)], dim=1)
    top = torch.argsort(NSGA2Ranker()(scores), descending=True, stable=True)[:20]
    assert row["generation"] == 10
    assert row["trapped_share"] == pytest.approx(float((~escaped).mean()))
    assert row["trapped_top_share"] == pytest.approx(float((~torch.as_tensor(escaped)[top]).double().mean()))


def test_fall_back_counts_runs_that_had_a_majority_out_and_ended_with_fewer(tmp_path):
    def run(seed, escaped):
        rows = [{"generation": g, "escaped_frac": e, "fitness_mean": 1.0} for g, e in enumerate(escaped)]
        return Run(tmp_path, "quality_evolvability", "deceptive_point", seed, rows, 0.2)

    runs = [
        run(0, [0.0, 0.6, 0.9]),
        run(1, [0.1, 0.7, 0.2]),
        run(2, [0.0, 0.4, 0.3]),
        run(3, [0.5, 0.5, 0.1]),
    ]
    [row] = sweep_rows({0.2: {"quality_evolvability": runs}}, label, with_fall_back=False)
    assert (row["runs"], row["runs_escaped"], row["runs_ever_mostly_escaped"], row["runs_fell_back"]) == (
        4,
        1,
        3,
        2,
    )
    assert row["escaped_frac_mean"] == pytest.approx((0.9 + 0.2 + 0.3 + 0.1) / 4)
    assert row["runs_escaped_ci95"] == pytest.approx(list(wilson(1, 4))) and row["method"] == "QE-ES"


@pytest.fixture(scope="module")
def trap_sweep(tmp_path_factory):
    return sweep_and_report(
        tmp_path_factory.mktemp("trap_sweep"), "+experiment=trap_sweep", *POINT_FAST, "generations=3",
        "objective=es,quality_evolvability", f"env.task.make_env.trap.width={','.join(WIDTHS)}",
        f"seed={','.join(map(str, SEEDS))}",
    )  # fmt: skip


def test_sweep_report_has_the_law_per_method_and_width(trap_sweep):
    out = trap_sweep / "report"
    summary = json.loads((out / "summary.json").read_text())
    assert {f"deceptive_point_w{float(w):g}" for w in WIDTHS} <= set(summary)
    rows = summary["trap_law"]["deceptive_point"]
    assert [(r["width_over_reach"], r["method"]) for r in rows] == [
        (float(w), m) for w in WIDTHS for m in ("ES", "QE-ES")
    ]
    for row in rows:
        method = "es" if row["method"] == "ES" else "quality_evolvability"
        runs = sorted(trap_sweep.glob(f"*_{method}_w{float(row['width_over_reach'])}_s*/metrics.jsonl"))
        finals = np.array([json.loads(p.read_text().splitlines()[-1])["escaped_frac"] for p in runs])
        assert row["runs"] == len(runs) == len(SEEDS)
        assert row["runs_escaped"] == int((finals >= 0.5).sum())
        assert row["escaped_frac_mean"] == pytest.approx(finals.mean(), abs=1e-12)
        assert row["runs_escaped_ci95"] == pytest.approx(list(wilson(row["runs_escaped"], row["runs"])))
    figure = out / "deceptive_point_trap_law.png"
    assert shows_data(figure, METHODS["es"][1]) and shows_data(figure, METHODS["quality_evolvability"][1])
    text = (out / "summary.md").read_text()
    assert "### deceptive_point: trap-size law" in text and "(deceptive_point_trap_law.png)" in text
    hists = {p.name for p in (out / "runs").glob("*.png")}  # one per run: widths do not overwrite each other
    assert hists == {
        f"deceptive_point_w{float(w):g}_{m}_s{s}.png"
        for w in WIDTHS
        for m in ("es", "quality_evolvability")
        for s in SEEDS
    }
