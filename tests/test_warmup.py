"""sph.warmup: the coupled solver compiled ahead of a run (docs/decisions.md D49)."""

import pytest

from sph.warmup import compile_dimension, main, warm_up


@pytest.mark.parametrize("dims", [(0,), (1, 4), (3,)])
def test_bad_dimension_is_named_before_any_process_starts(dims):
    with pytest.raises(ValueError, match=r"not among 1, 2"):
        warm_up(dims)


def test_command_line_names_a_bad_dimension(capsys):
    assert main(["--dims", "5"]) == 2
    assert "[5] not among 1, 2" in capsys.readouterr().err


@pytest.mark.parametrize("dim", [3, 4])
def test_compile_dimension_refuses_other_dimensions(dim):
    with pytest.raises(ValueError, match=f"dim = {dim}"):
        compile_dimension(dim)


def test_one_dimensional_column_runs_both_head_modes():
    # loaded from the cache when the suite's warm-up (tests/conftest.py) has run
    compile_dimension(1)
