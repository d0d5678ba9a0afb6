"""The kind of quantity of every case-file key (length, density, 1/length, ...) against its conversion.

``EXPECTED`` below is written out independently of sph.io.case: a key whose kind changes there, or a new key,
fails ``test_every_key_has_its_expected_kind`` until the table is updated. The other tests take every key of
every section through load_case: its value written in each unit of its kind converts to the same SI number,
and a value with a unit of any other kind is rejected with a message naming the key and the value.
"""

import ast
import copy
import inspect
from collections.abc import Mapping

import pytest

from sph.io import case as schema
from sph.io.case import CaseError, load_case
from sph.io.quantities import unit_kinds
from sph.io.units import KINDS, SI_UNITS, UNITS, convert

#: Section model -> key -> kind of quantity (for a list or a table, of its entries). "dimensionless" only for
#: ratios, fractions, exponents and coefficients that are pure numbers.
EXPECTED = {
    schema.Domain: {"lower": "length", "upper": "length", "spacing": "length", "smoothing_ratio": "dimensionless",
                    "jitter": "dimensionless", "skin_ratio": "dimensionless"},
    schema.TimeSettings: {"time_step": "time", "end_time": "time", "output_times": "time", "max_time_step": "time",
                          "picard_tolerance": "length"},  # a pressure head
    schema.Advection: {"velocity": "velocity", "centre": "length", "width": "length", "amplitude": "dimensionless"},
    schema.FaceBoundary: {"head": "length", "flux": "velocity"},
    schema.HeadProfile: {"elevation": "length", "head": "length"},
    schema.GroundSurface: {"x": "length", "z": "length"},
    schema.Seepage: {"porosity": "dimensionless", "fluid_bulk_modulus": "pressure", "fluid_density": "density",
                     "gravity": "acceleration", "saturated_conductivity": "velocity",
                     "residual_saturation": "dimensionless", "saturated_saturation": "dimensionless",
                     "shape_a": "1/length", "shape_n": "dimensionless", "mualem_exponent": "dimensionless",
                     "initial_water_table": "length"},
    schema.Erosion: {"initial_fines": "dimensionless", "initial_concentration": "dimensionless",
                     "solid_density": "density", "erosion_coefficient": "1/length",
                     "ultimate_fines_content": "dimensionless", "cividini_limit": "dimensionless",
                     "cividini_reference_flux": "velocity", "cividini_slope": "dimensionless",
                     "critical_gradient": "dimensionless", "saturation_threshold": "dimensionless",
                     "deposition_coefficient": {"none": "1/length", "law1": "1/length", "law2": "1/length",
                                                "law3": "time/area"},
                     "permeability_exponent": "dimensionless", "clogging_coefficient": "1/density",
                     "residual_permeability": "dimensionless", "inflow_concentration": "dimensionless"},
    schema.Soil: {"young_modulus": "pressure", "poisson_ratio": "dimensionless", "density": "density",
                  "peak_friction_angle": "angle", "residual_friction_angle": "angle", "peak_cohesion": "pressure",
                  "residual_cohesion": "pressure", "suction_friction_angle": "angle", "suction_cohesion": "pressure",
                  "suction_cohesion_rate": "dimensionless", "softening_rate": "dimensionless",
                  "dilatancy_decay": "dimensionless", "initial_dilatancy_angle": "angle",
                  "initial_fines": "dimensionless", "ultimate_fines": "dimensionless",
                  "atmospheric_pressure": "pressure", "friction_cap": "angle"},
    schema.Shear: {"shear_rate": "1/time", "ring_width": "length", "initial_stress": "pressure",
                   "suction": "pressure", "erosion_degree": "dimensionless", "artificial_viscosity": "dimensionless"},
    schema.Consolidation: {"young_modulus": "pressure", "poisson_ratio": "dimensionless", "solid_density": "density",
                           "load": "pressure", "ramp_duration": "time", "undrained_duration": "time",
                           "damping": "dimensionless", "damping_duration": "time",
                           "artificial_viscosity": "dimensionless", "artificial_viscosity_beta": "dimensionless",
                           "artificial_stress": "dimensionless", "artificial_stress_exponent": "dimensionless",
                           "initial_stress": "pressure"},
}

