"""The deceptive point robot's outcome, as the reduced study measured it (docs/results.md).

In the study (P = 1,000, σ 0.02, seeds 0–4, the default 10M noise table), within the first 50 generations
the largest fraction of a generation's offspring past the trap's wall was, per seed, ES: 0.009, 0, 0, 0, 0
and QE-ES: 0.075, 0.074, 0.038, 0.024, 0.021. The check reruns seeds 0–2 for 50 generations (runs are
deterministic, so these are the study's first 50 generations) and asserts the gap with a margin of
2–3× on either side: QE-ES's mean ≥ 0.03 (measured 0.062), ES's ≤ 0.01 (measured 0.003).
"""

import pytest

from qe.cli import train

SEEDS = (0, 1, 2)
GENERATIONS = 50


def max_escaped(compose_cfg, tmp_path, objective, seed):
    cfg = compose_cfg(
        f"objective={objective}", "env=deceptive_point", f"seed={seed}", f"generations={GENERATIONS}",
        "workers=2", "logger=local", "progress=false", "output.histogram=false",
        "output.population_every=1000",
    )  # fmt: skip
    rows = train(cfg, str(tmp_path / f"{objective}_s{seed}")).outputs.read_metrics()
    assert len(rows) == GENERATIONS
    return max(r["escaped_frac"] for r in rows)


@pytest.mark.regression
def test_qe_es_finds_the_way_past_the_trap_and_es_does_not(compose_cfg, tmp_path):
    es = [max_escaped(compose_cfg, tmp_path, "es", s) for s in SEEDS]
    qe = [max_escaped(compose_cfg, tmp_path, "quality_evolvability", s) for s in SEEDS]
    assert sum(qe) / len(qe) >= 0.03, (qe, es)
    assert sum(es) / len(es) <= 0.01, (qe, es)
    assert min(qe) > max(es), (qe, es)
