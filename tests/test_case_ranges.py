"""Issue 34: no value a user types gets past the loader to crash the solver or give nonsense.

Every numeric key has a range (physical, or a stated plausibility bound) whose message names the key, the value,
the bound and its unit; the entries of lists and tables are checked like scalars; quantities derived from several
keys (particle count and memory, step count, end_time against the output times, output times on whole steps, the
spacing against the coordinates, the ghost layers, widths and rates) are checked before anything is allocated.
"""

import ast
import copy
import inspect
import math
import warnings
from itertools import pairwise
from typing import Annotated, get_args, get_origin

import numpy as np
import pytest

from sph.core.boundaries import box_with_ghosts
from sph.io import case as schema
from sph.io import case_checks, quantities
from sph.io.case import CaseError, CaseWarning, available_cases, case_path, load_case
from verification.mutation import set_value


def shipped(name):
    """The shipped case ``name`` as a plain dictionary (SI, defaults filled)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CaseWarning)
        return copy.deepcopy(load_case(case_path(name)).to_dict())


def changed(name, path, value):
    """The shipped case with the value at ``path`` (keys and list indices) replaced."""
    return set_value(shipped(name), path, value)


def error_of(data):
    """The CaseError message of ``data``."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CaseWarning)
        with pytest.raises(CaseError) as caught:
            load_case(data)
    message = str(caught.value)
    assert "Traceback" not in message and "pydantic" not in message
    return message


