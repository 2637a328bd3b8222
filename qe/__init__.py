"""QE-ES: Evolution Strategies that select for evolvability (ES, E-ES, QE-ES).

The package is layered; a layer imports only those before it (and torch, numpy and the libraries):

- ``qe.parts``, ``qe.seeding``, ``qe.stopping``, ``qe.checks``: the protocol every part of a run follows,
  seeds as pure functions, stop signals and stalls, the constructors' value checks;
- ``qe.evaluation``: what a task is and how it runs episodes (records, tasks, policies, rollouts);
- ``qe.algorithm``: the math of one generation (strategies, noise, selection, rankers; with
  ``objectives/``);
- ``qe.run``: a run from its config (the trainer's loop, processes, outputs, loggers, the CLI);
- ``qe.analysis``: finished runs read back (the report, its figures, rendering), never running their code;
- ``qe.bench``: benchmarks of all of it.
"""
