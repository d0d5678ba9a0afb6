"""Hydraulic models (Eqs. 47-49, 92-94): bounds, monotonicity, saturation, derivatives."""

import numpy as np
import pytest

from sph.models.hydraulics import HydraulicModel, kozeny_carman, modified_kozeny_carman

MODELS = {
    "gardner": HydraulicModel("gardner", "gardner", 0.23, 1.0, 2.0, 1e-5),
    "van_genuchten": HydraulicModel("van_genuchten", "mualem", 0.075, 1.0, 13.0, 3e-3, shape_n=5.0),
    "vg_gardner": HydraulicModel("van_genuchten", "gardner", 0.0, 1.0, 0.5, 5e-5, shape_n=1.8),
}
HEADS = -np.concatenate([np.logspace(-4, 1.5, 60), [0.0]])[::-1]


@pytest.mark.parametrize("name", MODELS)
def test_bounds_and_monotonicity(name):
    model = MODELS[name]
    suction_order = np.sort(HEADS)[::-1]  # from saturated to dry
    saturation = model.saturation(suction_order)
    conductivity = model.hydraulic_conductivity(suction_order)
    assert np.all(saturation >= model.residual_saturation) and np.all(saturation <= model.saturated_saturation)
    assert np.all(np.diff(saturation) <= 1e-15)
    assert np.all(np.diff(conductivity) <= 1e-20)
    assert np.all(conductivity >= 0.0)


@pytest.mark.parametrize("name", MODELS)
def test_saturated_at_non_negative_head(name):
    model = MODELS[name]
    heads = np.array([0.0, 0.5, 3.0])
    assert np.all(model.saturation(heads) == model.saturated_saturation)
    assert np.all(model.hydraulic_conductivity(heads) == model.saturated_conductivity)
    assert np.all(model.saturation_slope(heads) == 0.0)
    assert model.hydraulic_conductivity(np.array([-1e-12]))[0] == pytest.approx(model.saturated_conductivity, rel=1e-6)


@pytest.mark.parametrize("name", MODELS)
def test_slope_matches_finite_differences(name):
    model = MODELS[name]
    heads = -np.logspace(-2, 1, 25)
    step = 1e-4 * np.abs(heads)  # large enough to keep round-off below 1e-7 where S is near S_res
    numeric = (model.saturation(heads + step) - model.saturation(heads - step)) / (2 * step)
    assert np.allclose(model.saturation_slope(heads), numeric, rtol=1e-5, atol=0)


def test_storage_coefficient():
    model = MODELS["gardner"]
    head = np.array([-1.0, 0.0])
    storage = model.storage(head, 0.4, 2e9)
    expected = model.saturation(head) * 0.4 * 9810 / 2e9 + 0.4 * model.saturation_slope(head)
    assert np.allclose(storage, expected)
    assert storage[1] == pytest.approx(0.4 * 9810 / 2e9)


def test_kozeny_carman_and_modified():
    assert kozeny_carman(0.36, 0.36, 1e-4) == pytest.approx(1e-4)
    assert kozeny_carman(0.40, 0.36, 1e-4) > 1e-4
    base = modified_kozeny_carman(0.36, 0.0, 0.0, 0.36, 5e-5, 3, 0.012, 0.0)
    assert base == pytest.approx(5e-5)
    assert modified_kozeny_carman(0.40, 0.0, 0.0, 0.36, 5e-5, 3, 0.012, 0.0) > base
    assert modified_kozeny_carman(0.36, 0.1, 0.0, 0.36, 5e-5, 3, 0.012, 0.0) < base
    assert modified_kozeny_carman(0.36, 0.0, 10.0, 0.36, 5e-5, 3, 0.012, 0.0) < base
    with pytest.raises(ValueError, match="porosity"):
        kozeny_carman(1.2, 0.36, 1e-4)


@pytest.mark.parametrize(
    "arguments, message",
    [
        (("gardner", "gardner", 0.5, 0.4, 2.0, 1e-5), "residual_saturation = 0.5"),
        (("van_genuchten", "mualem", 0.1, 1.0, 2.0, 1e-5, 1.0), "shape_n = 1.0"),
        (("gardner", "gardner", 0.1, 1.0, 2.0, -1e-5), "saturated_conductivity = -1e-05"),
        (("brooks", "gardner", 0.1, 1.0, 2.0, 1e-5), "retention = 'brooks'"),
    ],
)
def test_bad_parameters_are_named(arguments, message):
    with pytest.raises(ValueError, match=message):
        HydraulicModel(*arguments)
