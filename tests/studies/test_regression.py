"""The deceptive point robot's outcome, as the study measured it (docs/studies/paper.md).

In the study (unicycle robot, the paper-proportioned trap, P = 1,000, σ 0.02, 200 generations, seeds 0–9),
ES stayed pinned at the front wall in every seed (never more than 0.3% of a generation past it), while
QE-ES spread its offspring inside the trap from the first generations and, later, got a majority past the
wall in 6 of 10 seeds. The check reruns the first 30 generations of seeds 0–2 and of QE-ES seed 6, the seed
that got out first in the study, one test per seed so that the suite's processes share them. The study ran
on torch's ``baddbmm`` policy products; the policies now run on numpy's (other rounding, so other
samples of the same runs), and the figures below were measured again on them (ES's did not change
in the digits given). Asserted with a margin of 4× or more except where said:

- ES, seeds 0–2: largest escaped fraction 0, 0, 0.002 (asserted ≤ 0.01); population mean fitness at
  generation 29 5.450 in each (pinned at the wall; asserted ≥ 5.4); evolvability 0.022, 0.046, 0.040
  (asserted ≤ 0.2).
- QE-ES, seeds 0–2: evolvability at generation 29 5.76, 77.4, 5.00 (asserted ≥ 1.0, and ≥ 25× ES's of the
  same seed); inside the trap it trades fitness for spread, out of it it gains: mean fitness 1.31 and
  4.45 (seeds 0, 2: below ES's) and 8.09 in seed 1, whose generation 28 was the first with more than a
  quarter past the wall (0.51 at generation 29). Asserted: below ES's, or more than a quarter out.
  (On torch's products all three stayed inside: 3.53, 2.10, 2.90.)
- QE-ES, seed 6: largest escaped fraction within 30 generations 0.506, first above 0.25 at generation 14
  (asserted ≥ 0.25: a margin of 2×; on torch's products 0.518, also generation 14).
"""

import pytest

from qe.run.launch import train


def run(compose_cfg, tmp_path, objective, seed, generations):
    cfg = compose_cfg(
        f"objective={objective}", "env=deceptive_point", f"seed={seed}", f"generations={generations}",
        "workers=1", "env.task.batch_size=1005", "logger=local", "progress=false", "output.histogram=false",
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
    inside, out = qe[-1]["fitness_mean"] < es[-1]["fitness_mean"], qe[-1]["escaped_frac"] > 0.25
    assert inside or out, (qe[-1], es[-1])


@pytest.mark.regression
def test_qe_es_gets_a_quarter_of_a_generation_out_within_30_generations(compose_cfg, tmp_path):
    out = run(compose_cfg, tmp_path, "quality_evolvability", 6, 30)
    assert max(r["escaped_frac"] for r in out) >= 0.25
