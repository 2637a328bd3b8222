"""The studies' own code (``docs/studies/``) on a tiny real run and on rows made to show each case."""

import json

import pytest

from docs.studies import fall_back
from qe.analysis.outcomes import wilson
from qe.analysis.runs import Run, find_runs
from tests.conftest import FAST, POINT_FAST, run_cli


@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory):
    """A QE-ES run of the fall-back preset from the command line, a few generations long."""
    root = tmp_path_factory.mktemp("fall_back")
    preset = ["+experiment=fall_back", *POINT_FAST, "objective=quality_evolvability", "generations=4"]
    out = run_cli(*preset, "output.population_every=1", f"hydra.run.dir={root / 'run'}")
    assert out.returncode == 0, out.stderr
    return root


def rows_run(tmp_path, escaped, distance=None):
    """A Run holding only metrics rows: the escaped fraction (and mean distance) per generation."""
    rows = [{"generation": g, "escaped_frac": e, "outside_frac": e, "distance_mean": (distance or escaped)[g]}
            for g, e in enumerate(escaped)]  # fmt: skip
    return Run(tmp_path, {"seed": 0, "objective": {"name": "qe", "label": "QE-ES"}}, rows)


@pytest.mark.parametrize(
    "escaped, expected",
    [
        ([0.0, 0.6, 0.9, 0.4, 0.2], [(2, 3)]),  # out, then below half for good
        ([0.0, 0.6, 0.3, 0.7, 0.8], []),  # ends out: no fall-back
        ([0.6, 0.2, 0.7, 0.1], [(2, 3)]),  # out twice; the first return is no fall-back (it got out again)
        ([0.1, 0.2, 0.3], []),  # never out
    ],
)
def test_a_fall_back_is_a_stretch_mostly_out_after_which_the_run_never_is(tmp_path, escaped, expected):
    assert fall_back.fall_backs(rows_run(tmp_path, escaped)) == expected


def test_the_three_measures_count_runs_ever_and_finally_out(tmp_path, monkeypatch):
    monkeypatch.setattr(fall_back, "wall_x", lambda run: 5.6)
    runs = [
        rows_run(tmp_path, [0.0, 0.7, 0.2], [1.0, 6.0, 6.0]),
        rows_run(tmp_path, [0.0, 0.1, 0.6], [1, 2, 3]),
    ]
    counts = fall_back.measure_counts(runs)
    low, high = wilson(1, 2)
    assert counts["past the wall"] == {"runs": 2, "ever_out": 2, "ends_out": 1, "ends_out_low": low,
                                       "ends_out_high": high, "fell_back": 1}  # fmt: skip
    assert counts["mean distance"]["ever_out"] == counts["mean distance"]["ends_out"] == 1


@pytest.mark.parametrize(
    "escaped, expected",
    [
        (
            [0.0, 0.6, 0.9, 0.4, 0.2],
            {
                "escapes": 1,
                "first_out": 1,
                "out_share_after_first": 0.5,
                "longest_escape": 2,
                "ends_out": False,
            },
        ),  # fmt: skip
        (
            [0.6, 0.2, 0.7, 0.8, 0.1, 0.9],
            {
                "escapes": 3,
                "first_out": 0,
                "out_share_after_first": 4 / 6,
                "longest_escape": 2,
                "ends_out": True,
            },
        ),  # fmt: skip
        (
            [0.1, 0.2],
            {
                "escapes": 0,
                "first_out": None,
                "out_share_after_first": 0.0,
                "longest_escape": 0,
                "ends_out": False,
            },
        ),  # fmt: skip
    ],
)
def test_an_escape_history_counts_the_stretches_mostly_out(tmp_path, escaped, expected):
    assert fall_back.escape_history(rows_run(tmp_path, escaped)) == expected


