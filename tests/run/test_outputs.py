"""RunOutputs: metrics appended a line at a time, cut lines, rewritten rows, atomic checkpoints, fallbacks;
checkpoints checked on reading (a flipped bit, a deflated record, a link, another format)."""

import os
import struct
import zipfile

import numpy as np
import pytest
import torch

from qe.run.config import ConfigError
from qe.run.files import UnsafeFile
from qe.run.launch import train
from qe.run.outputs import (
    FORMAT,
    CheckpointError,
    CheckpointFormat,
    RunOutputs,
    read_checkpoint,
    state_digest,
)
from qe.run.trainer import TIMING_KEYS
from tests.conftest import POINT_FAST


def test_metrics_append_read_and_rewrite(tmp_path):
    out = RunOutputs(tmp_path, keep_checkpoints=0)
    for g in range(4):
        out.append_metrics({"generation": g, "fitness_mean": g / 2})
    assert [r["generation"] for r in out.read_metrics()] == [0, 1, 2, 3]
    out.write_metrics(out.read_metrics()[:2])  # what a resume does, from the checkpoint's rows
    assert out.read_metrics() == [
        {"generation": 0, "fitness_mean": 0.0},
        {"generation": 1, "fitness_mean": 0.5},
    ]


def test_a_metrics_line_cut_short_is_left_out(tmp_path):
    out = RunOutputs(tmp_path, keep_checkpoints=0)
    out.append_metrics({"generation": 0})
    with open(out.metrics_path, "a") as f:
        f.write('{"generation": 1, "fit')
    assert out.read_metrics() == [{"generation": 0}]
    out.write_metrics(out.read_metrics())  # a resume rewrites the rows it holds: the cut line goes
    assert out.metrics_path.read_text() == '{"generation": 0}\n'


def test_checkpoints_are_kept_as_links_and_a_damaged_one_falls_back(tmp_path):
    out = RunOutputs(tmp_path, keep_checkpoints=2)
    for g in range(4):
        out.save_checkpoint({"format": FORMAT, "generation": g, "center": torch.full((3,), float(g))})
    kept = sorted(p.name for p in out.checkpoints_dir.iterdir())
    assert kept == ["gen_00002.pt", "gen_00003.pt"]
    assert (out.checkpoints_dir / "gen_00003.pt").stat().st_ino == out.checkpoint_path.stat().st_ino
    assert out.load_checkpoint()["generation"] == 3
    out.checkpoint_path.unlink()
    (out.checkpoints_dir / "gen_00003.pt").write_bytes(b"not a checkpoint")
    assert out.load_checkpoint()["generation"] == 2 and out.has_checkpoint()
    assert not list(tmp_path.rglob("*.tmp"))


def test_population_snapshots_round_trip(tmp_path):
    out = RunOutputs(tmp_path)
    path = out.save_population(7, {"fitness": torch.arange(4.0), "bc": torch.ones(4, 2)})
    assert path.name == "gen_00007.npz"
    with np.load(path) as data:
        assert data["fitness"].tolist() == [0, 1, 2, 3] and data["bc"].shape == (4, 2)


# Checkpoints checked on reading.


def saved(tmp_path, generations=4, keep=2) -> RunOutputs:
    """Real checkpoints of ``generations`` generations, each a state of two tensors."""
    out = RunOutputs(tmp_path, keep_checkpoints=keep)
    for g in range(generations):
        center = torch.arange(1000, dtype=torch.float32) + g
        out.save_checkpoint({"format": FORMAT, "generation": g, "center": center, "rows": [{"g": g}]})
    return out


def record_bytes(path, name_end: str) -> tuple[int, int]:
    """(offset, size) in the file of the bytes of the zip record whose name ends with ``name_end``."""
    with zipfile.ZipFile(path) as archive:
        (info,) = [i for i in archive.infolist() if i.filename.endswith(name_end)]
    with open(path, "rb") as f:
        f.seek(info.header_offset + 26)
        name_len, extra_len = struct.unpack("<HH", f.read(4))
    return info.header_offset + 30 + name_len + extra_len, info.file_size


def largest_tensor_record(path) -> str:
    with zipfile.ZipFile(path) as archive:
        records = [i for i in archive.infolist() if "/data/" in i.filename]
    return max(records, key=lambda i: i.file_size).filename


def flip_bit(path, name_end: str, byte: int = 0, bit: int = 0) -> None:
    """Flip one bit of a tensor record in place, as a disk would: every hard link of the file sees it."""
    offset, size = record_bytes(path, name_end)
    assert byte < size
    with open(path, "r+b") as f:
        f.seek(offset + byte)
        value = f.read(1)[0]
        f.seek(offset + byte)
        f.write(bytes([value ^ (1 << bit)]))


