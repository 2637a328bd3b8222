"""The endpoints of a deceptive-task run, on run directories written by hand; the statistics helpers
against known values; and the replication's script on tables made to show each case."""

import json
import math
import shutil

import numpy as np
import pytest
from scipy import stats as scipy_stats

from docs.studies import replication
from qe.analysis import endpoints, stats
from qe.analysis.endpoints import (
    COLUMNS,
    ever_majority_past,
    final_share_outside,
    final_share_past,
    last50_majority_share,
    read_table,
    run_endpoints,
    share_outside,
    trap_outline,
    write_table,
)
from qe.analysis.runs import find_runs
from tests.analysis.test_runs import handmade_run
from tests.conftest import ROOT

#: the paper's trap in metres (qe.envs.point.Trap(2.5, 3.0, 1.5, 0.2).boxes()): front wall, side walls
PAPER_BOXES = [[5.4, 5.6, -1.6, 1.6], [2.5, 5.5, 1.4, 1.6], [2.5, 5.5, -1.6, -1.4]]
TRAP = {"_target_": "qe.envs.TrapShape", "opening": 0.0714286, "depth": 0.0857143, "width": 0.0857143}


def config(seed=1000, method="quality_evolvability", dynamics="soft_reversing_unicycle", population=8):
    make_env = {"_target_": "qe.envs.PointEnv", "dynamics": dynamics, "trap": dict(TRAP)}
    return {"seed": seed, "population": population, "generations": 200, "objective": {"name": method},
            "env": {"name": "deceptive_point", "task": {"make_env": make_env}}}  # fmt: skip


def point_run(root, escaped, bc=None, name="run", boxes=PAPER_BOXES, **keys):
    """A deceptive point run written by hand: one metrics row per share in ``escaped``, the last
    snapshot's final positions ``bc`` (none: no snapshot) and the trap's walls ``boxes``."""
    rows = [{"generation": g, "fitness_mean": 5.45, "evolvability": 0.1, "escaped_frac": e,
             "center_fitness": 5.0 + g, "bc_mean": [5.0, 0.1 * g]}
            for g, e in enumerate(escaped)]  # fmt: skip
    run_dir = handmade_run(root / name, config(**keys), rows)
    shutil.rmtree(run_dir / "population")
    if bc is not None:
        (run_dir / "population").mkdir()
        bc = np.asarray(bc, dtype=np.float32)
        np.savez(run_dir / "population" / f"gen_{len(escaped) - 1:05d}.npz", bc=bc, fitness=bc[:, 0])
    if boxes is not None:
        (run_dir / "geometry.json").write_text(json.dumps({"boxes": boxes}))
    [run] = find_runs([run_dir])
    return run


# --- (a), (b), (c) ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "escaped, expected",
    [
        ([0.0, 0.6, 0.2], True),  # out once, back: (a) holds
        ([0.5, 0.5, 0.5], False),  # exactly half is not a majority
        ([0.2, 0.501], True),  # the last generation alone
        ([0.0, 0.0], False),
    ],
)
def test_ever_a_majority_past_the_wall_is_a_share_strictly_above_one_half(tmp_path, escaped, expected):
    assert ever_majority_past(point_run(tmp_path, escaped)) is expected


def test_the_last_50_generations_are_averaged_and_the_earlier_ones_ignored(tmp_path):
    escaped = [0.9] * 150 + [0.9] * 10 + [0.1] * 39 + [0.5]  # 200 generations; 10 of the last 50 out
    run = point_run(tmp_path, escaped)
    assert last50_majority_share(run) == pytest.approx(10 / 50)
    assert final_share_past(run) == 0.5 and ever_majority_past(run)
    row = run_endpoints(run)
    assert row["last50_generations"] == 50 and row["generations"] == 200


def test_with_fewer_than_50_generations_every_one_present_is_averaged(tmp_path):
    run = point_run(tmp_path, [0.6, 0.7, 0.1, 0.5])
    assert last50_majority_share(run) == 0.5  # 2 of 4; a share of exactly 0.5 is not out
    assert run_endpoints(run)["last50_generations"] == 4


