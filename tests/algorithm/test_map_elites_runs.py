"""ME-ES and ME-QE-ES in real runs on the point robot: every method trains and reports the archive's QD
measures, the phases alternate with a fresh optimizer per parent, a stopped and resumed run equals an
uninterrupted one bit for bit with 1 and 2 workers, the measures and heatmaps reach W&B, and bad archive
settings are one line before any work."""

import json
import shutil

import pytest
import torch

from qe.algorithm import archive as archives
from qe.run.config import ConfigError
from qe.run.launch import train
from qe.run.outputs import read_checkpoint, state_digest
from qe.run.trainer import TIMING_KEYS
from tests.conftest import FAST, ME_METHODS, POINT_FAST, refuse_in_process, run_cli
from tests.run.loggers import wandb_records

QD_KEYS = ("archive_size", "coverage", "qd_score", "best_fitness", "explore", "parent_cell", "archive_status")


def rows_of(trainer):
    return [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in trainer.outputs.read_metrics()]


@pytest.mark.parametrize("objective", ME_METHODS)
def test_each_me_method_trains_and_reports_its_archive(compose_cfg, tmp_path, objective):
    cfg = compose_cfg(f"objective={objective}", *POINT_FAST, "generations=4", "strategy.steps_per_parent=2")
    trainer = train(cfg, str(tmp_path))
    rows = trainer.outputs.read_metrics()
    assert all(key in row for row in rows for key in QD_KEYS)
    # θ_0's measurement, then each generation's new centre: one novelty archive entry each
    assert [r["novelty_archive_size"] for r in rows] == [2.0, 3.0, 4.0, 5.0]
    me = trainer.strategy
    assert rows[-1]["archive_size"] == len(me.discovered) == len(archives.elites(me.archive)) >= 1
    assert rows[-1]["coverage"] == pytest.approx(len(me.discovered) / 91**2)
    elites = archives.elites(me.archive)
    assert rows[-1]["best_fitness"] == max(float(e["objective"]) for e in elites.values())
    assert rows[-1]["qd_score"] == pytest.approx(sum(float(e["objective"]) + 50 for e in elites.values()))
    explore = [r["explore"] for r in rows]
    phases = list(cfg.objective.phases)
    assert explore == [float(phases[(g // 2) % len(phases)] == "explore") for g in range(4)]
    assert torch.equal(trainer.state_dict()["center"], torch.from_numpy(me.archive.best_elite["solution"]))
    # the run's QD measures (every measured centre's archive) hold the strategy's cells and returns
    assert same_cells(trainer.qd.archive, me.archive)


def same_cells(ours, theirs) -> bool:
    a, b = archives.elites(ours), archives.elites(theirs)
    return a.keys() == b.keys() and all(
        a[c]["objective"] == b[c]["objective"] and (a[c]["measures"] == b[c]["measures"]).all() for c in a
    )


@pytest.mark.parametrize("objective", ["es", "quality_evolvability", "novelty"])
def test_every_run_reports_the_archive_of_its_measured_centres(compose_cfg, tmp_path, objective):
    cfg = compose_cfg(f"objective={objective}", *POINT_FAST, "qd.heatmap_every=2", "output.histogram=false")
    trainer = train(cfg, str(tmp_path))
    rows = trainer.outputs.read_metrics()
    elites = archives.elites(trainer.qd.archive)
    assert rows[-1]["archive_size"] == len(elites) >= 1
    assert rows[-1]["best_fitness"] == max(float(e["objective"]) for e in elites.values())
    assert rows[-1]["qd_score"] == pytest.approx(sum(float(e["objective"]) + 50 for e in elites.values()))
    assert all(rows[i]["archive_size"] <= rows[i + 1]["archive_size"] for i in range(len(rows) - 1))
    assert max(r["center_fitness"] for r in rows) <= rows[-1]["best_fitness"] + 1e-9
    assert sorted(p.name for p in (tmp_path / "archive").iterdir()) == ["gen_00000.png", "gen_00002.png"]


def test_a_parent_chain_starts_from_its_elite_with_a_fresh_optimizer(compose_cfg, tmp_path):
    cfg = compose_cfg(
        "objective=me_es_explore_exploit", *POINT_FAST, "generations=3", "strategy.steps_per_parent=3"
    )
    trainer = train(cfg, str(tmp_path / "a"))
    (state,) = trainer.strategy.optimizer.state_dict()["state"].values()
    assert float(state["step"]) == 3  # one chain of 3 steps
    cfg = compose_cfg(
        "objective=me_es_explore_exploit", *POINT_FAST, "generations=4", "strategy.steps_per_parent=3"
    )
    trainer = train(cfg, str(tmp_path / "b"))
    (state,) = trainer.strategy.optimizer.state_dict()["state"].values()
    assert float(state["step"]) == 1  # the second parent's first step: Adam started afresh
    row = trainer.outputs.read_metrics()[-1]
    parent = archives.elites(trainer.strategy.archive)[row["parent_cell"]]
    assert row["explore"] == 1.0 and parent is not None


@pytest.mark.parametrize("workers", [1, 2])
def test_me_es_resumed_equals_an_uninterrupted_run(compose_cfg, tmp_path, workers):
    args = ("objective=me_es_explore_exploit", *POINT_FAST, f"workers={workers}",
            "strategy.steps_per_parent=3", "output.histogram=false", "qd.heatmap_every=2")  # fmt: skip
    full = train(compose_cfg(*args, "generations=7"), str(tmp_path / "full"))
    train(compose_cfg(*args, "generations=4"), str(tmp_path / "cut"))  # stopped inside a parent's chain
    resumed = train(compose_cfg(*args, "generations=7"), str(tmp_path / "cut"))
    assert rows_of(resumed) == rows_of(full)
    assert len({r["parent_cell"] for r in rows_of(full)} | {r["archive_size"] for r in rows_of(full)}) > 2
    ours, theirs = resumed.strategy.state_dict(), full.strategy.state_dict()
    for key, value in ours["archive"].items():
        assert torch.equal(value, theirs["archive"][key]), key
    assert ours["discovered"] == theirs["discovered"] and ours["best_train"] == theirs["best_train"]
    assert torch.equal(ours["center"], theirs["center"])
    assert torch.equal(
        resumed.selection.objectives["novelty"].archive, full.selection.objectives["novelty"].archive
    )
    assert sorted(p.name for p in (tmp_path / "cut" / "archive").iterdir()) == [
        "gen_00000.png",
        "gen_00002.png",
        "gen_00003.png",
        "gen_00004.png",
        "gen_00006.png",
    ]  # every 2 generations and each run's last (fmt: skip)


def write_everywhere(run_dir, state) -> None:
    """``state`` as the run's checkpoint and every kept one (a crafted run directory)."""
    for path in [run_dir / "checkpoint.pt", *(run_dir / "checkpoints").glob("gen_*.pt")]:
        path.unlink()
        torch.save(state, path)


TAMPERED = {  # each edit of a saved state, and the start of the message that names it
    "nan": "strategy.archive.objective of the elite in cell ",
    "width": "strategy.archive.solution is torch.float32 of shape ",
    "cell": "strategy.archive.measures of the elite in cell ",
    "discovered": "strategy.discovered holds cells ",
    "qd": "qd.archive.measures of the elite in cell ",
}


def tamper(state: dict, edit: str) -> None:
    """One of ``TAMPERED``'s edits, in place."""
    archive = state["strategy"]["archive"]
    if edit == "nan":
        archive["objective"][0] = float("nan")
    elif edit == "width":
        archive["solution"] = archive["solution"][:, 1:]
    elif edit == "cell":
        archive["index"][0] += 1
    elif edit == "discovered":
        state["strategy"]["discovered"].pop()
    elif edit == "qd":
        state["qd"]["archive"]["measures"][0, 1] = float("inf")


def test_an_edited_archive_is_refused_on_resume_in_one_line_naming_the_field(compose_cfg, tmp_path):
    args = (
        "objective=me_es_explore_exploit",
        *POINT_FAST,
        "strategy.steps_per_parent=2",
        "output.histogram=false",
    )
    train(compose_cfg(*args, "generations=3"), str(tmp_path / "run"))
    for name, message in TAMPERED.items():
        run_dir = tmp_path / name
        shutil.copytree(tmp_path / "run", run_dir)
        state = read_checkpoint(run_dir / "checkpoint.pt")
        tamper(state, name)
        write_everywhere(run_dir, {**state, "digest": state_digest(state)})  # crafted: its digest matches
        before = {p: p.read_bytes() for p in sorted(run_dir.rglob("*")) if p.is_file()}
        with pytest.raises(ConfigError) as err:
            train(compose_cfg(*args, "generations=5"), str(run_dir))
        assert str(err.value).startswith(f"{run_dir / 'checkpoint.pt'} cannot be resumed: {message}"), name
        assert "\n" not in str(err.value) and str(err.value).endswith(
            "start the run elsewhere (hydra.run.dir=...)"
        )
        assert {p: p.read_bytes() for p in sorted(run_dir.rglob("*")) if p.is_file()} == before, name
    write_everywhere(run_dir, state)  # edited, its digest not recomputed: every file is damaged
    with pytest.raises(ConfigError, match=r"holds checkpoint files that cannot be read \(.* is damaged"):
        train(compose_cfg(*args, "generations=5"), str(run_dir))


def test_qd_measures_and_heatmaps_reach_wandb(tmp_path):
    run = [o for o in POINT_FAST if o != "logger=local"]
    out = run_cli(*run, "generations=4", "objective=me_es_explore_exploit", "qd.heatmap_every=2",
                  "logger=wandb", "logger.mode=offline", f"hydra.run.dir={tmp_path}")  # fmt: skip
    assert out.returncode == 0, out.stderr
    (log,) = sorted(tmp_path.glob("wandb/offline-run-*/run-*.wandb"))
    history = wandb_records.history(log)
    logged = [h for h in history if "fitness_mean" in h]
    rows = [json.loads(line) for line in (tmp_path / "metrics.jsonl").read_text().splitlines()]
    for key in ("coverage", "qd_score", "best_fitness", "archive_size"):
        assert [h[key] for h in logged] == [r[key] for r in rows]
    images = [h for h in history if h.get("archive/_type") == "image-file"]
    assert [h["_step"] for h in images] == [0, 2, 3]  # every 2 generations, then the last at the end
    for h in images:
        assert (log.parent / "files" / h["archive/path"]).stat().st_size > 1000


@pytest.mark.parametrize(
    "override, message",
    [
        ("env.archive.dims=[91,0]", "error: env.archive.dims=[91, 0] is not allowed"),
        (
            "env.archive.ranges=[[50,-50],[-50,50]]",
            "error: env.archive.ranges=[[50.0, -50.0], [-50.0, 50.0]] is not allowed",
        ),
        (
            "env=function",
            "error: strategy needs env.archive, which this config does not have (env=function has none)",
        ),
        (
            "strategy=es",
            "error: strategy.phases=[] is not allowed with objective.phases ['exploit', 'explore']",
        ),
    ],
)
def test_bad_archive_settings_are_one_line_before_any_work(tmp_path, override, message):
    fast = FAST if override in ("env=function", "env=gym") else POINT_FAST  # (these have no slots to set)
    if override == "env=gym":  # a 1-D BC (Pendulum's first observation) against the 2-D grid
        override = ["env=gym", "env.id=Pendulum-v1", "env.outcome.bc=['obs[0]']", "+archive@env.archive=grid"]
    else:
        override = [override]
    args = (*fast, "objective=me_es_explore_exploit", *override, f"hydra.run.dir={tmp_path / 'run'}")
    code, _, err = refuse_in_process(*args)
    assert code == 2 and err.startswith(message), err
    assert len(err.strip().splitlines()) == 1
    assert (
        not (tmp_path / "run" / "metrics.jsonl").exists()
        and not (tmp_path / "run" / "checkpoint.pt").exists()
    )


def test_a_cvt_archive_is_one_override(compose_cfg, tmp_path):
    from ribs.archives import CVTArchive

    cfg = compose_cfg("objective=me_es_explore", *POINT_FAST, "archive@env.archive=cvt",
                      "env.archive.cells=50", "env.archive.samples=2000", "qd.heatmap_every=2",
                      "output.histogram=false")  # fmt: skip
    trainer = train(cfg, str(tmp_path))
    assert isinstance(trainer.strategy.archive, CVTArchive) and isinstance(trainer.qd.archive, CVTArchive)
    assert trainer.strategy.archive.cells == 50 and same_cells(trainer.qd.archive, trainer.strategy.archive)
    assert trainer.outputs.read_metrics()[-1]["coverage"] == pytest.approx(
        len(trainer.strategy.discovered) / 50
    )
    assert (tmp_path / "archive" / "gen_00002.png").stat().st_size > 1000