#: Keys that hold no quantity: names, choices, integers, flags, sub-tables, and Sterpi's [a, b, c] (plain
#: numbers of f_c_inf = f_c0 exp(-t^b i^c / a) with t in hours, so that a is in h^b).
NOT_QUANTITIES = {
    schema.CaseInfo: {"name", "physics", "description"},
    schema.Domain: {"dimension", "seed", "max_particles", "ground_surface"},
    schema.TimeSettings: {"progress", "integration", "linear_solver", "max_steps"},
    schema.Advection: {"profile", "regularisation_interval", "scheme"},
    schema.FaceBoundary: {"type"},
    schema.HeadProfile: set(),
    schema.GroundSurface: set(),
    schema.Seepage: {"retention", "conductivity", "initial_profile", "boundaries"},
    schema.Erosion: {"erosion_law", "ultimate_fines", "sterpi", "deposition_law", "permeability", "mixture_balance",
                     "scheme", "regularisation_interval", "flow"},
    schema.Soil: set(),
    schema.Shear: set(),
    schema.Consolidation: {"momentum", "stress_regularisation_interval", "self_weight", "inertial_seepage",
                           "initial_state", "boundaries", "drained_boundaries", "damping_form",
                           "stress_divergence"},
}

#: Valid cases in which every quantity key is given, with a value away from zero where it may be.
BASES = {
    "advection": {
        "case": {"name": "units", "physics": "advection"},
        "domain": {"dimension": 1, "lower": [0.1], "upper": [1.1], "spacing": 0.01, "smoothing_ratio": 1.3,
                   "jitter": 0.1, "skin_ratio": 0.2},
        "time": {"time_step": 0.001, "end_time": 2.0, "output_times": [0.5, 2.0], "max_time_step": 0.01,
                 "picard_tolerance": 1.0e-8},
        "advection": {"velocity": [0.0085], "profile": "gaussian", "centre": [0.3], "width": 0.03, "amplitude": 0.5},
    },
    "erosion": {
        "case": {"name": "units", "physics": "erosion"},
        "domain": {"dimension": 1, "lower": [0.0], "upper": [1.0], "spacing": 0.05},
        "time": {"time_step": 0.01, "end_time": 10.0},
        "seepage": {"porosity": 0.4, "fluid_bulk_modulus": 2.0e9, "fluid_density": 1000.0, "gravity": 9.81,
                    "retention": "van_genuchten", "conductivity": "mualem", "saturated_conductivity": 1.0e-5,
                    "residual_saturation": 0.1, "saturated_saturation": 0.95, "shape_a": 2.0, "shape_n": 1.8,
                    "mualem_exponent": 0.5, "initial_water_table": 0.5,
                    "boundaries": {"bottom": {"type": "head", "head": 0.2}, "top": {"type": "flux", "flux": 1.0e-6}}},
        "erosion": {"initial_fines": 0.2, "initial_concentration": 0.05, "solid_density": 2650.0,
                    "erosion_coefficient": 0.4, "ultimate_fines": "cividini_gioda", "ultimate_fines_content": 0.05,
                    "cividini_limit": 0.1, "cividini_reference_flux": 1.0e-4, "cividini_slope": 0.05,
                    "critical_gradient": 0.1, "saturation_threshold": 0.5, "deposition_law": "law1",
                    "deposition_coefficient": 0.2, "permeability": "modified_kozeny_carman",
                    "permeability_exponent": 3.0, "clogging_coefficient": 0.012, "residual_permeability": 0.1,
                    "inflow_concentration": {"top": 0.05}},
    },
    "simple_shear": {
        "case": {"name": "units", "physics": "simple_shear"},
        "domain": {"dimension": 2, "lower": [0.0, 0.0], "upper": [0.1, 0.1], "spacing": 0.005},
        "time": {"time_step": 3.0e-5, "end_time": 0.2},
        "soil": {"young_modulus": 2.0e6, "poisson_ratio": 0.3, "density": 1900.0, "peak_friction_angle": 35.0,
                 "residual_friction_angle": 25.0, "peak_cohesion": 1000.0, "residual_cohesion": 100.0,
                 "suction_friction_angle": 10.0, "suction_cohesion": 500.0, "suction_cohesion_rate": 10.0,
                 "softening_rate": 2.0, "dilatancy_decay": 25.0, "initial_dilatancy_angle": 5.0,
                 "initial_fines": 0.1, "ultimate_fines": 0.05, "atmospheric_pressure": 101.0e3, "friction_cap": 80.0},
        "shear": {"shear_rate": 5.0, "ring_width": 0.015, "initial_stress": -5000.0, "suction": 1.0e4,
                  "erosion_degree": 0.25, "artificial_viscosity": 0.1},
    },
    "consolidation": {
        "case": {"name": "units", "physics": "consolidation"},
        "domain": {"dimension": 1, "lower": [0.0], "upper": [1.0], "spacing": 0.05},
        "time": {"time_step": 1.0e-4, "end_time": 1.0},
        "seepage": {"porosity": 0.4, "retention": "gardner", "conductivity": "gardner",
                    "saturated_conductivity": 1.0e-4, "residual_saturation": 0.0, "shape_a": 1.0,
                    "initial_profile": {"elevation": [0.1, 1.0], "head": [0.5, -0.4]},
                    "boundaries": {"top": {"type": "head", "head": 0.0}}},
        "consolidation": {"young_modulus": 1.0e7, "poisson_ratio": 0.3, "solid_density": 2650.0, "load": 1.0e4,
                          "ramp_duration": 0.1, "undrained_duration": 0.2, "damping": 0.02, "damping_duration": 0.5,
                          "artificial_viscosity": 0.1, "artificial_viscosity_beta": 0.05, "artificial_stress": 0.3,
                          "artificial_stress_exponent": 2.55, "initial_stress": -1000.0,
                          "boundaries": {"bottom": "fixed", "top": "traction"},
                          "drained_boundaries": {"top": {"type": "head", "head": 0.0}}},
    },
}
#: A 2D body under a ground surface: the consolidation base with a free top.
BASES["slope"] = copy.deepcopy(BASES["consolidation"])
BASES["slope"]["domain"] = {"dimension": 2, "lower": [0.0, 0.0], "upper": [2.0, 1.0], "spacing": 0.05,
                            "ground_surface": {"x": [0.0, 0.5, 1.5, 2.0], "z": [1.0, 1.0, 0.5, 0.5]}}