def test_a_generation_with_two_rows_counts_once_with_its_last(tmp_path):
    run = point_run(tmp_path, [0.1, 0.9])
    run.rows.append({"generation": 1, "fitness_mean": 5.0, "escaped_frac": 0.2})  # a resumed run's row again
    assert final_share_past(run) == 0.2 and last50_majority_share(run) == 0.0 and not ever_majority_past(run)


def test_a_run_without_the_escaped_flag_is_refused_by_name(tmp_path):
    run = point_run(tmp_path, [0.1])
    del run.rows[0]["escaped_frac"]
    with pytest.raises(ValueError, match="no escaped_frac"):
        final_share_past(run)


# --- (d) ----------------------------------------------------------------------------------------------


def test_outside_the_u_counts_only_positions_at_least_as_far_as_the_wall(tmp_path):
    bc = [
        [6.0, 0.0],  # past the wall: counted
        [4.0, 4.5],  # beside the U, 6.0 m out: counted
        [-6.0, 0.0],  # behind the start, 6 m away: counted
        [5.0, 2.0],  # beside the U but 5.39 m from the start, short of D = 5.6 m
        [4.0, 0.0],  # in the U
        [4.0, 1.45],  # pinned at a side wall from within
        [0.5, 0.0],  # never got going
        [np.nan, 0.0],  # an invalid episode: left out
    ]
    run = point_run(tmp_path, [0.0, 0.125], bc=bc)
    assert final_share_outside(run) == pytest.approx(3 / 7)
    row = run_endpoints(run)
    assert row["outside_distance"] == pytest.approx(5.6) and row["snapshot_generation"] == 1


def test_outside_is_never_below_past_the_wall():
    bc = np.random.default_rng(0).uniform(-10, 12, size=(5000, 2))
    assert share_outside(bc, {"boxes": PAPER_BOXES}) >= float((bc[:, 0] > 5.6).mean()) > 0


def test_the_outline_is_the_robots_own_and_agrees_with_its_outside_flag_beyond_d():
    from qe.envs.point import PointWorld, TrapShape

    world = PointWorld(350, 0.1, "soft_reversing_unicycle", 0.01, 0.05, False,
                       TrapShape(0.0714286, 0.0857143, 0.0857143), 0.2, 0.5, False)  # fmt: skip
    x_lo, x_hi, y_lo, y_hi = trap_outline(world.geometry)
    assert (x_lo, x_hi, -y_lo, y_hi) == pytest.approx((2.5, world.trap.escape_x, 1.6, 1.6), abs=1e-5)
    bc = np.random.default_rng(1).uniform(-8, 9, size=(4000, 2)).astype(np.float32)
    far = np.hypot(bc[:, 0], bc[:, 1]) >= x_hi + 1e-4  # off the float32 boundary
    ours = np.array([share_outside(p[None].astype(np.float64), world.geometry) for p in bc[far]])
    assert np.array_equal(ours == 1.0, world.outside(bc[far]))


def test_a_run_without_a_snapshot_or_a_geometry_has_no_outside_share(tmp_path):
    assert final_share_outside(point_run(tmp_path, [0.1])) is None
    run = point_run(tmp_path, [0.1], bc=[[6.0, 0.0]], name="bare", boxes=None)
    assert final_share_outside(run) is None and run_endpoints(run)["outside_distance"] is None


# --- the row and the table ------------------------------------------------------------------------------


def test_a_runs_row_holds_its_arm_its_endpoints_and_where_it_ended(tmp_path):
    run = point_run(tmp_path, [0.2, 0.7, 0.4], bc=[[6.0, 0.0], [4.0, 0.0]], seed=1003, dynamics="unicycle")
    row = run_endpoints(run)
    assert list(row) == list(COLUMNS)
    assert row | {"run": "run"} == {
        "run": "run", "seed": 1003, "method": "quality_evolvability", "variant": "unicycle", "population": 8,
        "generations": 3, "generations_planned": 200, "trap_width": 0.0857143, "trap_depth": 0.0857143,
        "trap_opening": 0.0714286, "ever_majority_past": True, "last50_majority_share": 1 / 3,
        "last50_generations": 3, "final_share_past": 0.4, "final_share_outside": 0.5,
        "outside_distance": pytest.approx(5.6), "snapshot_generation": 2, "center_fitness": 7.0,
        "bc_mean_x": 5.0, "bc_mean_y": pytest.approx(0.2),
    }  # fmt: skip


