"""Stopping a run (``qe.stopping``), with real signals sent to this process and real stalls.

Tested: a stop signal inside ``stop_on_signals`` reaches ``check`` as ``StopRequested`` (SIGINT and SIGTERM,
their exit codes), a second one stops at once and a third is the default behaviour; the handlers are put
back on leaving, even after an error, and nothing is installed off the main thread; ``watch`` raises
``Stalled`` after its timeout without a heartbeat, not while ``check`` beats, acts on a stop signal that
the task never checks within ``STOP_GRACE_S``, and watches nothing outside ``stop_on_signals``; a task
that does not respond to the watchdog ends the process after ``EXIT_GRACE_S``.
"""

import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from qe import stopping
from qe.stopping import Stalled, StopRequested
from tests.conftest import ROOT

HANDLED = (signal.SIGINT, signal.SIGTERM, stopping.WAKE)


@pytest.fixture(autouse=True)
def on_the_main_thread():
    """A signal sent here would end the test process where ``stop_on_signals`` installs nothing."""
    if threading.current_thread() is not threading.main_thread():
        pytest.skip("stop_on_signals installs its handlers on the main thread only")


def test_the_exceptions_say_what_stopped_the_run_and_are_not_swallowed_by_except_exception():
    stop = StopRequested(signal.SIGTERM)
    assert (stop.signum, stop.exit_code, str(stop)) == (signal.SIGTERM, 143, "stopped by SIGTERM")
    assert StopRequested(signal.SIGINT).exit_code == 130 and str(StopRequested(signal.SIGINT)) == (
        "stopped by SIGINT"
    )
    stalled = Stalled(0.25)
    assert (stalled.timeout_s, str(stalled)) == (0.25, "no progress for 0.25 s")
    assert str(Stalled(600.0)) == "no progress for 600 s"
    for cls in (StopRequested, Stalled):
        assert issubclass(cls, BaseException) and not issubclass(cls, Exception)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_stop_signal_reaches_check_as_stop_requested_until_the_run_ends(sig):
    stopping.check()  # outside a run: nothing to report
    with stopping.stop_on_signals():
        stopping.check()
        os.kill(os.getpid(), sig)  # the first signal: noted, not raised where it lands
        for _ in range(2):  # every later check says so
            with pytest.raises(StopRequested) as stop:
                stopping.check()
            assert stop.value.signum == sig and stop.value.exit_code == 128 + sig
    stopping.check()  # the next run starts afresh


def test_a_second_signal_stops_at_once_naming_the_first_and_a_third_is_the_default_behaviour():
    with stopping.stop_on_signals():
        os.kill(os.getpid(), signal.SIGTERM)
        with pytest.raises(StopRequested) as stop:  # raised by the handler itself, no check needed
            os.kill(os.getpid(), signal.SIGINT)
        assert stop.value.signum == signal.SIGTERM
    script = (
        "import os, signal\n"
        "from qe import stopping\n"
        "with stopping.stop_on_signals():\n"
        "    os.kill(os.getpid(), signal.SIGTERM)\n"
        "    try:\n"
        "        os.kill(os.getpid(), signal.SIGTERM)\n"
        "    except stopping.StopRequested:\n"
        "        print('second', flush=True)\n"
        "    os.kill(os.getpid(), signal.SIGTERM)\n"
        "    print('survived', flush=True)\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == -signal.SIGTERM, proc.stderr
    assert proc.stdout == "second\n"


def test_the_previous_handlers_are_put_back_even_after_an_error():
    before = {s: signal.getsignal(s) for s in HANDLED}
    with pytest.raises(KeyError), stopping.stop_on_signals():
        assert all(signal.getsignal(s) is not before[s] for s in HANDLED)
        os.kill(os.getpid(), signal.SIGTERM)
        raise KeyError("the run failed")
    assert {s: signal.getsignal(s) for s in HANDLED} == before
    stopping.check()  # the signal of the run that failed is forgotten


def test_off_the_main_thread_nothing_is_installed_and_nothing_fails():
    before = signal.getsignal(signal.SIGTERM)
    seen = []

    def run():
        try:
            with stopping.stop_on_signals():
                seen.append(signal.getsignal(signal.SIGTERM))
                with stopping.watch(0.05):
                    time.sleep(0.3)  # no watchdog: no stall
                stopping.check()
            seen.append("done")
        except BaseException as err:  # noqa: B036 - whatever it is, the assertion below shows it
            seen.append(err)

    thread = threading.Thread(target=run)
    thread.start()
    thread.join(10)
    assert seen == [before, "done"]


def test_a_watch_without_heartbeats_raises_stalled_after_its_timeout():
    with stopping.stop_on_signals():
        start = time.monotonic()
        with pytest.raises(Stalled) as stalled, stopping.watch(0.3):
            time.sleep(10)  # a hanging task: interrupted by the watchdog
        waited = time.monotonic() - start
        assert stalled.value.timeout_s == 0.3 and str(stalled.value) == "no progress for 0.3 s"
        assert 0.3 <= waited < 3
        with stopping.watch(5.0):  # the next watch starts afresh
            time.sleep(0.3)
        stopping.check()


def test_heartbeats_keep_a_watch_alive_longer_than_its_timeout():
    with stopping.stop_on_signals():
        start = time.monotonic()
        with stopping.watch(0.4):
            while time.monotonic() - start < 1.0:  # 2.5 timeouts in all, a beat every 0.05 s
                time.sleep(0.05)
                stopping.check()
        time.sleep(0.6)  # outside the watch: a pause is no stall


def test_a_stop_signal_is_acted_on_within_the_grace_even_if_the_task_never_checks(monkeypatch):
    monkeypatch.setattr(stopping, "STOP_GRACE_S", 0.3)
    with stopping.stop_on_signals():
        start = time.monotonic()
        with pytest.raises(StopRequested) as stop, stopping.watch(None):  # no timeout: still watched
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(10)
        assert stop.value.signum == signal.SIGINT
        assert 0.3 <= time.monotonic() - start < 3


def test_outside_stop_on_signals_a_watch_watches_nothing():
    with stopping.watch(0.05):
        time.sleep(0.5)
    stopping.check()


@pytest.mark.parametrize(
    "signalled, code, line",
    [
        (False, 1, "error: no progress for 0.2 s, and the task did not respond: exiting now"),
        (True, 143, "error: stopped by SIGTERM, and the task did not respond: exiting now"),
    ],
)
def test_a_task_that_ignores_the_watchdog_ends_the_process_after_the_exit_grace(signalled, code, line):
    script = (
        "import os, signal, time\n"
        "from qe import stopping\n"
        "stopping.EXIT_GRACE_S, stopping.STOP_GRACE_S = 0.3, 0.2\n"
        "with stopping.stop_on_signals(), stopping.watch(0.2):\n"
        f"    if {signalled}:\n"
        "        os.kill(os.getpid(), signal.SIGTERM)\n"
        "    for _ in range(100):\n"
        "        try:\n"
        "            time.sleep(0.1)\n"
        "        except BaseException as err:\n"  # a task that swallows the watchdog's interrupt
        "            print(type(err).__name__, flush=True)\n"
        "print('finished')\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == code, proc.stderr
    assert proc.stderr.strip() == line
    assert proc.stdout == ("StopRequested\n" if signalled else "Stalled\n")
