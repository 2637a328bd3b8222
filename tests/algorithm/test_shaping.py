import torch

from qe.shaping import centered_ranks


def test_centered_ranks_span_and_order():
    x = torch.tensor([3.0, -1.0, 10.0, 0.5])
    r = centered_ranks(x)
    assert torch.allclose(r, torch.tensor([1 / 6, -0.5, 0.5, -1 / 6], dtype=torch.float64))


def test_centered_ranks_ties_share_their_mean_rank():
    r = centered_ranks(torch.tensor([1.0, 2.0, 2.0, 5.0, 2.0]))
    # ranks 0, (1+2+3)/3 = 2 for the three 2.0s, 4 -> /4 - 0.5
    assert torch.allclose(r, torch.tensor([-0.5, 0.0, 0.0, 0.5, 0.0], dtype=torch.float64))
    assert abs(float(r.sum())) < 1e-12


def test_centered_ranks_columnwise():
    x = torch.tensor([[0.0, 9.0], [1.0, 8.0], [2.0, 7.0]])
    r = centered_ranks(x)
    assert torch.allclose(r[:, 0], torch.tensor([-0.5, 0.0, 0.5], dtype=torch.float64))
    assert torch.allclose(r[:, 1], torch.tensor([0.5, 0.0, -0.5], dtype=torch.float64))
