"""The two kinds of comparison (docs/decisions.md D66): what a case may register and how the harness judges.

An accuracy claim has a target fixed before the run and names where it comes from; a regression baseline
is a measured value with its date, commit and band. A case needs at least one accuracy claim, and its wrong
input must be caught by accuracy claims or order checks, never by a baseline alone.
"""

import dataclasses
import math

import pytest

from verification import registry
from verification.harness import _compare, verdicts
from verification.registry import (OrderCheck, RungOutput, VerificationCase, accuracy_claim, ladder_claim,
                                   regression_baseline)


def _case(comparisons, caught_by, orders=()):
    return VerificationCase(name="synthetic", title="t", description="d", ladder={"ci": [0.2, 0.1], "full": [0.1]},
                            comparisons=tuple(comparisons), orders=tuple(orders), parameters=dict,
                            run_rung=None, wrong_input={"field": 1.05}, wrong_input_caught_by=tuple(caught_by))


def _rungs(*values):
    return [RungOutput({"u": {"L2": value}}) for value in values]


CLAIM = accuracy_claim("u", "L2", 0.01, "physical scale", "1 % of the range", "range")
BASELINE = regression_baseline("u", "L2", {"ci": 1e-3, "full": 5e-4}, {"ci": "dx = 0.1", "full": "dx = 0.1"},
                               "range", date="2026-12-13", commit="abc1234")


def test_an_accuracy_claim_names_one_of_the_bases():
    with pytest.raises(ValueError, match="basis"):
        accuracy_claim("u", "L2", 0.01, "what we measured", "source", "range")


def test_a_ladder_claim_needs_a_positive_order():
    with pytest.raises(ValueError, match="positive order"):
        ladder_claim("u", "L2", 0.0, 0.0, "source", "range")


def test_a_case_without_an_accuracy_claim_is_refused():
    with pytest.raises(ValueError, match="at least one accuracy claim"):
        registry.register(_case([BASELINE], ["regression: u (L2)"]))


def test_a_wrong_input_caught_only_by_a_baseline_is_refused():
    with pytest.raises(ValueError, match="regression baseline"):
        registry.register(_case([CLAIM, BASELINE], ["regression: u (L2)"]))


def test_a_wrong_input_must_name_an_existing_check():
    with pytest.raises(ValueError, match="not one of its checks"):
        registry.register(_case([CLAIM], ["accuracy: v (L2)"]))


def test_claims_named_twice_are_refused():
    with pytest.raises(ValueError, match="named twice"):
        registry.register(_case([CLAIM, CLAIM], [CLAIM.label]))


def test_a_baseline_fails_above_its_band_and_moves_outside_it():
    spacings = [0.2, 0.1]
    unchanged = _compare(BASELINE, _rungs(2e-3, 1.1e-3), spacings, "ci")
    worse = _compare(BASELINE, _rungs(2e-3, 1.3e-3), spacings, "ci")
    better = _compare(BASELINE, _rungs(2e-3, 7e-4), spacings, "ci")
    assert unchanged["passed"] and not unchanged["moved"]
    assert not worse["passed"] and worse["moved"]
    assert better["passed"] and better["moved"]
    assert worse["kind"] == "regression" and worse["baseline_commit"] == "abc1234"
    assert worse["measured"] == 1e-3


def test_the_ladder_target_is_the_reference_error_plus_the_extrapolated_discretisation_error():
    claim = ladder_claim("u", "L2", 1e-4, 2.0, "source", "range")
    record = _compare(claim, _rungs(4e-3, 1e-3), [0.2, 0.1], "ci")
    # E_c - E_f = 3e-3 over r^p - 1 = 3: 1e-3, times F_s = 1.25, plus the reference's 1e-4
    assert math.isclose(record["tolerance"], 1e-4 + 1.25e-3)
    assert record["passed"] and record["basis"] == "ladder"


def test_an_error_that_stops_converging_fails_the_ladder_claim():
    claim = ladder_claim("u", "L2", 0.0, 2.0, "source", "range")
    floor = _compare(claim, _rungs(0.052, 0.051), [0.2, 0.1], "ci")
    growing = _compare(claim, _rungs(0.05, 0.06), [0.2, 0.1], "ci")
    assert not floor["passed"] and not growing["passed"]
    assert growing["tolerance"] == 0.0


def test_a_coarse_rung_gone_wild_cannot_widen_a_capped_ladder_claim():
    uncapped = ladder_claim("u", "L2", 0.0, 2.0, "source", "range")
    capped = ladder_claim("u", "L2", 0.0, 2.0, "source", "range", at_most=0.1)
    rungs = _rungs(10.0, 0.5)
    assert _compare(uncapped, rungs, [0.2, 0.1], "ci")["passed"]
    record = _compare(capped, rungs, [0.2, 0.1], "ci")
    assert record["tolerance"] == 0.1 and not record["passed"]


def test_the_headline_must_be_an_accuracy_claim():
    case = _case([CLAIM, BASELINE], [CLAIM.label])
    with pytest.raises(ValueError, match="headline"):
        registry.register(dataclasses.replace(case, headline=BASELINE.label))


def test_a_ladder_must_run_from_coarse_to_fine():
    case = dataclasses.replace(_case([CLAIM], [CLAIM.label]), ladder={"ci": [0.1, 0.2], "full": [0.1]})
    with pytest.raises(ValueError, match="coarse to fine"):
        registry.register(case)


def test_stored_records_without_a_kind_are_classified_by_their_source():
    assert registry.stored_kind({"tolerance_source": "1.25 x measured on 2026-12-13"}) == "regression"
    assert registry.stored_kind({"tolerance_source": "1 % of the head range"}) == "accuracy"
    assert registry.stored_kind({"kind": "regression", "tolerance_source": "anything"}) == "regression"


def test_verdicts_count_each_kind_apart():
    spacings = [0.2, 0.1]
    rungs = _rungs(2e-3, 1.3e-3)
    comparisons = [_compare(CLAIM, rungs, spacings, "ci"), _compare(BASELINE, rungs, spacings, "ci")]
    orders = [{"passed": True}]
    result = verdicts(comparisons, orders)
    assert result["counts"] == {"accuracy": 1, "order": 1, "regression": 1}
    assert result["accuracy_passed"] and result["orders_passed"] and not result["regression_passed"]
    assert not result["passed"] and result["regression_moved"] == 1


def test_every_registered_case_has_claims_and_a_wrong_input_caught_by_them():
    for name in registry.names():
        case = registry.get(name)
        assert case.accuracy_claims(), name
        labels = {c.label for c in case.accuracy_claims()} | {o.label for o in case.orders}
        assert set(case.wrong_input_caught_by) <= labels, name
        if len(case.spacings("ci")) > 1:
            assert case.orders, f"{name} has a ladder but no order check"


def test_order_check_labels():
    assert OrderCheck("u", "L2", 2.0, 1.5, "r").label == "order: u (L2)"
    assert CLAIM.label == "accuracy: u (L2)" and BASELINE.label == "regression: u (L2)"
