"""A run: from its config (``config``, ``build``, ``settings``) to its parts, its processes (``launch``,
``distributed``, ``evaluator``), the loop (``trainer``), what it writes (``outputs``, ``figures``,
``loggers``), what it may cost (``budget``), what defines it (``identity``) and the CLI (``cli``).

May import everything of ``qe`` but ``qe.analysis``.
"""