def test_the_table_is_one_sorted_json_line_per_run_and_reads_back(tmp_path):
    arms = [("quality_evolvability", 1001), ("es", 1001), ("es", 1000)]
    runs = [point_run(tmp_path, [0.6], bc=[[6.0, 0.0]], name=f"r{i}", seed=s, method=m)
            for i, (m, s) in enumerate(arms)]  # fmt: skip
    path = tmp_path / "results" / "main.jsonl"
    written = write_table(runs, path)
    assert [(r["method"], r["seed"]) for r in written] == [
        ("es", 1000),
        ("es", 1001),
        ("quality_evolvability", 1001),
    ]
    assert len(path.read_text().splitlines()) == 3 and read_table(path) == written


def test_a_rerun_of_a_seed_is_refused_not_pooled(tmp_path):
    runs = [point_run(tmp_path, [0.6], name=name, seed=1000) for name in ("first", "again")]
    with pytest.raises(ValueError, match="same arm and seed"):
        write_table(runs, tmp_path / "t.jsonl")


def test_a_line_that_is_not_a_row_is_refused(tmp_path):
    path = tmp_path / "t.jsonl"
    path.write_text(json.dumps({"seed": 1}) + "\n")
    with pytest.raises(ValueError, match="not an endpoints row"):
        read_table(path)
    path.write_text("{cut short\n")
    with pytest.raises(ValueError, match="not JSON"):
        read_table(path)


# --- the statistics -----------------------------------------------------------------------------------


def test_fisher_and_wilson_give_the_known_values():
    assert stats.fisher(0, 10, 7, 10).p == pytest.approx(2 * 120 / 77520)  # C(10,7) / C(20,7), both tails
    assert stats.fisher(7, 10, 0, 10, "greater").p == pytest.approx(120 / 77520)
    assert stats.wilson(7, 10) == pytest.approx((0.3968, 0.8922), abs=1e-4)


def test_newcombes_interval_gives_his_worked_example():
    # Newcombe (1998), example (c): 56/70 against 48/80, difference 0.2000 (0.0524 to 0.3339)
    assert stats.newcombe_difference(56, 70, 48, 80) == pytest.approx((0.2, 0.0524, 0.3339), abs=1e-4)


def test_the_exact_mann_whitney_is_scipys_without_ties_and_the_exhaustive_permutation_test_with_them():
    rng = np.random.default_rng(3)
    x, y = rng.normal(size=9), rng.normal(size=11) + 0.6
    for alternative in ("greater", "less", "two-sided"):
        ours = stats.mann_whitney(x, y, alternative)
        exact = scipy_stats.mannwhitneyu(x, y, alternative=alternative, method="exact")
        assert (ours.statistic, ours.p) == pytest.approx((exact.statistic, exact.pvalue), rel=1e-12)
    x, y = [0, 0, 0, 0.2, 0.5, 1, 1, 0.1], [0, 0, 0, 0, 0, 0.1, 0.3]  # ties at 0, as trapped runs give
    every_split = scipy_stats.PermutationMethod(n_resamples=np.inf)
    for alternative in ("greater", "two-sided"):
        permuted = scipy_stats.mannwhitneyu(x, y, alternative=alternative, method=every_split)
        assert stats.mann_whitney(x, y, alternative).p == pytest.approx(permuted.pvalue, rel=1e-12)
    assert "ties included" in stats.mann_whitney(x, y).method


def test_cliffs_delta_counts_pairs_and_its_interval_stays_open_when_every_pair_is_ordered():
    delta, low, high = stats.cliffs_delta([0.1, 0.5, 0.9], [0.2, 0.3])
    assert delta == pytest.approx(2 / 6) and -1 < low < delta < high < 1
    delta, low, high = stats.cliffs_delta([1.0] * 10, [0.0] * 10)
    assert delta == 1.0 and high == 1.0 and 0.5 < low < 0.7  # a bootstrap would give (1, 1)
    assert stats.cliffs_delta([0.0] * 5, [0.0] * 5)[0] == 0.0


