"""The peers benchmark's output (not its speed), and the policy layout it hands EvoTorch."""

import json

import pytest
import torch

from tests.bench.rates import assert_ratio_of_rounded_rates


def test_peers_benchmark_times_both_frameworks_on_one_problem(capsys):
    pytest.importorskip("evotorch", reason="the peers benchmark's extra: pip install -e '.[bench]'")
    from qe.bench.peers import main as bench_peers

    args = ["--population", "8", "--steps", "40", "--generations", "2", "--rounds", "1"]
    results = bench_peers(args)
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1]) == results
    for key in ("ours_steps_per_s", "evotorch_steps_per_s", "bare_steps_per_s"):
        assert results[key] > 0
    ours, theirs = results["ours_steps_per_s"], results["evotorch_steps_per_s"]
    assert_ratio_of_rounded_rates(results["ratio_vs_evotorch"], ours, theirs)


def test_torch_layout_is_torch_linears_parameter_order():
    from qe.bench.peers import torch_layout
    from qe.evaluation.policy import MLPPolicy

    pol = MLPPolicy(5, 3, hidden=(4,), activation="tanh", output_init_scale=1.0)
    theta = pol.init_params(torch.Generator().manual_seed(0))
    net = torch.nn.Sequential(torch.nn.Linear(5, 4), torch.nn.Tanh(), torch.nn.Linear(4, 3))
    torch.nn.utils.vector_to_parameters(torch_layout(pol, theta), net.parameters())
    obs = torch.randn(2, 5)
    assert torch.allclose(net(obs), pol(theta.expand(2, -1), obs), atol=1e-6)