def test_a_flipped_bit_in_a_tensor_record_falls_back_to_the_kept_checkpoint_before_it(tmp_path, capsys):
    out = saved(tmp_path)
    flip_bit(out.checkpoint_path, "/data/0", byte=2001, bit=3)  # the centre's 501st value
    flipped = torch.load(out.checkpoint_path, weights_only=True)  # torch reads it without a word
    assert not torch.equal(flipped["center"], torch.arange(1000, dtype=torch.float32) + 3)
    with pytest.raises(
        CheckpointError, match=r"checkpoint.pt is damaged: its state does not match the digest"
    ):
        read_checkpoint(out.checkpoint_path)
    state = RunOutputs(tmp_path).load_checkpoint()
    assert state["generation"] == 2 and torch.equal(state["center"], torch.arange(1000.0) + 2)
    (line,) = capsys.readouterr().err.strip().splitlines()  # gen_00003.pt, the same file, is not tried again
    assert line.startswith(f"warning: {out.checkpoint_path} is damaged: its state does not match the digest")
    assert line.endswith(f"reading {out.checkpoints_dir / 'gen_00002.pt'} instead")


def test_with_no_checkpoint_kept_a_flipped_bit_is_none_and_the_reason(tmp_path, capsys):
    out = saved(tmp_path, keep=0)
    flip_bit(out.checkpoint_path, "/data/0", byte=0, bit=0)
    reader = RunOutputs(tmp_path)
    assert reader.load_checkpoint() is None and reader.loaded_from is None
    assert reader.refused == [
        f"{out.checkpoint_path} is damaged: its state does not match the digest written with it"
    ]
    assert capsys.readouterr().err == ""  # the refusal says it, in one line


def test_a_resume_over_a_flipped_bit_ends_as_an_undisturbed_run(compose_cfg, tmp_path, capsys):
    cfg = [*POINT_FAST, "objective=es", "output.histogram=false"]
    undisturbed = train(compose_cfg(*cfg, "generations=4"), str(tmp_path / "undisturbed"))
    run_dir = tmp_path / "run"
    train(compose_cfg(*cfg, "generations=3"), str(run_dir))
    checkpoint = run_dir / "checkpoint.pt"
    flip_bit(checkpoint, largest_tensor_record(checkpoint), byte=5, bit=6)
    capsys.readouterr()
    resumed = train(compose_cfg(*cfg, "generations=4"), str(run_dir))
    (line,) = [x for x in capsys.readouterr().err.splitlines() if x.startswith("warning:")]
    assert f"{checkpoint} is damaged" in line and "gen_00002.pt instead" in line
    assert torch.equal(resumed.strategy.center, undisturbed.strategy.center)
    rows = [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in resumed.outputs.read_metrics()]
    assert rows == [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in undisturbed.rows]


def snapshot(directory):
    return {
        str(p.relative_to(directory)): p.read_bytes() for p in sorted(directory.rglob("*")) if p.is_file()
    }


def test_with_none_kept_a_flipped_bit_refuses_the_resume_in_one_line(compose_cfg, tmp_path):
    cfg = [*POINT_FAST, "objective=es", "output.histogram=false", "output.keep_checkpoints=0"]
    train(compose_cfg(*cfg, "generations=2"), str(tmp_path))
    flip_bit(tmp_path / "checkpoint.pt", largest_tensor_record(tmp_path / "checkpoint.pt"), byte=1, bit=1)
    before = snapshot(tmp_path)
    with pytest.raises(ConfigError) as err:
        train(compose_cfg(*cfg, "generations=3"), str(tmp_path))
    assert str(err.value) == (
        f"{tmp_path} holds checkpoint files that cannot be read ({tmp_path / 'checkpoint.pt'} is damaged: "
        "its state does not match the digest written with it), so it cannot be resumed, and nothing there "
        "is changed; start the run elsewhere (hydra.run.dir=...)"
    )
    assert snapshot(tmp_path) == before


def repack(path, compression: int) -> None:
    """``path``'s zip records written again with ``compression`` (what another tool might do to it)."""
    with zipfile.ZipFile(path) as source:
        records = [(info, source.read(info)) for info in source.infolist()]
    with zipfile.ZipFile(path.with_name("repacked"), "w") as target:
        for info, data in records:
            target.writestr(info.filename, data, compress_type=compression)
    os.replace(path.with_name("repacked"), path)