def loads(data):
    """The loaded case of ``data`` and the CaseWarnings it gave."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        case = load_case(data)
    return case, [w for w in caught if issubclass(w.category, CaseWarning)]


# ---------------------------------------------------------------- shipped cases


def test_every_shipped_case_loads_with_at_most_one_warning():
    for name in available_cases():
        case, caught = loads(case_path(name))
        assert case.case.name == name
        assert len(caught) <= 1, name
        assert case.domain.max_particles is None and case.time.max_steps is None
        assert case.particle_limit == case_checks.default_particle_limit(
            case.case.physics, case.domain.dimension, case.time.integration, len(case.time.output_times))
        assert case.time.step_limit == quantities.DEFAULT_MAX_STEPS


def test_shipped_cases_keep_within_the_default_limits():
    """The longest shipped case is consolidation_k6_* at 3.33e9 steps, a third of the default time.max_steps."""
    longest = 0.0
    for name in available_cases():
        case, _ = loads(case_path(name))
        steps = case.time.end_time / (case.time.max_time_step or 100 * case.time.time_step
                                      if case.adaptive_steps else case.time.time_step)
        longest = max(longest, steps)
        particles = case_checks.estimated_particles(case.domain, case.case.physics)
        assert particles <= case.particle_limit / 100, name
    assert longest == pytest.approx(333.0166955 / 1e-7)
    assert quantities.DEFAULT_MAX_STEPS >= 3 * longest


# ---------------------------------------------------------------- ranges of scalars

# (shipped case, path, value, fragment of the message after "key = value: ")
OUT_OF_RANGE = [
    # densities, gravity, moduli
    ("seepage_infiltration_1d", ("seepage", "fluid_density"), 3.0e4,
     "must be <= 25000 (kg/m^3): plausibility bound, above osmium"),
    ("erosion_column_1d", ("erosion", "solid_density"), 0.5, "must be >= 1 (kg/m^3): plausibility bound, below air"),
    ("simple_shear_s00_e00", ("soil", "density"), 1e300, "must be <= 25000 (kg/m^3)"),
    ("consolidation_k4_mixture", ("consolidation", "solid_density"), 1e300, "must be <= 25000 (kg/m^3)"),
    ("seepage_infiltration_1d", ("seepage", "gravity"), 1e5, "must be <= 10000 (m/s^2): plausibility bound"),
    ("simple_shear_s00_e00", ("soil", "young_modulus"), 1e300,
     "must be <= 2e+12 (Pa): plausibility bound, above diamond"),
    ("consolidation_k4_mixture", ("consolidation", "young_modulus"), 1e300, "must be <= 2e+12 (Pa)"),
    ("seepage_infiltration_1d", ("seepage", "fluid_bulk_modulus"), 1e300, "must be <= 2e+12 (Pa)"),
    # stresses, cohesions, loads, suction
    ("simple_shear_s00_e00", ("soil", "peak_cohesion"), 1e300, "must be <= 1e+10 (Pa): plausibility bound, 10 GPa"),
    ("simple_shear_s00_e00", ("soil", "suction_cohesion"), 1e11, "must be <= 1e+10 (Pa)"),
    ("simple_shear_s00_e00", ("soil", "atmospheric_pressure"), 1e300, "must be <= 1e+10 (Pa)"),
    ("simple_shear_s00_e00", ("shear", "initial_stress"), -1e300, "must lie in [-1e+10, 1e+10] (Pa)"),
    ("simple_shear_s00_e00", ("shear", "suction"), 1e300, "must be <= 1e+10 (Pa)"),
    ("consolidation_k4_mixture", ("consolidation", "load"), 1e300, "must be <= 1e+10 (Pa)"),
    ("consolidation_k4_mixture", ("consolidation", "initial_stress"), 1e11, "must lie in [-1e+10, 1e+10] (Pa)"),
    # conductivity, flux, heads, coordinates
    ("seepage_infiltration_1d", ("seepage", "saturated_conductivity"), 1e300,
     "must be <= 10 (m/s): plausibility bound, above open gravel"),
    ("seepage_infiltration_1d", ("seepage", "boundaries", "top", "flux"), 1e300, "must lie in [-10, 10] (m/s)"),
    ("seepage_infiltration_1d", ("seepage", "boundaries", "bottom", "head"), 1e300,
     "must lie in [-1e+06, 1e+06] (m): plausibility bound, ten times the suction of oven-dry soil"),
    ("erosion_sterpi_i055", ("seepage", "initial_profile", "head", 0), 1e300, "must lie in [-1e+06, 1e+06] (m)"),
    ("erosion_sterpi_i055", ("seepage", "initial_profile", "elevation", 1), 1e300, "must lie in [-1e+06, 1e+06] (m)"),
    ("consolidation_k4_mixture", ("consolidation", "drained_boundaries", "top", "head"), -1e7,
     "must lie in [-1e+06, 1e+06] (m)"),
    ("seepage_infiltration_1d", ("seepage", "initial_water_table"), 1e300, "must lie in [-1e+06, 1e+06] (m)"),
    ("advection_top_hat", ("domain", "upper", 0), 1e300,
     "must lie in [-1e+06, 1e+06] (m): plausibility bound, 1000 km"),
    ("seepage_infiltration_2d_strip", ("domain", "lower", 1), -1e300, "must lie in [-1e+06, 1e+06] (m)"),
    ("advection_gaussian", ("domain", "spacing"), 1e-9, "must be >= 1e-06 (m): plausibility bound, 1 micrometre"),
    ("advection_gaussian", ("advection", "centre", 0), 1e300, "must lie in [-1e+06, 1e+06] (m)"),
    ("advection_gaussian", ("advection", "width"), 1e300, "must be <= 1e+06 (m)"),
    ("simple_shear_s00_e00", ("shear", "ring_width"), 1e300, "must be <= 1e+06 (m)"),
    # hydraulic functions
    ("seepage_infiltration_1d", ("seepage", "shape_a"), 1e300, "must be <= 10000 (1/m): plausibility bound"),
    ("erosion_column_1d", ("seepage", "shape_n"), 100.0, "must be <= 20: plausibility bound"),
    ("erosion_column_1d", ("seepage", "mualem_exponent"), -100.0, "must lie in [-10, 10]: plausibility bound"),
    # rates, stabilisation
    ("simple_shear_s00_e00", ("shear", "shear_rate"), 1e300, "must be <= 10000 (1/s): plausibility bound"),
    ("simple_shear_s00_e00", ("shear", "shear_rate"), 1e8, "must be <= 10000 (1/s)"),
    ("simple_shear_s00_e00", ("shear", "artificial_viscosity"), 1e300,
     "must be <= 10: plausibility bound, the literature uses 0.01-1"),
    ("consolidation_k4_mixture", ("consolidation", "artificial_viscosity"), 11.0, "must be <= 10"),
    ("consolidation_k4_mixture", ("consolidation", "artificial_viscosity_beta"), 1e300, "must be <= 10"),
    ("consolidation_k4_mixture", ("consolidation", "artificial_stress"), 2.0, "must lie in [0, 1]"),
    ("consolidation_k4_mixture", ("consolidation", "artificial_stress_exponent"), 100.0, "must be <= 10"),
    ("consolidation_k4_mixture", ("consolidation", "damping"), 2.0, "must lie in [0, 1]"),
    # erosion
    ("erosion_column_1d", ("erosion", "erosion_coefficient"), 1e300, "must be <= 1e+08 (1/m): plausibility bound"),
    ("erosion_column_1d", ("erosion", "deposition_coefficient"), 1e9,
     "with deposition_law = 'law1', must be <= 1e+08 (1/m)"),
    ("erosion_column_1d", ("erosion", "critical_gradient"), 1e300, "must be <= 100: plausibility bound"),
    ("erosion_column_1d", ("erosion", "clogging_coefficient"), 1e3, "must be <= 100 (m^3/kg)"),
    ("erosion_column_1d", ("erosion", "permeability_exponent"), 100.0, "must be <= 20"),
    ("erosion_column_1d", ("erosion", "residual_permeability"), 2.0, "must lie in [0, 1]"),
    # a pore fluid softer than air (1e-300 Pa made the growth rates of Eqs. 79-80 infinite: a traceback in the sweep)
    ("consolidation_k4_mixture", ("seepage", "fluid_bulk_modulus"), 1e-300, "must be >= 1000 (Pa): plausibility bound"),
    # the soil model's coefficients
    ("simple_shear_s00_e00", ("soil", "suction_cohesion_rate"), 1e5, "must be <= 10000: plausibility bound"),
    ("simple_shear_s00_e00", ("soil", "softening_rate"), 1e300, "must be <= 10000"),
    ("simple_shear_s00_e00", ("soil", "dilatancy_decay"), 1e300, "must be <= 10000"),
    # times
    ("advection_gaussian", ("time", "end_time"), 1e300, "must be <= 1e+10 (s): plausibility bound, about 317 years"),
    ("advection_gaussian", ("time", "time_step"), 1e11, "must be <= 1e+10 (s)"),
    ("advection_gaussian", ("time", "output_times", 1), 1e300, "must be <= 1e+10 (s)"),
    ("consolidation_k4_mixture", ("consolidation", "ramp_duration"), 1e300, "must be <= 1e+10 (s)"),
    ("seepage_infiltration_1d", ("time", "picard_tolerance"), 1e-20, "must lie in [1e-12, 1] (m)"),
    # advection
    ("advection_gaussian", ("advection", "velocity", 0), 1e300, "must lie in [-10000, 10000] (m/s)"),
    ("advection_gaussian", ("advection", "amplitude"), 1e300, "must be <= 1e+06: plausibility bound"),
    # integers
    ("advection_top_hat", ("advection", "regularisation_interval"), 2**40, "must be <= 2147483647"),
    ("erosion_column_1d", ("erosion", "regularisation_interval"), 2**40, "must be <= 2147483647"),
    ("consolidation_k4_mixture", ("consolidation", "stress_regularisation_interval"), 2**40, "must be <= 2147483647"),
    ("advection_gaussian", ("domain", "seed"), 2**64, "must be <= 9223372036854775807"),
    ("advection_gaussian", ("domain", "max_particles"), 0, "must be >= 1"),
    ("advection_gaussian", ("domain", "max_particles"), 2**40, "must be <= 2147483647: the neighbour lists hold"),
    ("advection_gaussian", ("time", "max_steps"), 2**60, "must be <= 9007199254740992"),
    ("advection_gaussian", ("time", "max_steps"), 1.5, "expected an integer"),
]


def key_of(path):
    return "".join(f"[{part}]" if isinstance(part, int) else f".{part}" for part in path)[1:]


@pytest.mark.parametrize(("name", "path", "value", "fragment"), OUT_OF_RANGE,
                         ids=[f"{key_of(path)}={value!r}" for _, path, value, _ in OUT_OF_RANGE])
def test_out_of_range_value_is_named_with_its_bound(name, path, value, fragment):
    message = error_of(changed(name, path, value))
    assert f"{key_of(path)} = {value!r}: {fragment}" in message, message


def test_erosion_cividini_parameters_are_bounded():
    data = shipped("erosion_column_1d")
    data["erosion"].update(ultimate_fines="cividini_gioda", cividini_limit=0.1, cividini_reference_flux=100.0,
                           cividini_slope=2.0)
    message = error_of(data)
    assert "erosion.cividini_reference_flux = 100.0: must be <= 10 (m/s)" in message
    assert "erosion.cividini_slope = 2.0: must lie in [0, 1]" in message


def test_deposition_law_3_has_its_own_bound():
    data = shipped("erosion_column_1d")
    data["erosion"].update(deposition_law="law3", deposition_coefficient=1e9)
    load_case(data)  # 1e9 s/m^2 is within law 3's bound
    data["erosion"]["deposition_coefficient"] = 1e13
    assert ("erosion.deposition_coefficient = 10000000000000.0: with deposition_law = 'law3', must be <= 1e+12 (s/m^2)"
            in error_of(data))


def test_a_bound_is_checked_after_the_unit_conversion():
    message = error_of(changed("simple_shear_s00_e00", ("soil", "young_modulus"), "3000 GPa"))
    assert "soil.young_modulus = '3000 GPa': must be <= 2e+12 (Pa)" in message
    message = error_of(changed("seepage_infiltration_1d", ("seepage", "saturated_conductivity"), "2000 cm/s"))
    assert "seepage.saturated_conductivity = '2000 cm/s': must be <= 10 (m/s)" in message


def test_a_dimensionless_value_given_as_a_string_is_refused():
    message = error_of(changed("consolidation_k4_mixture", ("consolidation", "damping"), "0.02"))
    assert "consolidation.damping = '0.02': expected a plain number, not a string; write 0.02 without quotes" in message


def field_docstrings(model):
    """key -> the docstring written under it in the source of the section model."""
    body = ast.parse(inspect.getsource(model)).body[0].body
    return {node.target.id: following.value.value for node, following in pairwise(body)
            if isinstance(node, ast.AnnAssign) and isinstance(following, ast.Expr)
            and isinstance(following.value, ast.Constant) and isinstance(following.value.value, str)}


def validators_of(annotation, metadata=()):
    """The one-argument BeforeValidator functions of a field (also inside Optional, lists and tables)."""
    found = [item.func for item in metadata if hasattr(item, "func")]
    for argument in get_args(annotation):
        found += validators_of(argument, get_args(argument)[1:] if get_origin(argument) is Annotated else ())
    return [function for function in found if len(inspect.signature(function).parameters) == 1]


def test_every_plausibility_bound_is_stated_in_the_field_docstring():
    """A key whose message gives a plausibility bound for 1e300 (or -1e300) says so where it is documented."""
    checked = 0
    for model in (schema.Domain, schema.TimeSettings, schema.Advection, schema.FaceBoundary, schema.HeadProfile,
                  schema.Seepage, schema.Erosion, schema.Soil, schema.Shear, schema.Consolidation):
        docstrings = field_docstrings(model)
        for key, field in model.model_fields.items():
            for function in validators_of(field.annotation, field.metadata):
                for value in (1e300, -1e300):
                    try:
                        function(value)
                    except ValueError as error:
                        if "plausibility bound" in str(error):
                            checked += 1
                            assert "plausibility" in docstrings[key] or "+-1e6 m" in docstrings[key], (model, key)
    assert checked >= 60


# ---------------------------------------------------------------- entries of lists and tables


@pytest.mark.parametrize(("index", "value", "fragment"), [
    (0, float("nan"), "must be a finite number"),
    (1, float("inf"), "must be a finite number"),
    (2, -float("inf"), "must be a finite number"),
    (1, True, "expected a number"),
    (0, "4.02", "expected a plain number, not a string; write 4.02 without quotes"),
    (2, "2.64 h", "takes no unit"),
    (0, 0.0, "must be positive"),
    (0, 1e300, "must be <= 1e+06: plausibility bound, Sterpi's fit is 4.02"),
    (1, -0.5, "must be >= 0"),
    (2, 1e300, "must be <= 10: plausibility bound"),
    (1, [0.5], "expected a number"),
])
def test_sterpi_entries_are_checked_by_index(index, value, fragment):
    data = shipped("erosion_sterpi_i055")
    data["erosion"]["sterpi"][index] = value
    message = error_of(data)
    assert f"erosion.sterpi[{index}] = {value!r}: {fragment}" in message, message


@pytest.mark.parametrize("value", [[4.02, 0.5], [4.02, 0.5, 2.64, 1.0], []])
def test_sterpi_needs_three_entries(value):
    message = error_of(changed("erosion_sterpi_i055", ("erosion", "sterpi"), value))
    assert f"erosion.sterpi = {value!r}: expected 3 entries, got {len(value)}" in message
    assert message.count("erosion.sterpi") == 1


def test_sterpi_keeps_its_values():
    case, _ = loads(case_path("erosion_sterpi_i055"))
    assert case.erosion.sterpi == (4.02, 0.5, 2.64)
    assert case.erosion.ultimate_parameters() == (0.2, 4.02, 0.5, 2.64)


@pytest.mark.parametrize(("name", "path", "value", "fragment"), [
    ("advection_gaussian", ("time", "output_times", 1), float("nan"), "must be a finite number"),
    ("advection_gaussian", ("time", "output_times", 1), True, "expected a number"),
    ("advection_gaussian", ("advection", "velocity", 0), "fast", "expected a number in m/s"),
    ("seepage_infiltration_2d_strip", ("domain", "upper", 1), float("inf"), "must be a finite number"),
    ("erosion_sterpi_i055", ("seepage", "initial_profile", "head", 1), float("nan"), "must be a finite number"),
    ("erosion_sterpi_i055", ("erosion", "inflow_concentration", "bottom"), 1.5, "must lie in [0, 1]"),
    ("seepage_infiltration_1d", ("seepage", "boundaries", "top", "flux"), True, "expected a number in m/s"),
])
def test_list_and_table_entries_are_checked_like_scalars(name, path, value, fragment):
    message = error_of(changed(name, path, value))
    assert f"{key_of(path)} = {value!r}: {fragment}" in message, message


# ---------------------------------------------------------------- derived: particles and memory


def test_too_many_particles_is_refused_with_the_count_and_the_memory():
    message = error_of(changed("seepage_infiltration_2d_strip", ("domain", "spacing"), 1e-4))
    assert "domain.spacing = 0.0001: the box [0.0, 0.0] - [0.2, 3.0] m needs 6.019e+07 particles" in message
    assert "3 ghost layers on every face included" in message
    limit = case_checks.default_particle_limit("seepage", 2, "explicit", 5)
    assert f"GB, above domain.max_particles = {limit} (its default: the particles of seepage in 2D that fit in 8 GB)" \
        in message and "raise domain.max_particles" in message
    # (2000 + 6) x (30000 + 6) particles, as sph.core.boundaries.box_with_ghosts makes them
    case = load_case(changed("seepage_infiltration_2d_strip", ("domain", "spacing"), 0.02))
    assert case_checks.estimated_particles(case.domain, "seepage") == (10 + 6) * (150 + 6)


def test_the_limit_can_be_raised():
    data = changed("seepage_infiltration_2d_strip", ("domain", "spacing"), 1e-4)
    data["domain"]["max_particles"] = 70_000_000
    assert load_case(data).particle_limit == 70_000_000


def test_a_huge_box_is_refused_before_its_lattice_is_built():
    """advection_top_hat on a 1e6 m box: 1e8 particles (it ran on one particle with a 1e300 m box)."""
    message = error_of(changed("advection_top_hat", ("domain", "upper"), [1.0e6]))
    assert "domain.spacing = 0.01: the box [0.0] - [1000000.0] m needs 1e+08 particles, about 44.2 GB" in message
    assert "ghost" not in message


def test_the_memory_estimate_counts_the_snapshots():
    two = case_checks.memory_per_particle("seepage", 2, "explicit", 2)
    many = case_checks.memory_per_particle("seepage", 2, "explicit", 102)
    assert two == case_checks.MEMORY_PER_PARTICLE[("seepage", 2, "explicit")]
    assert many - two == 100 * 8 * (case_checks.SNAPSHOT_FIELDS["seepage"] + 2) * case_checks.SNAPSHOT_COPIES
    assert case_checks.memory_per_particle("advection", 1) == case_checks.MEMORY_PER_PARTICLE[("advection", 2, "explicit")]
    assert case_checks.memory_per_particle("consolidation", 2, "implicit") > case_checks.memory_per_particle("consolidation", 2)


def test_the_default_particle_limit_keeps_every_physics_within_the_memory_budget():
    """The default of domain.max_particles: 8 GB of estimated memory, a third of a 24 GB machine."""
    assert case_checks.MEMORY_BUDGET <= 24e9 / 3
    for physics, dimension, integration in case_checks.MEMORY_PER_PARTICLE:
        limit = case_checks.default_particle_limit(physics, dimension, integration)
        assert limit * case_checks.memory_per_particle(physics, dimension, integration) <= case_checks.MEMORY_BUDGET
        assert limit >= 100_000, (physics, dimension, integration)
    data = shipped("consolidation_k4_mixture")
    data["domain"]["spacing"] = 0.0005  # 206 x 2006 particles: within the explicit default, not the implicit one
    case, _ = loads(data)
    assert case.particle_limit > 1_000_000
    data["time"]["integration"] = "implicit"
    message = error_of(data)
    assert "domain.spacing = 0.0005: the box [0.0, 0.0] - [0.1, 1.0] m needs 4.132e+05 particles" in message
    assert "(its default: the particles of consolidation in 2D that fit in 8 GB)" in message


# ---------------------------------------------------------------- derived: steps and times


def test_too_many_steps_is_refused_and_the_limit_can_be_raised():
    data = changed("consolidation_k6_mixture", ("time", "end_time"), 3330.0)
    data["time"]["output_times"] = [0.0, 3330.0]
    message = error_of(data)
    assert ("time.time_step = 1e-07: the run to time.end_time = 3330 s takes end_time / time_step = 3.33e+10 steps, "
            "above time.max_steps = 10000000000") in message
    data["time"]["max_steps"] = 40_000_000_000
    assert load_case(data).time.step_limit == 40_000_000_000


def test_a_tiny_time_step_is_refused_on_its_step_count():
    message = error_of(changed("advection_gaussian", ("time", "time_step"), 1e-300))
    assert "time.time_step = 1e-300: the run to time.end_time = 58.8235294 s takes end_time / time_step = " in message
    assert "above time.max_steps" in message


def test_the_implicit_mode_is_refused_on_its_fewest_steps():
    data = shipped("seepage_infiltration_1d")
    data["time"].update(integration="implicit", max_steps=1000)
    message = error_of(data)
    assert ("time.max_time_step: the implicit run takes at least end_time / max_time_step (its default, 100 "
            "time_step = 86.4 s) = 2000 steps, above time.max_steps = 1000") in message
    data["time"]["max_time_step"] = 864.0
    load_case(data)


def test_end_time_after_the_last_output_time_is_an_error():
    message = error_of(changed("advection_gaussian", ("time", "end_time"), 100.0))
    assert ("time.end_time = 100.0: the last of time.output_times is 58.8235294 s, where the run stops; set end_time "
            "to 58.8235294 s or add it to output_times") in message
    data = changed("advection_gaussian", ("time", "end_time"), "10 s")
    data["time"]["output_times"] = [0.0, 5.0]
    assert ("time.end_time = '10 s': the last of time.output_times is 5 s, where the run stops; set end_time to 5 s "
            "or add it to output_times") in error_of(data)


def test_defaulted_output_times_end_at_end_time():
    data = shipped("advection_gaussian")
    del data["time"]["output_times"]
    data["time"]["end_time"] = 10.0
    case, caught = loads(data)
    assert case.time.output_times == (0.0, 10.0) and not caught


def test_two_output_times_on_one_whole_step_are_an_error():
    """1.5 and 2.5 steps are a step apart, but both round (to even) to step 2."""
    data = shipped("advection_gaussian")
    data["time"].update(time_step=1.0, output_times=[0.0, 1.5, 2.5], end_time=2.5)
    message = error_of(data)
    assert "time.output_times[2] = 2.5: is stored at step 2, the step of time.output_times[1]" in message


def test_output_times_off_the_steps_give_one_warning_line():
    _, caught = loads(case_path("simple_shear_s00_e00"))
    assert len(caught) == 1
    text = str(caught[0].message)
    assert "\n" not in text
    assert text.startswith("time.output_times: 34 of 51 times are not whole numbers of time.time_step = 3e-05 s")
    assert "by up to 1e-05 s" in text
    assert "time.output_times[1] = 0.004 s is stored at 0.00399 s (133 steps of 3e-05 s)" in text
    assert issubclass(CaseWarning, UserWarning) and "CaseWarning" in schema.__all__


def test_whole_step_output_times_give_no_warning():
    for name in ("seepage_infiltration_1d", "consolidation_k6_mixture", "erosion_sterpi_i055", "erosion_column_1d"):
        _, caught = loads(case_path(name))
        assert not caught, name


def test_the_adaptive_implicit_mode_hits_the_output_times_and_gives_no_warning():
    data = shipped("seepage_infiltration_1d")
    data["time"].update(integration="implicit", output_times=[0.0, 1000.0, 172800.0])
    case, caught = loads(data)
    assert case.adaptive_steps and not caught
    assert np.array_equal(case.snapshot_times(), [0.0, 1000.0, 172800.0])


def test_consolidation_in_the_implicit_mode_takes_whole_steps_and_warns():
    data = shipped("oedometer_drucker_prager_1d")
    data["time"]["output_times"] = [0.0, 0.5001, 1.5]
    case, caught = loads(data)
    assert not case.adaptive_steps and len(caught) == 1
    assert "time.output_times[1] = 0.5001 s is stored at 0.5 s (2000 steps of 0.00025 s)" in str(caught[0].message)


def test_snapshot_steps_and_times_are_the_runners_rule():
    case, _ = loads(case_path("simple_shear_s00_e00"))
    steps = case.snapshot_steps()
    assert steps.dtype == np.int64
    assert np.array_equal(steps, np.rint(np.asarray(case.time.output_times) / 3e-5).astype(np.int64))
    assert steps[1] == 133 and steps[-1] == round(0.2 / 3e-5)
    assert np.array_equal(case.snapshot_times(), steps * 3e-5)
    assert case.output_time_note() == str(loads(case_path("simple_shear_s00_e00"))[1][0].message)


# ---------------------------------------------------------------- derived: the box, widths, rates


def test_a_spacing_below_the_float64_resolution_of_the_coordinates_is_refused():
    data = shipped("advection_top_hat")
    data["domain"].update(lower=[999999.0], upper=[1.0e6], spacing=1e-4)
    data["advection"]["centre"] = [999999.5]
    message = error_of(data)
    assert ("domain.spacing = 0.0001: must be at least 1e-09 of the largest coordinate magnitude, 1000000 m, i.e. "
            "0.001 m") in message


def test_a_box_narrower_than_the_ghost_layers_is_refused():
    data = shipped("seepage_infiltration_1d")
    data["domain"].update(smoothing_ratio=2.0, skin_ratio=1.0, spacing=0.75)
    message = error_of(data)
    assert ("domain.spacing = 0.75: the box is 4 particles across on its narrowest axis, fewer than the 6 ghost "
            "layers of seepage") in message


def test_the_spacing_rule_of_the_loader_is_that_of_the_ghost_lattice():
    """A box 4 spacings and 1.25e-7 m long: within a millionth of a spacing, but not what box_with_ghosts takes."""
    data = shipped("seepage_infiltration_1d")
    data["domain"].update(upper=[1.0 + 1.25e-7], spacing=0.25)
    data["seepage"]["boundaries"] = {"bottom": {"type": "head", "head": 0.0}}
    assert "domain.spacing = 0.25: must divide the box evenly" in error_of(data)
    with pytest.raises(ValueError, match="evenly"):
        box_with_ghosts([0.0], [1.0 + 1.25e-7], 0.25, 0.325, 0.0325, {})
    data["domain"]["upper"] = [1.0 + 1e-9]
    load_case(data)
    box_with_ghosts([0.0], [1.0 + 1e-9], 0.25, 0.325, 0.0325, {})


def test_an_advection_profile_must_fit_the_box_and_the_lattice():
    message = error_of(changed("advection_gaussian", ("advection", "width"), 2.0e3))
    assert "advection.width = 2000.0: must be at most 1000 box diagonals, 1500 m" in message
    message = error_of(changed("advection_top_hat", ("advection", "width"), 0.004))
    assert "advection.width = 0.004: must be at least half a spacing, 0.005 m" in message


def test_a_simple_shear_step_must_strain_less_than_the_yield_strain():
    message = error_of(changed("simple_shear_s00_e00", ("shear", "shear_rate"), 1.0e3))
    assert "shear.shear_rate = 1000.0: shears 0.03 per step of time.time_step = 3e-05 s, above 0.001" in message


def test_a_pore_fluid_too_soft_for_the_suction_is_refused():
    message = error_of(changed("seepage_infiltration_1d", ("seepage", "fluid_bulk_modulus"), 1.0e4))
    assert ("seepage.fluid_bulk_modulus = 10000.0: with the lowest initial or boundary head, -3 m, the pore water's "
            "content 1 + gamma_f h / K_f") in message
    assert math.isfinite(load_case(changed("seepage_infiltration_1d", ("seepage", "fluid_bulk_modulus"), 1e5))
                         .seepage.fluid_bulk_modulus)


def test_the_derived_checks_also_guard_a_case_built_directly():
    case, _ = loads(case_path("advection_gaussian"))
    with pytest.raises(ValueError, match="where the run stops"):
        schema.Case(case=case.case, domain=case.domain, time=case.time.model_copy(update={"end_time": 100.0}),
                    advection=case.advection)


@pytest.mark.parametrize(("name", "shape_a", "suction"), [("seepage_infiltration_1d", 1.0e4, 3.0),
                                                          ("erosion_column_1d", 1.0e4, 6.0)])
def test_a_conductivity_that_underflows_at_the_initial_suction_is_refused(name, shape_a, suction):
    """Gardner's k = k_sat exp(-g_a s) is 0 in float64 beyond g_a s = 745; the run then failed in Eq. 84's step
    with "porosity, conductivity and fluid_bulk_modulus must be positive"."""
    message = error_of(changed(name, ("seepage", "shape_a"), shape_a))
    assert (f"seepage.shape_a = {shape_a!r}: at the largest suction of the initial state and the boundaries, "
            f"s = {suction:g} m, the conductivity k_sat exp(-g_a s) is 0 k_sat") in message
    load_case(changed(name, ("seepage", "shape_a"), 100.0))


def test_a_load_that_closes_the_pores_elastically_is_refused():
    """coupled_infiltration_1d under 1e10 Pa: the run failed with "porosity, conductivity and fluid_bulk_modulus
    must be positive" (no key named)."""
    message = error_of(changed("coupled_infiltration_1d", ("consolidation", "load"), 1.0e10))
    assert "consolidation.load = 10000000000.0: compresses the skeleton elastically by load / M = 3.37" in message
    assert "at least the porosity 0.36: the pores would close" in message
    loads(changed("coupled_infiltration_1d", ("consolidation", "load"), 1.0e8))
