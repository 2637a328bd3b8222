# A MAP-Elites grid of policies choosing where ES searches next (docs/examples/elite_archive.py).
_target_: docs.examples.elite_archive.EliteArchive
cells: 10
extent: 40.0
switch_every: 10