def test_a_deflated_checkpoint_is_refused_before_torch_reads_it(tmp_path):
    out = saved(tmp_path, generations=1, keep=0)
    stored = out.checkpoint_path.stat().st_size
    repack(out.checkpoint_path, zipfile.ZIP_DEFLATED)
    assert out.checkpoint_path.stat().st_size < stored / 2  # a smaller file, which expands on reading
    assert torch.load(out.checkpoint_path, weights_only=True)["generation"] == 0  # torch would inflate it
    with pytest.raises(
        UnsafeFile, match=r"record 'checkpoint.pt/data.pkl' is compressed; a checkpoint file is"
    ):
        read_checkpoint(out.checkpoint_path)
    repack(out.checkpoint_path, zipfile.ZIP_STORED)  # the same records, stored: read, the digest intact
    assert read_checkpoint(out.checkpoint_path)["generation"] == 0


def test_a_symlinked_checkpoint_is_refused_and_the_kept_one_read(tmp_path, capsys):
    out = saved(tmp_path / "run")
    elsewhere = saved(tmp_path / "elsewhere", generations=9, keep=0).checkpoint_path
    out.checkpoint_path.unlink()
    out.checkpoint_path.symlink_to(elsewhere)
    with pytest.raises(UnsafeFile, match="checkpoint.pt is a symbolic link; a run's files are read only as"):
        read_checkpoint(out.checkpoint_path)
    assert RunOutputs(tmp_path / "run").load_checkpoint()["generation"] == 3  # the kept gen_00003.pt
    assert "checkpoint.pt is a symbolic link" in capsys.readouterr().err


def test_a_checkpoint_of_another_format_or_without_a_digest_is_refused_in_one_line(tmp_path):
    path = tmp_path / "checkpoint.pt"
    torch.save({"format": FORMAT - 1, "generation": 1, "center": torch.zeros(2)}, path)  # the last version's
    with pytest.raises(CheckpointFormat) as err:
        read_checkpoint(path)
    assert str(err.value) == (
        f"{path}: the checkpoint is of format {FORMAT - 1}, written by an earlier version of this framework; "
        f"this one reads format {FORMAT}"
    )
    torch.save({"format": FORMAT + 1}, path)
    with pytest.raises(CheckpointFormat, match=f"of format {FORMAT + 1}, written by a later version"):
        read_checkpoint(path)
    kept = tmp_path / "checkpoints" / "gen_00001.pt"
    kept.parent.mkdir()
    torch.save({"format": 3, "generation": 1}, kept)
    path.unlink()  # the kept ones are the same run's: a format is not fallen back from
    with pytest.raises(CheckpointFormat, match=r"gen_00001.pt: the checkpoint is of format 3"):
        RunOutputs(tmp_path).load_checkpoint()
    torch.save({"format": FORMAT, "generation": 1}, path)
    with pytest.raises(CheckpointError, match="holds no digest of its state, so it cannot be checked"):
        read_checkpoint(path)
    path.write_bytes(b"not a zip")
    with pytest.raises(UnsafeFile, match="not a zip"):
        read_checkpoint(path)


def test_the_digest_is_equal_for_equal_states_and_differs_for_any_changed_tensor_byte():
    def state(values, **more):
        return {"format": FORMAT, "center": values, "rows": [{"g": 0, "f": 0.5}], "pair": (1, None), **more}

    base = torch.tensor([1.5, -2.0, 3.25], dtype=torch.float32)
    reference = state_digest(state(base))
    assert reference.startswith("sha256:") and len(reference) == 7 + 64
    reordered = {"pair": (1, None), "rows": [{"f": 0.5, "g": 0}], "center": base.clone(), "format": FORMAT}
    assert state_digest(reordered) == reference  # key order is not content
    strided = torch.tensor([[1.5, 0.0], [-2.0, 0.0], [3.25, 0.0]])[:, 0]  # not contiguous
    assert state_digest(state(strided)) == reference
    assert state_digest({**state(base), "digest": "sha256:anything"}) == reference  # its own key left out
    raw = base.view(torch.uint8)
    for i in range(raw.numel()):
        for bit in range(8):
            changed = raw.clone()
            changed[i] ^= 1 << bit
            assert state_digest(state(changed.view(torch.float32))) != reference, (i, bit)
    others = [
        state(base.double()),  # another dtype
        state(base[None]),  # another shape, the same bytes
        state(base, extra=None),
        {**state(base), "pair": [1, None]},  # a list for a tuple
        {**state(base), "rows": [{"g": 0.0, "f": 0.5}]},  # a float for an int
        {**state(base), "format": str(FORMAT)},
    ]
    assert len({reference, *map(state_digest, others)}) == len(others) + 1
