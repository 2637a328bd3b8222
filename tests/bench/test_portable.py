"""The portable benchmark's output (not its speed): both kernels timed, the bits compared."""

import json

import pytest

from qe.bench.portable import main as bench_portable
from qe.run.portable import cpu_flags

pytestmark = pytest.mark.skipif(not {"avx2", "fma"} <= cpu_flags(), reason="portable=true needs AVX2 and FMA")


@pytest.mark.slow  # a whole benchmark run; measuring the figures runs it too
def test_portable_benchmark_times_both_kernels_and_checks_the_bits(capsys):
    results = bench_portable(["--generations", "2", "--rounds", "1", "--envs", "deceptive_point"])
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1]) == results
    r = results["deceptive_point"]
    assert r["native_steps_per_s"] > 0 and r["portable_steps_per_s"] > 0 and r["ratio"] > 0
    assert (
        r["same_bits"] is True
    )  # a portable run started under another OpenBLAS kernel gives the same numbers
