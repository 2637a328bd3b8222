"""Real gloo process groups on loopback: the same run whatever the number of workers or the split."""

import contextlib
import multiprocessing as mp
import os
import pickle
import socket
import subprocess
import sys
import threading
import time
from datetime import timedelta
from pathlib import Path

import numpy as np
import pytest
import torch
from torch.distributed import TCPStore

import qe
from qe.evaluation.work import LocalWork, StoreWork
from qe.run.distributed import PROBE_S, DistContext, main_store, torchrun_store
from qe.run.launch import train
from qe.run.outputs import RunOutputs, read_checkpoint
from qe.run.trainer import TIMING_KEYS
from tests.checkouts import env_of, other_checkout, sources_of
from tests.conftest import FAST, ROOT, refuse_in_process, run_cli


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def outcome(run_dir):
    rows = RunOutputs(run_dir).read_metrics()
    center = read_checkpoint(run_dir / "checkpoint.pt")["center"]
    return [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in rows], center


def test_store_work_hands_out_every_job_once():
    store = TCPStore("127.0.0.1", 0, 1, True, timeout=timedelta(seconds=30))
    a, b = StoreWork(store, "g0", 23), StoreWork(store, "g0", 23)
    got, claims = [], 0
    while True:
        claims += (not a.done) + (not b.done)  # a take that reaches the store
        x, y = a.take(3), b.take(5)
        if not x.numel() and not y.numel():
            break
        got += x.tolist() + y.tolist()
    assert sorted(got) == list(range(23))
    assert a.bytes_sent + b.bytes_sent == claims * (17 + len("g0"))
    local = LocalWork(5)
    assert (
        local.take(3).tolist() == [0, 1, 2] and local.take(3).tolist() == [3, 4] and not local.take(1).numel()
    )


def _gather(rank: int, port: int, results) -> None:
    store = TCPStore("127.0.0.1", port, 2, rank == 0, timeout=timedelta(seconds=60))
    torch.distributed.init_process_group("gloo", store=store, rank=rank, world_size=2)
    context = DistContext(rank, 2, store)
    got = context.all_gather({"rank": rank, "payload": list(range(100 * (rank + 1)))})
    results.put((rank, got, context.bytes_sent))
    torch.distributed.destroy_process_group()


def test_all_gather_returns_every_rank_object_and_counts_the_padded_bytes():
    spawn = mp.get_context("spawn")
    results, port = spawn.Queue(), free_port()
    procs = [spawn.Process(target=_gather, args=(rank, port, results)) for rank in range(2)]
    for proc in procs:
        proc.start()
    out = sorted(results.get(timeout=120) for _ in procs)
    for proc in procs:
        proc.join(timeout=60)
        assert proc.exitcode == 0
    objects = [{"rank": r, "payload": list(range(100 * (r + 1)))} for r in range(2)]
    longest = max(len(pickle.dumps(obj)) for obj in objects)
    for _, got, sent in out:
        assert got == objects
        assert sent == 8 + longest  # its length and its padded bytes, to the one other rank


def test_one_and_two_workers_give_the_same_run_on_the_point_robot(compose_cfg, tmp_path):
    args = [*FAST, "objective=quality_evolvability", "population=100", "generations=4"]
    for w in (1, 2):
        train(compose_cfg(*args, f"workers={w}"), str(tmp_path / f"w{w}"))
    (m1, c1), (m2, c2) = outcome(tmp_path / "w1"), outcome(tmp_path / "w2")
    assert m1 == m2 and torch.equal(c1, c2)
    balance = {w: [r["eval_balance"] for r in RunOutputs(tmp_path / f"w{w}").read_metrics()] for w in (1, 2)}
    assert balance[1] == [1.0] * 4  # one rank: nothing to wait for
    assert len(balance[2]) == 4 and all(0 < b <= 1 for b in balance[2])  # mean busy / longest busy


def test_neither_the_split_nor_the_slot_count_changes_a_robot_run(compose_cfg, tmp_path):
    # 12 Humanoid episodes of different lengths through K slots per worker: slots refill as robots fall,
    # and which world runs which episode changes with the workers and with K (the Humanoid is where a
    # world's history once changed an episode; tests/test_rollout.py checks K on the Ant too).
    args = [
        *FAST,
        "env=deceptive_humanoid",
        "population=12",
        "generations=2",
        "center_episodes=2",
        "env.task.max_steps=60",
        "env.task.obs_record_prob=0.5",
    ]
    runs = {(1, 3): None, (2, 1): None, (2, 4): None}
    for w, k in runs:
        run_dir = tmp_path / f"w{w}k{k}"
        train(compose_cfg(*args, f"workers={w}", f"env.task.batch_size={k}"), str(run_dir))
        runs[w, k] = outcome(run_dir)
    (m1, c1), *others = runs.values()
    assert all(m == m1 and torch.equal(c, c1) for m, c in others)
    lengths = np.load(tmp_path / "w1k3" / "population" / "gen_00001.npz")["episode_length"]
    assert len(set(lengths.tolist())) > 1  # the episodes really were uneven


