"""Trackers that fail in the ways a real one can (a full disk, a lost connection)."""

from qe.run.loggers import LocalLogger


class FailsAtTheEnd(LocalLogger):
    """Records nothing, and fails when the run hands it its final checkpoint."""

    def log_checkpoint(self, path):
        raise OSError(28, "No space left on device")


class FailsToStart(LocalLogger):
    def start(self, config, run_dir, state=None):
        raise ConnectionError("the tracker's server refused the connection")
