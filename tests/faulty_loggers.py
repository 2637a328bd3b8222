"""Trackers that fail in the ways a real one can (a full disk, a lost connection)."""

from qe.run.loggers import LocalLogger


class FailsAtTheEnd(LocalLogger):
    """Records nothing, and fails when the run ends (writing its final checkpoint, say)."""

    def finish(self, end):
        raise OSError(28, "No space left on device")


class FailsToStart(LocalLogger):
    def start(self, run):
        raise ConnectionError("the tracker's server refused the connection")
