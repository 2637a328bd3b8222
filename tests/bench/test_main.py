"""``python -m qe.bench``: a benchmark by name, its own options (``--help`` included) passed on."""

import pytest

from qe.bench.__main__ import main


def test_a_benchmarks_own_help_is_shown(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["env", "--help"])
    assert exit_.value.code == 0 and "--steps" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, message", [([], "name a benchmark: one of env, gpu, novelty"), (["bogus"], "'bogus'")]
)
def test_no_or_an_unknown_benchmark_is_one_line_and_exit_2(capsys, argv, message):
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2 and message in capsys.readouterr().err.strip().splitlines()[-1]