def test_the_exact_trend_test_on_two_arms_is_fishers_one_sided():
    trend = stats.cochran_armitage([7, 2], [10, 10], [0, 1], "less")
    assert trend.p == pytest.approx(stats.fisher(7, 10, 2, 10, "greater").p, rel=1e-12)
    falling = stats.cochran_armitage([18, 12, 3, 0], [20] * 4, range(4), "less")
    flat = stats.cochran_armitage([5, 5, 5, 5], [20] * 4, range(4), "less")
    assert falling.p < 1e-6 and flat.p > 0.5


def test_jonckheere_finds_a_strict_fall_and_not_a_shuffle():
    groups = [[12, 11, 10, 9], [8, 7, 6, 5], [4, 3, 2, 1]]  # J = 0: exact p = 1 / 34,650
    test = stats.jonckheere(groups, "less", resamples=2000)
    assert test.statistic == 0 and test.p == pytest.approx(1 / 2001, abs=2e-3)
    assert stats.jonckheere([[1, 5, 9], [2, 6, 10], [3, 4, 8]], "less", resamples=2000).p > 0.2


def test_holm_binomial_and_the_spread_with_its_ddof():
    assert stats.holm([0.01, 0.04, 0.03, 0.2]) == pytest.approx([0.04, 0.09, 0.09, 0.2])
    assert stats.binomial(0, 30, 0.1, "less").p == pytest.approx(0.9**30)  # P0 holds at 0 of 30 only
    assert stats.binomial(1, 30, 0.1, "less").p > 0.05
    assert stats.binomial(30, 30, 0.9, "greater").p == pytest.approx(0.9**30)
    mean, std = stats.mean_std([1, 2, 3, 4])
    assert (mean, std) == pytest.approx((2.5, math.sqrt(5 / 3)))  # ddof = 1
    assert math.isnan(stats.mean_std([1.0])[1])


# --- the replication's script -------------------------------------------------------------------------


def row(method, seed, **over):
    """An endpoints row of the main arms' design, with ``over`` changed."""
    base = dict.fromkeys(COLUMNS)
    base |= {"run": f"{method}_{seed}", "seed": seed, "method": method, "variant": replication.SOFT,
             "population": 1000, "generations": 200, "generations_planned": 200, "trap_width": 0.0857143,
             "trap_depth": 0.0857143, "trap_opening": 0.0714286, "ever_majority_past": False,
             "last50_majority_share": 0.0, "last50_generations": 50, "final_share_past": 0.0,
             "final_share_outside": 0.0, "outside_distance": 5.6, "snapshot_generation": 199,
             "center_fitness": 5.45, "bc_mean_x": 5.4, "bc_mean_y": 0.0}  # fmt: skip
    return base | over


def escaped(method, seed, share, **over):
    """A row of a run with a majority past the wall at some time and ``share`` as (b), (c) and (d)."""
    out = {"ever_majority_past": True, "last50_majority_share": share, "final_share_past": share,
           "final_share_outside": share}  # fmt: skip
    return row(method, seed, **out) | over


def write_rows(folder, name, rows):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{name}.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))


def test_the_replication_script_checks_the_committed_page(capsys):
    assert replication.main(["--check"]) == 0  # with no data yet it says so and passes
    out = capsys.readouterr().out
    assert "no endpoint tables" in out or "every table matches" in out


