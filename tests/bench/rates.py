"""What the benchmarks' printed figures must satisfy."""

import pytest


def assert_ratio_of_rounded_rates(ratio: float, num: float, den: float) -> None:
    """The benchmarks print rates rounded to 0.1 and ratios, rounded to 1e-3, of the unrounded rates.

    So `ratio` equals num/den up to the ratio's own rounding plus what rounding each rate by at most 0.05
    moves num/den (relatively 0.05/num + 0.05/den to first order; 1% more covers the higher orders). That is
    large when a rate is small: CI once timed EvoTorch at a few steps per second on the tiny problem below.
    """
    rounding = 1.01 * (num / den) * (0.05 / num + 0.05 / den)
    assert ratio == pytest.approx(num / den, abs=5e-4 + rounding)
