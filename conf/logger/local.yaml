# No tracker: the run directory (metrics.jsonl, population/, checkpoint.pt, PNGs) is the record.
_target_: qe.run.loggers.LocalLogger