def test_the_replication_script_writes_the_tables_and_check_finds_a_changed_number(tmp_path, capsys):
    data, page = tmp_path / "data", tmp_path / "replication.md"
    shutil.copy(ROOT / "docs" / "studies" / "replication.md", page)
    main = [row("es", s) for s in range(1000, 1010)] + [
        escaped("quality_evolvability", s, 0.8) for s in range(1000, 1010)
    ]
    main.append(row("es", 5))  # a seed outside the block: named, left out
    write_rows(data, "main", main)
    assert (
        replication.main(["--data", str(data), "--page", str(page), "--check"]) == 1
    )  # the page says no runs
    assert replication.main(["--data", str(data), "--page", str(page)]) == 0
    text = page.read_text()
    assert (
        "| ES | 10 | 0/10 (0.00–0.28) |" in text
        and "| QE-ES | 10 | 10/10 (0.72–1.00) | 0.800 ± 0.000 |" in text
    )
    assert "| P0 | alone |" in text and "pending (family incomplete)" in text
    assert "es_5: not a run of any pre-registered arm" in capsys.readouterr().err
    assert replication.main(["--data", str(data), "--page", str(page), "--check"]) == 0
    page.write_text(text.replace("10/10 (0.72–1.00)", "9/10 (0.60–0.98)", 1))
    assert replication.main(["--data", str(data), "--page", str(page), "--check"]) == 1
    assert "main" in capsys.readouterr().err


def test_the_replication_script_writes_an_endpoint_table_from_run_directories(tmp_path):
    point_run(tmp_path / "runs", [0.2, 0.7], bc=[[6.0, 0.0]], name="0_quality_evolvability_s1000")
    data = tmp_path / "data"
    assert replication.main(["--runs", str(tmp_path / "runs"), "--table", "main", "--data", str(data)]) == 0
    [written] = read_table(data / "main.jsonl")
    assert (written["method"], written["seed"], written["ever_majority_past"]) == (
        "quality_evolvability",
        1000,
        True,
    )


def test_the_primary_family_is_adjusted_once_complete_and_its_verdicts_follow_the_rule():
    rows = [row("es", s) for s in range(1000, 1030)]
    rows += [escaped("quality_evolvability", s, 0.6) if s < 1025 else row("quality_evolvability", s)
             for s in range(1000, 1030)]  # fmt: skip
    widths = replication.WIDTHS[1:]
    for i, w in enumerate(widths):
        rows += [escaped("quality_evolvability", s, 0.5, trap_width=w, ever_majority_past=s < 1015 - 5 * i,
                         run=f"w{w}_{s}") for s in range(1000, 1020)]  # fmt: skip
    results = {o["claim"].name: o for o in replication.evaluate(rows)}
    assert results["P0"]["verdict"] == "holds"  # 0 of 30 ES runs
    for name in ("H1", "H2", "H3", "H4"):
        assert "adjusted" in results[name] and results[name]["verdict"] == "holds"
    assert results["S1"]["test"].statistic == 25 / 30 and results["S1"]["verdict"] == "fails"  # 25 of 30
    assert results["S2"]["verdict"] == "pending (family incomplete)"  # the secondary family waits for NS-ES
    assert results["Q1"]["verdict"] == "not run yet"


def test_the_shape_arms_support_an_account_only_in_its_own_pattern():
    def shapes(effects, adjusted):
        return {f"T{i + 1}": {"effect": (e, e - 0.3, e + 0.3), "adjusted": p}
                for i, (e, p) in enumerate(zip(effects, adjusted, strict=True))}  # fmt: skip

    room = replication.hypotheses(shapes([0.5, -0.6, 0.1, -0.1], [0.2, 0.01, 0.9, 0.9]))
    detour = replication.hypotheses(shapes([0.1, 0.1, -0.7, 0.6], [0.9, 0.9, 0.001, 0.3]))
    reward = replication.hypotheses(shapes([0.4, -0.5, -0.7, 0.6], [0.04, 0.2, 0.001, 0.3]))
    none = replication.hypotheses(shapes([0.5, 0.6, -0.7, 0.6], [0.01, 0.2, 0.001, 0.3]))
    assert room.endswith("room for diversity.") and detour.endswith("the detour.")
    assert reward.endswith("the reward of escaping.") and "do not tell" in none


def test_every_table_the_page_marks_is_one_the_script_writes():
    marked = {m.group(2) for m in replication.MARKER.finditer(replication.PAGE.read_text())}
    assert marked == set(replication.TABLES)
    assert (
        endpoints.MAJORITY == 0.5 and endpoints.WINDOW == 50 and endpoints.AWAY == 1.0
    )  # as the page states
