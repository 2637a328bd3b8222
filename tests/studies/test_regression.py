"""The deceptive point robot's outcome, as the fall-back study measured it (docs/studies/fall-back.md).

In the study (the configs' robot, ``soft_reversing_unicycle``; the paper-proportioned trap, P = 1,000,
σ 0.02, 200 generations, seeds 0–9), ES stayed pinned at the front wall in every seed (never more than
0.1% of a generation past it), while QE-ES got a majority past the wall in every seed, in 6 of them
within 20 generations. The check reruns the first 30 generations of seeds 0–2 (one worker, one wave of
1,005 robots), one test per seed so that the suite's processes share them (CI runs seed 0; ``-m slow``
all three), with ``portable=true``: the
AVX2 kernels, so the same numbers on any x86-64 machine with AVX2 (the study ran with one machine's
native kernels). Measured at generation 29 under ``portable=true`` (on an AMD EPYC without AVX-512), with
the compiled world and policies (numba: the C library's cos and sin, sums in input order, Eigen's
rational tanh), asserted with a margin of 2.5× or more:

- ES, seeds 0–2: largest escaped fraction 0.001, 0, 0.001 (asserted ≤ 0.01); population mean fitness
  5.450 in each (pinned at the wall; asserted ≥ 5.4); evolvability 0.019, 0.029, 0.028 (asserted ≤ 0.2).
- QE-ES, seeds 0–2: largest escaped fraction within 30 generations 0.909, 0.738, 0.819, first above a
  quarter at generations 16, 17 and 9 (asserted ≥ 0.25); evolvability 438, 606, 555, that is 23,598×,
  21,100× and 19,782× ES's of the same seed (asserted ≥ 100×).
"""

import json
import subprocess
import sys

import pytest

from qe.run.portable import cpu_flags
from tests.conftest import ROOT

pytestmark = pytest.mark.skipif(
    not {"avx2", "fma"} <= cpu_flags(), reason="portable=true needs an x86-64 CPU with AVX2 and FMA"
)


def run(tmp_path, objective, seed, generations):
    """A run of the study's config under ``portable=true`` (a process of its own: the kernels are pinned
    before the libraries load), its metrics rows."""
    run_dir = tmp_path / f"{objective}_s{seed}"
    args = [
        "portable=true", f"objective={objective}", "env=deceptive_point", f"seed={seed}",
        f"generations={generations}", "workers=1", "env.task.batch_size=1005", "logger=local",
        "progress=false", "output.histogram=false", "output.population_every=1000",
        f"hydra.run.dir={run_dir}",
    ]  # fmt: skip
    subprocess.run([sys.executable, str(ROOT / "train.py"), *args], cwd=ROOT, check=True, capture_output=True)
    rows = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    assert len(rows) == generations
    return rows


@pytest.mark.regression
@pytest.mark.parametrize(
    "seed", [0, pytest.param(1, marks=pytest.mark.slow), pytest.param(2, marks=pytest.mark.slow)]
)
def test_es_stays_pinned_at_the_wall_while_qe_es_gets_out(tmp_path, seed):
    es = run(tmp_path, "es", seed, 30)
    qe = run(tmp_path, "quality_evolvability", seed, 30)
    assert max(r["escaped_frac"] for r in es) <= 0.01
    assert es[-1]["fitness_mean"] >= 5.4 and es[-1]["evolvability"] <= 0.2, es[-1]
    assert qe[-1]["evolvability"] >= 100 * es[-1]["evolvability"], (qe[-1], es[-1])
    assert max(r["escaped_frac"] for r in qe) >= 0.25, [r["escaped_frac"] for r in qe]
