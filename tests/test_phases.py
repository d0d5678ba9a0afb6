"""The five-phase state (Eqs. 1-5)."""

import numpy as np
import pytest

from sph.models.phases import Densities, check_volume_fractions, volume_fractions


def test_fractions_sum_to_one_and_match_eq_2(rng):
    porosity, fines, concentration, saturation = (rng.uniform(0, 1, 50) for _ in range(4))
    fractions = volume_fractions(porosity, fines, concentration, saturation)
    assert np.allclose(sum(fractions.values()), 1.0, atol=1e-15)
    assert np.allclose(fractions["solid_skeleton"] + fractions["erodible_fines"], 1 - porosity)
    assert np.allclose(fractions["water"] + fractions["fluidised_fines"], saturation * porosity)


def test_densities_of_a_saturated_sand():
    densities = Densities(solid=2656.0)
    partial = densities.partial(0.36, 0.2, 0.0, 1.0)
    assert partial["solid"] == pytest.approx(0.64 * 2656.0)
    assert partial["fluid"] == pytest.approx(0.36 * 1000.0)
    assert partial["total"] == pytest.approx(0.64 * 2656.0 + 360.0)
    erodible, fluidised = densities.fines_masses(0.36, 0.2, 0.0, 1.0)
    assert erodible == pytest.approx(340.0, rel=1e-3)  # Table 4's m_e0 (docs/errata.md E11)
    assert fluidised == 0.0
    assert densities.fluid(0.1) == pytest.approx(0.9 * 1000 + 0.1 * 2656)


def test_a_state_outside_zero_one_is_named():
    with pytest.raises(ValueError, match="fines_content = 1.2 at particle 1 after step 7"):
        check_volume_fractions([0.3, 0.3], [0.2, 1.2], [0.0, 0.0], [1.0, 1.0], where=" after step 7")
    check_volume_fractions([0.3], [0.2], [0.0], [1.0])