BASES["slope"]["consolidation"].update(load=0.0, boundaries={"bottom": "fixed", "top": "free"})
BASES["slope"]["seepage"]["boundaries"] = {}

#: Where each section model's keys are found: (base, path of the table in it). FaceBoundary: per key.
WHERE = {
    schema.Domain: ("advection", ("domain",)),
    schema.TimeSettings: ("advection", ("time",)),
    schema.Advection: ("advection", ("advection",)),
    schema.Seepage: ("erosion", ("seepage",)),
    schema.HeadProfile: ("consolidation", ("seepage", "initial_profile")),
    schema.GroundSurface: ("slope", ("domain", "ground_surface")),
    schema.Erosion: ("erosion", ("erosion",)),
    schema.Soil: ("simple_shear", ("soil",)),
    schema.Shear: ("simple_shear", ("shear",)),
    schema.Consolidation: ("consolidation", ("consolidation",)),
    (schema.FaceBoundary, "head"): ("erosion", ("seepage", "boundaries", "bottom")),
    (schema.FaceBoundary, "flux"): ("erosion", ("seepage", "boundaries", "top")),
}

#: Independent values of each kind's units (the factors of sph.io.units checked against known values).
SAMPLES = [
    ("2 mm", "length", 0.002), ("3 h", "time", 10800.0), ("0.1 m/day", "velocity", 0.1 / 86400.0),
    ("9.81 m/s^2", "acceleration", 9.81), ("2 GPa", "pressure", 2.0e9), ("10 kPa", "pressure", 1.0e4),
    ("1.9 g/cm^3", "density", 1900.0), ("2.65 t/m^3", "density", 2650.0), ("12 cm^3/g", "1/density", 0.012),
    ("0.5 1/cm", "1/length", 50.0), ("2 1/mm", "1/length", 2000.0), ("3 1/h", "1/time", 3.0 / 3600.0),
    ("1 1/day", "1/time", 1.0 / 86400.0), ("0.2 s/m^2", "time/area", 0.2), ("30 deg", "angle", 30.0),
    ("1 rad", "angle", 57.29577951308232),
]