def test_torchrun_launch_matches_a_single_process(tmp_path):
    args = [*FAST, "population=64", "generations=3"]
    single = run_cli(*args, "workers=1", f"hydra.run.dir={tmp_path / 'single'}")
    assert single.returncode == 0, single.stderr
    port = free_port()
    cmd = [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--nproc_per_node=2",
        f"--master_port={port}",
        str(ROOT / "train.py"),
        *args,
        f"hydra.run.dir={tmp_path / 'torchrun'}",
    ]
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=180)
    assert out.returncode == 0, out.stderr
    (m1, c1), (m2, c2) = outcome(tmp_path / "single"), outcome(tmp_path / "torchrun")
    assert m1 == m2 and torch.equal(c1, c2)


def test_more_workers_than_offspring_is_a_config_error(tmp_path):
    code, _, err = refuse_in_process(*FAST, "population=4", "workers=6", f"hydra.run.dir={tmp_path / 'x'}")
    assert code == 2 and "workers=6 is more than the population of 4" in err


def test_a_worker_that_dies_while_starting_fails_the_run_at_once(tmp_path):
    args = ["env=function", "env.fn=tests.faults:sphere_in_main_process_only", "env.dim=4"]
    out = run_cli(*FAST, "workers=2", *args, f"hydra.run.dir={tmp_path}", timeout=120)
    assert out.returncode != 0
    assert "worker processes exited while starting (rank, exit code): [(1, 1)]" in out.stderr
    assert "injected fault" in out.stderr


