"""Verification: every registered case, SPH against its reference at the ci level.

Parametrised over the registry, so a new case is tested the moment it is
registered. Each case passes with its own tolerances and order checks (see
the case modules for where each number comes from), and fails under its
declared wrong input (for example the advection speed 5 % off): a comparison
that cannot fail verifies nothing. The wrong input must be caught by the
accuracy claims or order checks the case names (``wrong_input_caught_by``),
not by a regression baseline alone: a baseline says the result changed, not
that it is wrong.
"""

import pytest

from verification import registry
from verification.harness import run_case

CASES = registry.names()


@pytest.mark.verification
@pytest.mark.parametrize("name", CASES)
def test_case_passes_at_ci_level(name, tmp_path):
    metrics = run_case(name, "ci", tmp_path)
    failures = [c for c in metrics["comparisons"] if not c["passed"]] + [o for o in metrics["orders"] if not o["passed"]]
    assert not failures, failures
    assert (tmp_path / name / "metrics.json").exists()
    assert (tmp_path / name / "arrays.npz").exists()


@pytest.mark.verification
@pytest.mark.parametrize("name", CASES)
def test_case_fails_on_wrong_input(name):
    case = registry.get(name)
    metrics = run_case(case, "ci", sph_scaling=case.wrong_input, study=False)
    assert not metrics["passed"], f"{name} still passes with {case.wrong_input}"
    verdicts = {check["label"]: check for check in metrics["comparisons"] + metrics["orders"]}
    for label in case.wrong_input_caught_by:
        check = verdicts[label]
        assert check["kind"] in ("accuracy", "order"), label
        assert not check["passed"], f"{name}: {label} still passes with {case.wrong_input}: {check}"
