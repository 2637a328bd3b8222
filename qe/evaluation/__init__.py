"""Evaluation: the contract between the ES and a task (``records``: jobs in, evaluations out), the tasks
(``tasks``), and what env tasks run (``policy``, ``obs_norm``, ``rollout``, ``work``).

May import ``qe.parts``, ``qe.seeding``, ``qe.stopping``, ``qe.checks`` and ``envs``; nothing of
``qe.algorithm``, ``qe.run`` or ``qe.analysis``.
"""