def test_the_diagnosis_reads_a_real_runs_populations(tiny_study, tmp_path):
    [run] = find_runs([tiny_study])
    rows = fall_back.diagnose(run, [0, 1, 2, 3], fall_back.noise_of(run))
    assert [r["generation"] for r in rows] == [0, 1, 2, 3]
    for r, metrics in zip(rows, run.rows, strict=True):
        assert r["top_tenth_size"] == 6 and r["first_front_size"] >= 1
        assert sum(r["top_tenth_places"].values()) == pytest.approx(1.0)
        assert 0.0 <= r["utility_share_escaped"] <= 1.0
        assert 0.0 <= r["top_tenth_not_escaped_at_front_ends"] <= 1.0
        if metrics["escaped_frac"] == 0.0:  # no offspring out: the first front is all trapped
            assert r["first_front_not_escaped"] == 1.0 and r["utility_share_escaped"] == 0.0
        else:
            assert 0.0 <= r["first_front_not_escaped"] <= 1.0
    zone = fall_back.dead_zone(run)
    assert zone["collapse_generation"] is None or zone["identical_bc_share_max"] >= fall_back.COLLAPSED
    assert 0.0 <= zone["at_rest_mean_final"] <= 1.0
    centre = fall_back.centre_actions(run)
    assert len(centre["first_action"]) == 2 and 0.0 <= centre["throttle_at_or_below_zero"] <= 1.0
    fall_back.main([str(tiny_study), "--out", str(tmp_path / "out")])
    result = json.loads((tmp_path / "out" / "fall_back.json").read_text())
    assert result["measures"]["QE-ES"]["past the wall"]["runs"] == 1 and len(result["dead_zone"]) == 1
    assert (tmp_path / "out" / "escaped_curves.png").stat().st_size > 0
    assert result["runs"][0]["escapes"] >= 0 and 0.0 <= result["runs"][0]["out_share_after_first"] <= 1.0


def test_the_study_refuses_a_directory_without_runs_in_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        fall_back.main([str(tmp_path), "--out", str(tmp_path / "out")])
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: no runs") and not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "escaped, expected",
    [
        ([0.0, 0.6, 0.9, 0.4, 0.7, 0.2], [(2, 3), (4, 5)]),  # every stretch mostly out that ended
        ([0.0, 0.6, 0.3, 0.7, 0.8], [(1, 2)]),  # the last stretch runs to the end: no return
        ([0.1, 0.2], []),
    ],
)
def test_a_return_is_every_stretch_mostly_out_that_ended(tmp_path, escaped, expected):
    assert fall_back.returns(rows_run(tmp_path, escaped)) == expected


def test_every_return_of_a_real_run_is_diagnosed_in_one_pass(tiny_study):
    [run] = find_runs([tiny_study])
    run.rows = [dict(row, escaped_frac=e) for row, e in zip(run.rows, [0.0, 0.7, 0.1, 0.0], strict=True)]
    lines = fall_back.returns_summary(run, fall_back.noise_of(run))
    assert [(x["peak"], x["fall"]) for x in lines] == [(1, 2)]
    table = fall_back.returns_table(lines)
    assert table["returns"] == 1 and table["with mixed fall generations"] == 0  # no robot there got out


def saturation_run(tmp_path, all_saturated, saturated):
    shares = enumerate(zip(all_saturated, saturated, strict=True))
    rows = [{"generation": g, "all_saturated_mean": a, "saturated_mean": s, "identical_bc_share": 0.0,
             "evolvability": 1.0 + g, "fitness_mean": 0.5} for g, (a, s) in shares]  # fmt: skip
    config = {"seed": 3, "objective": {"name": "es", "label": "ES"}, "env": {"name": "deceptive_ant"}}
    return Run(tmp_path, config, rows)


def test_the_saturation_study_finds_each_runs_largest_share_and_whether_the_prediction_held(tmp_path):
    from docs.studies import saturation

    summary = saturation.run_summary(saturation_run(tmp_path, [0.0, 0.02, 0.005], [0.0, 0.3, 0.2]))
    assert summary["all_saturated_max"] == 0.02 and summary["all_saturated_max_generation"] == 1
    assert (summary["saturated_first"], summary["saturated_last"], summary["saturated_max"]) == (
        0.0,
        0.2,
        0.3,
    )
    assert summary["evolvability_last"] == 3.0 and summary["task"] == "deceptive_ant"
    assert "| ES deceptive_ant 3 | 0.0200 (gen 1) |" in saturation.markdown([summary])


def test_the_saturation_study_refuses_a_directory_without_such_runs_in_one_line(tmp_path, capsys):
    from docs.studies import saturation

    with pytest.raises(SystemExit) as stop:
        saturation.main([str(tmp_path), "--out", str(tmp_path / "out")])
    assert stop.value.code == 2 and capsys.readouterr().err.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_the_saturation_study_reads_a_real_walkers_run(tmp_path):
    from docs.studies import saturation

    args = ["+experiment=saturation", "env=deceptive_ant", "objective=es", *FAST, "population=4",
            "generations=2", "center_episodes=1", "env.task.max_steps=20"]  # fmt: skip
    out = run_cli(*args, "env.task.batch_size=2", f"hydra.run.dir={tmp_path / 'run'}")
    assert out.returncode == 0, out.stderr
    saturation.main([str(tmp_path), "--out", str(tmp_path / "out")])
    (row,) = json.loads((tmp_path / "out" / "saturation.json").read_text())["runs"]
    assert row["generations"] == 2 and row["task"] == "deceptive_ant" and 0.0 <= row["saturated_max"] <= 1.0


