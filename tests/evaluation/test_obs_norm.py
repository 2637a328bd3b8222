import torch

from qe.evaluation.obs_norm import ObsNormalizer
from tests.builders import OBS_NORM


def test_initial_statistics_are_mean_0_std_1():
    n = ObsNormalizer(3, **OBS_NORM)
    assert torch.allclose(n.mean, torch.zeros(3, dtype=torch.float64))
    assert torch.allclose(n.std, torch.ones(3, dtype=torch.float64))


def test_statistics_follow_the_data_with_a_variance_floor_and_clip():
    n = ObsNormalizer(2, clip=5.0, min_var=1e-2)
    x = torch.randn(10_000, 2, dtype=torch.float64) * torch.tensor([3.0, 0.01], dtype=torch.float64) + 2.0
    n.increment(x.sum(0), (x * x).sum(0), x.shape[0])
    assert torch.allclose(n.mean, torch.tensor([2.0, 2.0], dtype=torch.float64), atol=0.1)
    assert abs(float(n.std[0]) - 3.0) < 0.1
    assert float(n.std[1]) == 0.1  # sqrt(max(var ≈ 1e-4, 1e-2))
    mean, std = n.frozen()
    out = n.normalize(torch.tensor([[2.0, 100.0]]), mean, std)
    assert float(out[0, 1]) == 5.0


def test_state_round_trip():
    n = ObsNormalizer(2, **OBS_NORM)
    n.increment(torch.tensor([1.0, 2.0]), torch.tensor([3.0, 4.0]), 2)
    m = ObsNormalizer(2, **OBS_NORM)
    m.load_state_dict(n.state_dict())
    assert torch.equal(m.mean, n.mean) and torch.equal(m.std, n.std)
