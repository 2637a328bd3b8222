"""The algorithm: one generation's math on plain tensors, with no I/O and no process groups. Strategies
(``strategy``, ``open_es``, ``meta``) ask for offspring and are told their utilities; ``es`` holds the
mirrored sampling and the gradient; ``selection`` turns evaluations into utilities with ``objectives/``
and ``rankers``; ``noise`` and ``shaping`` are what they share.

May import ``qe.parts``, ``qe.seeding``, ``qe.checks``, ``qe.evaluation.records`` (the data it reads)
and ``objectives``; nothing of ``qe.run`` or ``qe.analysis``.
"""