def qd_run(tmp_path, label, seed, width, best, center):
    """A Run holding only metrics rows of the QD measures: best fitness per generation."""
    rows = [{"generation": g, "env_steps": 100 * (g + 1), "best_fitness": b, "coverage": 0.01 * (g + 1),
             "qd_score": 10.0 * g, "center_fitness": center} for g, b in enumerate(best)]  # fmt: skip
    config = {"seed": seed, "objective": {"name": label, "label": label},
              "env": {"task": {"make_env": {"trap": {"width": width}}}}}  # fmt: skip
    return Run(tmp_path, config, rows)


def test_the_map_elites_study_counts_escapes_and_the_kept_best_per_width(tmp_path):
    from docs.studies import map_elites

    runs = [
        qd_run(tmp_path, "QE-ES", 0, 0.1, [5.0, 7.0, 7.0], center=5.4),  # out at generation 1, fell back
        qd_run(tmp_path, "QE-ES", 1, 0.1, [5.0, 5.4, 5.45], center=5.45),
        qd_run(tmp_path, "ME-QE-ES", 0, 0.1, [5.0, 5.9, 6.5], center=2.0),
        qd_run(tmp_path, "ME-QE-ES", 1, 0.1, [5.0, 5.0, 5.2], center=5.2),
        qd_run(tmp_path, "QE-ES", 0, 0.7, [5.0, 5.0, 5.0], center=5.0),
    ]
    summary = map_elites.summarise(runs)
    narrow = summary["by_width"]["0.1"]
    assert narrow["methods"]["QE-ES"]["escaped"] == 1 and narrow["methods"]["ME-QE-ES"]["escaped"] == 1
    assert narrow["methods"]["QE-ES"]["escaped_ci95"] == list(wilson(1, 2))
    assert narrow["methods"]["ME-QE-ES"]["best_fitness"]["mean"] == pytest.approx((6.5 + 5.2) / 2)
    # seed 0's archive best 6.5 ≥ QE-ES's final centre 5.4; seed 1's 5.2 < 5.45
    assert narrow["best_vs_qe_es_final_centre"] == {"QE-ES": 2, "ME-QE-ES": 1}
    assert [r["first_escape"] for r in summary["runs"] if r["width"] == 0.1 and r["seed"] == 0] == [2, 1]
    assert summary["by_width"]["0.7"]["methods"]["QE-ES"]["escaped"] == 0
    assert narrow["methods"]["QE-ES"]["ends_out"] == 0 and narrow["methods"]["ME-QE-ES"]["ends_out"] == 0
    assert "| QE-ES | 2 | 3 | 0.0 M | 1/2 (" in map_elites.table(summary)


def test_the_map_elites_study_reads_real_runs_and_refuses_a_directory_without_them(tmp_path, capsys):
    from docs.studies import map_elites

    out = run_cli("+experiment=map_elites_point", *POINT_FAST, "objective=me_es_explore_exploit",
                  f"hydra.run.dir={tmp_path / 'runs' / 'me'}")  # fmt: skip
    assert out.returncode == 0, out.stderr
    summary = map_elites.main([str(tmp_path / "runs"), "--out", str(tmp_path / "out")])
    (row,) = summary["runs"]
    rows = [
        json.loads(line) for line in (tmp_path / "runs" / "me" / "metrics.jsonl").read_text().splitlines()
    ]
    assert row["best_fitness"] == rows[-1]["best_fitness"] and row["escaped"] == (
        rows[-1]["best_fitness"] > 6
    )
    assert summary["by_width"]["0.0857143"]["methods"]["ME-ES explore-exploit"]["runs"] == 1
    assert json.loads((tmp_path / "out" / "map_elites.json").read_text()) == summary
    assert "| ME-ES explore-exploit | 1 | 3 |" in capsys.readouterr().out
    with pytest.raises(SystemExit) as err:
        map_elites.main([str(tmp_path / "out"), "--out", str(tmp_path / "again")])
    assert err.value.code == 2 and capsys.readouterr().err.startswith("error: no runs")
