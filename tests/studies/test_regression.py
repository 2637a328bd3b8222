"""The deceptive point robot's outcome, as the study measured it (docs/results.md, issue 12).

In the study (unicycle robot, the paper-proportioned trap, P = 1,000, σ 0.02, 200 generations, seeds 0–9),
ES stayed pinned at the front wall in every seed (never more than 0.3% of a generation past it), while
QE-ES spread its offspring inside the trap from the first generations and, later, got a majority past the
wall in 6 of 10 seeds. The check reruns the first 30 generations of seeds 0–2 and of QE-ES seed 6, the seed
that got out first (runs are deterministic, so these are the study's own generations), one test per seed so
that the suite's processes share them. Measured there, and asserted with a margin of 4× or more except where
said:

- ES, seeds 0–2: largest escaped fraction 0, 0, 0.002 (asserted ≤ 0.01); population mean fitness at
  generation 29 5.450 in each (pinned at the wall; asserted ≥ 5.4); evolvability 0.022, 0.046, 0.040
  (asserted ≤ 0.2).
- QE-ES, seeds 0–2: evolvability at generation 29 7.16, 7.63, 7.87 (asserted ≥ 1.0, and ≥ 25× ES's of the
  same seed); mean fitness 3.53, 2.10, 2.90 (below ES's: it trades fitness for spread inside the trap).
- QE-ES, seed 6: largest escaped fraction within 30 generations 0.518, first above 0.25 at generation 14
  (asserted ≥ 0.25: a margin of 2×).
"""

import pytest

from qe.cli import train


def run(compose_cfg, tmp_path, objective, seed, generations):
    cfg = compose_cfg(
        f"objective={objective}", "env=deceptive_point", f"seed={seed}", f"generations={generations}",
        "workers=2", "logger=local", "progress=false", "output.histogram=false",
        "output.population_every=1000",
    )  # fmt: skip
    rows = train(cfg, str(tmp_path / f"{objective}_s{seed}")).outputs.read_metrics()
    assert len(rows) == generations
    return rows


@pytest.mark.regression
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_es_stays_pinned_at_the_wall_while_qe_es_spreads(compose_cfg, tmp_path, seed):
    es = run(compose_cfg, tmp_path, "es", seed, 30)
    qe = run(compose_cfg, tmp_path, "quality_evolvability", seed, 30)
    assert max(r["escaped_frac"] for r in es) <= 0.01
    assert es[-1]["fitness_mean"] >= 5.4 and es[-1]["evolvability"] <= 0.2, es[-1]
    assert qe[-1]["evolvability"] >= max(1.0, 25 * es[-1]["evolvability"]), (qe[-1], es[-1])
    assert qe[-1]["fitness_mean"] < es[-1]["fitness_mean"]


@pytest.mark.regression
def test_qe_es_gets_a_quarter_of_a_generation_out_within_30_generations(compose_cfg, tmp_path):
    out = run(compose_cfg, tmp_path, "quality_evolvability", 6, 30)
    assert max(r["escaped_frac"] for r in out) >= 0.25
