"""An outcome against a swept key: Wilson intervals, the re-ranking of saved populations, and a tiny real
sweep of the trap's width reported with ``--by``."""

import json

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from qe.algorithm.rankers import NSGA2Ranker
from qe.analysis.outcomes import fall_back_shares, outcome_rows, wilson
from qe.analysis.runs import Run
from qe.objectives import Fitness, VarianceEvolvability
from tests.analysis.test_report import shows_data
from tests.conftest import COLORS, POINT_FAST, sweep_and_report

WIDTH = "env.task.make_env.trap.width"
WIDTHS = ("0.0857143", "0.7")
SEEDS = (0, 1)


@pytest.mark.parametrize(
    "k, n, expected",
    [(0, 10, (0.0, 0.2775)), (10, 10, (0.7225, 1.0)), (5, 10, (0.2366, 0.7634)), (0, 0, (0.0, 1.0))],
)
def test_wilson_interval(k, n, expected):
    assert wilson(k, n) == pytest.approx(expected, abs=1e-4)


def saved_run(compose_cfg, path, rows=None, width=0.2, seed=0) -> Run:
    """A run directory holding a config (QE-ES, a trap of ``width``) and ``rows``."""
    (path / ".hydra").mkdir(parents=True)
    cfg = compose_cfg("objective=quality_evolvability", f"{WIDTH}={width}", f"seed={seed}")
    OmegaConf.save(cfg, path / ".hydra" / "config.yaml")
    raw = OmegaConf.to_container(OmegaConf.load(path / ".hydra" / "config.yaml"), resolve=False)
    return Run(path, raw, rows or [{"generation": 0, "escaped_frac": 0.0, "fitness_mean": 0.0}])


def test_the_share_without_the_outcome_in_the_top_tenth_re_ranks_with_the_runs_own_selection(
    compose_cfg, tmp_path
):
    run = saved_run(compose_cfg, tmp_path)
    rng = np.random.default_rng(0)
    bc = rng.normal(size=(200, 2)) * [3.0, 2.0] + [5.0, 0.0]
    escaped = bc[:, 0] > 5.6
    fitness = np.where(escaped, bc[:, 0], np.minimum(bc[:, 0], 5.45))
    (tmp_path / "population").mkdir()
    np.savez(tmp_path / "population" / "gen_00010.npz", fitness=fitness, bc=bc, escaped=escaped)
    np.savez(tmp_path / "population" / "gen_00020.npz", fitness=fitness, bc=bc, escaped=np.ones(200, bool))
    [row] = fall_back_shares(run, "escaped")  # the all-escaped snapshot has nothing to compare
    f, b = torch.as_tensor(fitness), torch.as_tensor(bc)
    columns = [Fitness()(fitness=f, bc=b), VarianceEvolvability(centered_bc_ranks=False)(fitness=f, bc=b)]
    ranker = NSGA2Ranker(normalization="population", crowding=True)
    top = torch.argsort(ranker(torch.stack(columns, dim=1)), descending=True, stable=True)[:20]
    assert row["generation"] == 10
    assert row["not_share"] == pytest.approx(float((~escaped).mean()))
    assert row["not_top_share"] == pytest.approx(float((~torch.as_tensor(escaped)[top]).double().mean()))


def test_a_selection_that_keeps_state_is_not_re_ranked(compose_cfg, tmp_path):
    run = saved_run(compose_cfg, tmp_path)
    bonus = "docs.examples.archive_bonus.ArchiveBonus"
    run.config["objective"]["objectives"]["fitness"] = {"_target_": bonus, "weight": 0.5}
    (tmp_path / "population").mkdir()
    bc = np.random.default_rng(0).normal(size=(20, 2))
    np.savez(tmp_path / "population" / "gen_00010.npz", fitness=bc[:, 0], bc=bc, escaped=bc[:, 0] > 0)
    assert fall_back_shares(run, "escaped", (bonus,)) is None  # its archive is not in the config


def test_fall_back_counts_runs_that_had_a_majority_with_it_and_ended_with_fewer(compose_cfg, tmp_path):
    def run(seed, escaped):
        rows = [{"generation": g, "escaped_frac": e, "fitness_mean": 1.0} for g, e in enumerate(escaped)]
        return saved_run(compose_cfg, tmp_path / f"s{seed}", rows, seed=seed)

    runs = [
        run(0, [0.0, 0.6, 0.9]),
        run(1, [0.1, 0.7, 0.2]),
        run(2, [0.0, 0.4, 0.3]),
        run(3, [0.5, 0.5, 0.1]),
    ]
    [row] = outcome_rows(runs, WIDTH, "escaped", with_fall_back=False)
    assert (row["value"], row["method"], row["objective"]) == (0.2, "QE-ES", "quality_evolvability")
    assert (row["runs"], row["runs_mostly"], row["runs_ever_mostly"], row["runs_fell_back"]) == (4, 1, 3, 2)
    assert row["final_frac_mean"] == pytest.approx((0.9 + 0.2 + 0.3 + 0.1) / 4)
    assert row["runs_mostly_ci95"] == pytest.approx(list(wilson(1, 4)))


@pytest.fixture(scope="module")
def trap_sweep(tmp_path_factory):
    return sweep_and_report(
        tmp_path_factory.mktemp("trap_sweep"), "+experiment=trap_sweep", *POINT_FAST, "generations=3",
        "objective=es,quality_evolvability", f"{WIDTH}={','.join(WIDTHS)}",
        f"seed={','.join(map(str, SEEDS))}",
        by=WIDTH,
    )  # fmt: skip


def test_the_outcome_against_the_swept_key_per_method_and_value(trap_sweep):
    out = trap_sweep / "report"
    summary = json.loads((out / "summary.json").read_text())
    assert {f"deceptive_point_width{float(w):g}" for w in WIDTHS} <= set(summary) and summary["by"] == WIDTH
    rows = summary["outcomes"]["deceptive_point"]["escaped"]
    assert [(r["value"], r["method"]) for r in rows] == [
        (float(w), m) for w in WIDTHS for m in ("ES", "QE-ES")
    ]
    for row in rows:
        method = "es" if row["method"] == "ES" else "quality_evolvability"
        runs = sorted(trap_sweep.glob(f"*_{method}_w{float(row['value'])}_s*/metrics.jsonl"))
        finals = np.array([json.loads(p.read_text().splitlines()[-1])["escaped_frac"] for p in runs])
        assert row["runs"] == len(runs) == len(SEEDS)
        assert row["runs_mostly"] == int((finals >= 0.5).sum())
        assert row["final_frac_mean"] == pytest.approx(finals.mean(), abs=1e-12)
        assert row["runs_mostly_ci95"] == pytest.approx(list(wilson(row["runs_mostly"], row["runs"])))
    figure = out / "deceptive_point_escaped_by_width.png"
    assert shows_data(figure, COLORS["es"]) and shows_data(figure, COLORS["quality_evolvability"])
    text = (out / "summary.md").read_text()
    assert (
        f"### deceptive_point: escaped against {WIDTH}" in text
        and "(deceptive_point_escaped_by_width.png)" in text
    )
    hists = {p.name for p in (out / "runs").glob("*.png")}  # one per run: widths do not overwrite each other
    assert hists == {
        f"deceptive_point_width{float(w):g}_{m}_s{s}.png"
        for w in WIDTHS
        for m in ("es", "quality_evolvability")
        for s in SEEDS
    }