QUANTITY_KEYS = [(model, key) for model, keys in EXPECTED.items() for key in keys]


def key_id(item):
    model, key = item
    return f"{model.__name__}.{key}"


def kind_of(model, key, base):
    """The expected kind of ``key`` in the base case (resolving a kind that depends on another key)."""
    kind = EXPECTED[model][key]
    if isinstance(kind, Mapping):  # the deposition coefficient: by deposition_law
        kind = kind[BASES[base]["erosion"]["deposition_law"]]
    return kind


def located(model, key):
    """(base name, path of the value in the case dictionary); the first entry of a list or a table."""
    base, path = WHERE.get((model, key)) or WHERE[model]
    table = BASES[base]
    for part in path:
        table = table[part]
    value = table[key]
    index = 0 if isinstance(value, list) else (next(iter(value)) if isinstance(value, dict) else None)
    return base, path + (key,) + (() if index is None else (index,))


def read(tree, path):
    """Value at ``path`` in a case dictionary or a loaded Case (attributes, keys and indices)."""
    for part in path:
        tree = tree[part] if isinstance(tree, (Mapping, list, tuple)) else getattr(tree, part)
    return tree


def changed(base, path, value):
    """A copy of the base case with the value at ``path`` replaced."""
    data = copy.deepcopy(BASES[base])
    read(data, path[:-1])[path[-1]] = value
    return data


def dotted(path):
    """'erosion.inflow_concentration.top', 'domain.lower[0]': the key as the error messages write it."""
    text = ""
    for part in path:
        text += f"[{part}]" if isinstance(part, int) else ("." if text else "") + str(part)
    return text


def field_docstrings(model):
    """key -> the docstring written under it in the source of the section model."""
    body = ast.parse(inspect.getsource(model)).body[0].body
    return {node.target.id: following.value.value for node, following in zip(body, body[1:])
            if isinstance(node, ast.AnnAssign) and isinstance(following, ast.Expr)
            and isinstance(following.value, ast.Constant) and isinstance(following.value.value, str)}


# ---------------------------------------------------------------- the declarations


@pytest.mark.parametrize("model", list(EXPECTED), ids=lambda model: model.__name__)
def test_every_key_has_its_expected_kind(model):
    assert set(model.model_fields) == set(EXPECTED[model]) | NOT_QUANTITIES[model], "a key not in the tables"
    assert unit_kinds(model) == EXPECTED[model]


def test_every_section_is_covered():
    sections = {schema.CaseInfo, schema.Domain, schema.TimeSettings, schema.FaceBoundary, schema.HeadProfile,
                schema.GroundSurface, *schema._PHYSICS_SECTIONS.values()}
    assert sections == set(NOT_QUANTITIES) and set(EXPECTED) <= sections
    assert unit_kinds(schema.CaseInfo) == {}