def test_parallel_sweep_jobs_share_the_cores():
    from qe.run.cli import jobs_at_once
    from qe.run.workers import resolve_workers

    assert [jobs_at_once(n, 16) for n in (None, 1, 4, -1, -2, -40)] == [1, 1, 4, 16, 15, 1]
    assert resolve_workers("auto", concurrent_jobs=jobs_at_once(2, 2)) == max(1, resolve_workers("auto") // 2)
    assert resolve_workers(3, concurrent_jobs=8) == 3


def non_loopback_address() -> str | None:
    """This machine's address on its outgoing interface (no packet is sent), or None without one."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        try:
            probe.connect(("192.0.2.1", 9))
        except OSError:
            return None
        address = probe.getsockname()[0]
    return None if address.startswith("127.") else address


def test_the_local_store_listens_on_loopback_alone():
    store = main_store(2)
    with socket.create_connection(("127.0.0.1", store.port), timeout=2):
        pass  # loopback reaches it
    address = non_loopback_address()
    if address is None:
        pytest.skip("this machine has no non-loopback address to try")
    with socket.socket() as s, pytest.raises(ConnectionRefusedError):
        s.settimeout(2)
        s.connect((address, store.port))


def torchrun_node(node_rank: int, port: int, *args: str, checkout: Path = ROOT) -> subprocess.Popen:
    """One node of a two-node torchrun group on loopback, one rank each, running ``checkout``'s code."""
    cmd = [
        sys.executable, "-m", "torch.distributed.run", "--nnodes=2", "--nproc_per_node=1",
        f"--node_rank={node_rank}", "--master_addr=127.0.0.1", f"--master_port={port}",
        str(checkout / "train.py"), *args,
    ]  # fmt: skip
    env = os.environ if checkout == ROOT else env_of(checkout)
    return subprocess.Popen(
        cmd, cwd=checkout, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def test_torchrun_nodes_started_with_different_configs_refuse_on_every_node(tmp_path):
    port, args = free_port(), [*FAST, "population=64"]
    nodes = [
        torchrun_node(0, port, *args, "seed=0", f"hydra.run.dir={tmp_path / 'n0'}"),
        torchrun_node(1, port, *args, "seed=1", "generations=4", f"hydra.run.dir={tmp_path / 'n1'}"),
    ]
    outs = [node.communicate(timeout=180) for node in nodes]
    line = (
        "error: the ranks were started with different configs (generations 3 on rank 0, 4 on rank 1; seed 0 "
        "on rank 0, 1 on rank 1): start every node with the same config and overrides"
    )
    for node, (_, err) in zip(nodes, outs, strict=True):
        assert node.returncode != 0
        assert err.splitlines()[0] == line, err
    assert sorted(p.name for p in (tmp_path / "n0").iterdir()) == ["cli.log"]  # nothing of a run written


def test_a_stray_torchrun_variable_is_one_line_before_any_work(tmp_path, monkeypatch):
    for key in ("MASTER_ADDR", "MASTER_PORT", "WORLD_SIZE"):
        monkeypatch.delenv(key, raising=False)
    monkeypatch.setenv("RANK", "0")
    code, _, err = refuse_in_process(*FAST, f"hydra.run.dir={tmp_path}")
    assert code == 2
    assert err.strip() == (
        "error: RANK set in the environment but not WORLD_SIZE and MASTER_ADDR and MASTER_PORT: start the "
        "run with torchrun, or unset RANK"
    )
    assert not (tmp_path / "checkpoint.pt").exists()


def test_a_rank_frozen_inside_the_gather_is_named_after_the_timeout():
    """A worker can post its results and then stop inside the gather: once the gather has timed out and
    nothing else explains it, the ranks that posted are named as frozen (with one worker, that one)."""
    from torch.distributed import HashStore

    from qe.run.distributed import silent_ranks

    store = HashStore()
    store.set("g2/done/1", "1")
    one = DistContext(rank=0, world=2, store=store)
    line = silent_ranks(one, "g2", 2, timeout_s=5.0, waited_s=15.2)
    assert line == (
        "worker rank 1 stopped answering at generation 2, in the results' gather "
        "(frozen: no result within worker_timeout_s=5)"
    )
    store.set("g2/done/2", "1")
    two = DistContext(rank=0, world=3, store=store)
    assert silent_ranks(two, "g2", 2, 5.0, 15.2).startswith("one of worker ranks [1, 2] stopped answering")
    assert silent_ranks(one, "g2", 2, 5.0, 1.0) == "the process group failed at generation 2"  # not timed out


def test_torchrun_nodes_running_other_code_refuse_on_every_node_naming_both(tmp_path):
    # Node 1 runs a second checkout whose centered ranks span [-1, 1]: without the check, both nodes
    # exit 0 and the run mixes the two codes' updates.
    other = other_checkout(
        tmp_path / "other", edit=("    out = out / (p - 1) - 0.5\n", "    out = 2 * (out / (p - 1) - 0.5)\n")
    )
    port, args = free_port(), [*FAST, "population=64"]
    nodes = [
        torchrun_node(0, port, *args, f"hydra.run.dir={tmp_path / 'n0'}"),
        torchrun_node(1, port, *args, f"hydra.run.dir={tmp_path / 'n1'}", checkout=other),
    ]
    outs = [node.communicate(timeout=180) for node in nodes]
    ours, theirs = sources_of(ROOT), sources_of(other)
    line = (
        f"error: rank 1 runs other code (qe-es {qe.__version__}, sources {ours} on rank 0; qe-es "
        f"{qe.__version__}, sources {theirs} on rank 1): install the same checkout on every node"
    )
    for node, (_, err) in zip(nodes, outs, strict=True):
        assert node.returncode != 0
        assert err.splitlines()[0] == line, err
    assert sorted(p.name for p in (tmp_path / "n0").iterdir()) == ["cli.log"]  # nothing of a run written


def garbage_server() -> int:
    """A loopback port whose listener answers every connection with bytes that are no store's (an HTTP
    error), in a thread of this process; returns the port."""
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(16)

    def serve() -> None:
        while True:
            conn, _ = listener.accept()
            with conn, contextlib.suppress(OSError):
                conn.sendall(b"HTTP/1.1 400 Bad Request\r\n\r\n" * 4)

    threading.Thread(target=serve, daemon=True).start()
    return listener.getsockname()[1]


def test_stray_torchrun_variables_at_a_port_that_answers_garbage_are_one_line_within_seconds(
    tmp_path, monkeypatch
):
    port = garbage_server()
    for key, value in {
        "RANK": "0",
        "WORLD_SIZE": "2",
        "MASTER_ADDR": "127.0.0.1",
        "MASTER_PORT": str(port),
    }.items():
        monkeypatch.setenv(key, value)
    started = time.monotonic()
    code, _, err = refuse_in_process(*FAST, f"hydra.run.dir={tmp_path}")
    assert time.monotonic() - started < 60  # was 314 s (c10d's retries for 5 min), then a traceback
    assert code == 2
    assert err.strip() == (
        f"error: MASTER_ADDR:MASTER_PORT 127.0.0.1:{port} is not a rendezvous store (something listens "
        "there, but it does not answer as torch.distributed's TCPStore): start the run with torchrun, or "
        "unset RANK, WORLD_SIZE, MASTER_ADDR and MASTER_PORT"
    )
    assert not (tmp_path / "checkpoint.pt").exists()


def test_a_torchrun_address_where_nothing_listens_is_one_line_within_seconds(monkeypatch):
    port = free_port()  # closed again: nothing listens there
    for key, value in {
        "RANK": "1",
        "WORLD_SIZE": "2",
        "MASTER_ADDR": "127.0.0.1",
        "MASTER_PORT": str(port),
    }.items():
        monkeypatch.setenv(key, value)
    started = time.monotonic()
    with pytest.raises(ValueError) as refusal:
        torchrun_store()
    assert time.monotonic() - started < PROBE_S + 10
    assert str(refusal.value) == (
        f"MASTER_ADDR:MASTER_PORT 127.0.0.1:{port} is not a rendezvous store (it cannot be reached: "
        "Connection refused): start the run with torchrun, or unset RANK, WORLD_SIZE, MASTER_ADDR and "
        "MASTER_PORT"
    )
    monkeypatch.setenv("MASTER_PORT", "29500x")
    with pytest.raises(ValueError, match=r"MASTER_PORT='29500x' is not allowed; it must be a port number"):
        torchrun_store()
