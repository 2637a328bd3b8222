"""The worker processes a run starts on this machine (``qe.run.workers``): what they inherit."""

import os
import signal
import subprocess
import sys
import time

import numpy as np

from qe.run.workers import is_stopped
from tests.conftest import FAST, ROOT

GLOO_PROBE = ["objective=es", "env=function", "env.fn=tests.worker_functions:gloo_interface", "env.dim=4"]


def test_a_worker_forked_by_the_early_fork_server_runs_gloo_on_loopback(tmp_path):
    # train.py starts the fork server before the run's modules load (workers.prestart): the workers it
    # forks have its environment as it was then, so GLOO_SOCKET_IFNAME must be set before it starts.
    env = {k: v for k, v in os.environ.items() if k != "GLOO_SOCKET_IFNAME"}
    cmd = [sys.executable, str(ROOT / "train.py"), *FAST, *GLOO_PROBE, "+env.task.chunk=4", "workers=2",
           "generations=1", f"hydra.run.dir={tmp_path}"]  # fmt: skip
    out = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    population = np.load(tmp_path / "population" / "gen_00000.npz")
    in_worker, loopback = population["in_worker"], population["gloo_loopback"]
    assert 0 < in_worker.sum() < len(in_worker)  # both ranks evaluated offspring
    assert loopback[in_worker == 1].tolist() == [1.0] * int(in_worker.sum())  # read in the worker
    assert (loopback == 1).all()


def test_is_stopped_tells_a_stopped_process_from_a_running_or_missing_one():
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        assert not is_stopped(proc.pid)
        os.kill(proc.pid, signal.SIGSTOP)
        deadline = time.monotonic() + 10
        while not is_stopped(proc.pid):  # the state changes as the signal is delivered
            assert time.monotonic() < deadline
            time.sleep(0.01)
        os.kill(proc.pid, signal.SIGCONT)
        deadline = time.monotonic() + 10
        while is_stopped(proc.pid):
            assert time.monotonic() < deadline
            time.sleep(0.01)
    finally:
        proc.kill()
        proc.wait()
    assert not is_stopped(proc.pid)  # reaped: no such process
