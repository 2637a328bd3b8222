"""Finished runs read back: the report's figures and tables (``report``, ``outcomes``), rendering a run's
policy (``render``), and what a run directory written elsewhere may make this process build (``trust``).

May import everything of ``qe`` but ``qe.bench``; builds nothing a run directory names but the project's
own classes (``trust``).
"""