@pytest.mark.parametrize("model", list(EXPECTED), ids=lambda model: model.__name__)
def test_docstrings_give_the_unit_of_the_declared_kind(model):
    """The unit written in each key's docstring, e.g. "(kg/m^3)", is that of its kind; "(-)" if dimensionless."""
    docstrings = field_docstrings(model)
    wrong = []
    for key, kinds in EXPECTED[model].items():
        for kind in (set(kinds.values()) if isinstance(kinds, Mapping) else {kinds}):
            unit = SI_UNITS[kind]
            marks = ("(-)",) if kind == "dimensionless" else (f"({unit}", f" {unit})", f" {unit},", f"; {unit}")
            if not any(mark in docstrings.get(key, "") for mark in marks):
                wrong.append(f"{key} ({kind}): {docstrings.get(key)!r}")
    assert not wrong, wrong


@pytest.mark.parametrize(("text", "kind", "expected"), SAMPLES)
def test_units_of_each_kind_convert(text, kind, expected):
    assert convert(text, kind) == pytest.approx(expected, rel=1e-12)


def test_every_kind_has_samples_and_a_stored_unit():
    assert {kind for _, kind, _ in SAMPLES} == set(KINDS) - {"dimensionless"}
    for kind, units in UNITS.items():
        assert kind == "dimensionless" or units[SI_UNITS[kind]] == 1.0


# ---------------------------------------------------------------- every key through load_case


def test_bases_load():
    for name, data in BASES.items():
        load_case(data)


@pytest.mark.parametrize("item", QUANTITY_KEYS, ids=key_id)
def test_key_converts_each_unit_of_its_kind(item):
    model, key = item
    base, path = located(model, key)
    number = read(BASES[base], path)
    assert read(load_case(BASES[base]), path) == number  # a plain number is taken as SI
    kind = kind_of(model, key, base)
    for unit, factor in UNITS[kind].items():
        text = f"{number / factor!r} {unit}"
        assert read(load_case(changed(base, path, text)), path) == pytest.approx(number, rel=1e-12), text


@pytest.mark.parametrize("item", QUANTITY_KEYS, ids=key_id)
def test_key_rejects_units_of_other_kinds(item):
    model, key = item
    base, path = located(model, key)
    kind = kind_of(model, key, base)
    for other, units in UNITS.items():
        if other == kind or not units:
            continue
        unit = list(units)[-1]
        with pytest.raises(CaseError) as caught:
            load_case(changed(base, path, f"1 {unit}"))
        message = str(caught.value)
        assert f"{dotted(path)} = '1 {unit}': " in message, message
        reason = "takes no unit" if kind == "dimensionless" else f"unknown {kind} unit {unit!r}"
        assert reason in message, message


def test_deposition_coefficient_of_law3_is_in_seconds_per_square_metre():
    data = copy.deepcopy(BASES["erosion"])
    data["erosion"].update(deposition_law="law3", deposition_coefficient="0.3 s/m^2")
    assert load_case(data).erosion.deposition_coefficient == pytest.approx(0.3)
    data["erosion"]["deposition_coefficient"] = "0.3 1/m"
    message = str(pytest.raises(CaseError, load_case, data).value)
    assert ("erosion.deposition_coefficient = '0.3 1/m': with deposition_law = 'law3', unknown time/area unit"
            in message)
    data["erosion"]["deposition_coefficient"] = "-0.3 s/m^2"
    message = str(pytest.raises(CaseError, load_case, data).value)
    assert ("erosion.deposition_coefficient = '-0.3 s/m^2': with deposition_law = 'law3', must be >= 0 (s/m^2)"
            in message)


def test_bounds_are_checked_in_the_stored_unit():
    data = copy.deepcopy(BASES["simple_shear"])
    data["soil"]["peak_friction_angle"] = "2 rad"  # 114.6 degrees
    message = str(pytest.raises(CaseError, load_case, data).value)
    assert "soil.peak_friction_angle = '2 rad': must lie in (0, 90) (deg)" in message
    data = copy.deepcopy(BASES["erosion"])
    data["seepage"]["fluid_density"] = "-1 g/cm^3"
    message = str(pytest.raises(CaseError, load_case, data).value)
    assert "seepage.fluid_density = '-1 g/cm^3': must be >= 1 (kg/m^3): plausibility bound, below air" in message
