import pytest
import torch

from qe.algorithm.rankers import ScalarRanker


def test_centered_ranks_mode():
    u = ScalarRanker(mode="centered_ranks")(torch.tensor([[2.0], [1.0], [3.0]]))
    assert torch.allclose(u, torch.tensor([0.0, -0.5, 0.5], dtype=torch.float64))


def test_raw_mode_passes_weights_through():
    w = torch.tensor([0.3, -2.0, 7.5])
    assert torch.allclose(ScalarRanker(mode="raw")(w), w.double())


def test_errors_name_the_bad_value():
    with pytest.raises(ValueError, match="'median'"):
        ScalarRanker(mode="median")
    with pytest.raises(ValueError, match="exactly one objective, got 2"):
        ScalarRanker(mode="centered_ranks")(torch.zeros(4, 2))
