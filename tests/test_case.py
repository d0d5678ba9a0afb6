"""Tests of case files: units, validation messages, defaults, hashing."""

import copy

import pytest

from sph.io.case import PHYSICS, Case, CaseError, available_cases, case_path, load_case
from sph.io.units import to_si


def minimal_case():
    """A small valid advection case as a dictionary, with units in places."""
    return {
        "case": {"name": "tiny", "physics": "advection"},
        "domain": {"dimension": 1, "lower": [0.0], "upper": ["1 m"], "spacing": "1 cm"},
        "time": {"time_step": 0.001, "end_time": "1 min"},
        "advection": {"velocity": ["0.36 m/h"], "profile": "gaussian", "centre": [0.3], "width": 0.03},
    }


def error_of(data):
    """The CaseError message load_case raises for ``data``."""
    with pytest.raises(CaseError) as caught:
        load_case(data)
    return str(caught.value)


def with_change(section, key, value):
    """minimal_case() with one entry replaced."""
    data = minimal_case()
    data[section][key] = value
    return data


# ---------------------------------------------------------------- units


@pytest.mark.parametrize(
    ("value", "kind", "expected"),
    [
        ("0.1 m/day", "velocity", 0.1 / 86400.0),
        ("0.36 m/h", "velocity", 1.0e-4),
        ("2 cm/s", "velocity", 0.02),
        ("2 day", "time", 172800.0),
        ("50 h", "time", 180000.0),
        ("1.5 min", "time", 90.0),
        ("10 kPa", "pressure", 1.0e4),
        ("2e9 Pa", "pressure", 2.0e9),
        ("1 MPa", "pressure", 1.0e6),
        ("1 cm", "length", 0.01),
        ("3mm", "length", 0.003),
        (0.25, "length", 0.25),
        (3, "time", 3.0),
        (0.5, "dimensionless", 0.5),
    ],
)
def test_to_si_converts(value, kind, expected):
    assert to_si(value, kind, "key") == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize(
    ("value", "kind", "fragment"),
    [
        ("1 parsec", "length", "domain.spacing = '1 parsec': unknown length unit 'parsec' (use m, cm, mm)"),
        ("1 m/s", "length", "'m/s' is a velocity unit"),
        ("0.01", "length", "needs a unit"),
        ("abc", "time", "expected a number"),
        (True, "time", "expected a number"),
        (float("nan"), "length", "finite"),
        ("1 m", "dimensionless", "takes no unit"),
    ],
)
def test_to_si_rejects(value, kind, fragment):
    with pytest.raises(CaseError) as caught:
        to_si(value, kind, "domain.spacing")
    assert fragment in str(caught.value)
    assert str(caught.value).startswith("domain.spacing = ")


# ---------------------------------------------------------------- shipped cases


def test_shipped_cases_load():
    names = available_cases()
    assert {"advection_gaussian", "advection_top_hat"} <= set(names)
    for name in names:
        case = load_case(case_path(name))
        assert case.case.name == name
        assert case.case.physics in PHYSICS


def test_gaussian_case_values():
    case = load_case(case_path("advection_gaussian"))
    assert case.domain.lower == (0.0,) and case.domain.upper == (1.5,)
    assert case.domain.spacing == 0.01
    assert case.time.time_step == 0.0005
    assert case.time.end_time * 0.0085 == pytest.approx(0.5, rel=1e-6)
    assert case.time.output_times == (0.0, 29.41176, 58.8235294)
    assert case.advection.profile == "gaussian"
    assert case.advection.centre == (0.3,)
    assert case.advection.width > 0.0
    assert case.advection.regularisation_interval == 0
    assert case.smoothing_length == pytest.approx(1.3 * 0.01)
    assert case.physics_settings is case.advection


def test_top_hat_case_values():
    case = load_case(case_path("advection_top_hat"))
    assert case.advection.profile == "top_hat"
    assert case.advection.width == 0.1
    assert case.advection.regularisation_interval == 160


def test_case_path_unknown_lists_available():
    with pytest.raises(CaseError) as caught:
        case_path("no_such_case")
    assert "no_such_case" in str(caught.value)
    assert "advection_gaussian" in str(caught.value)


def test_missing_file_names_path(tmp_path):
    path = tmp_path / "absent.toml"
    with pytest.raises(CaseError) as caught:
        load_case(path)
    assert str(path) in str(caught.value)


def test_invalid_toml_names_path(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("[case\nname = 1\n", encoding="utf-8")
    with pytest.raises(CaseError) as caught:
        load_case(str(path))
    assert str(path) in str(caught.value) and "TOML" in str(caught.value)


# ---------------------------------------------------------------- dictionaries, units, defaults


def test_dict_input_converts_units_and_fills_defaults():
    case = load_case(minimal_case())
    assert isinstance(case, Case)
    assert case.domain.upper == (1.0,)
    assert case.domain.spacing == pytest.approx(0.01)
    assert case.time.end_time == 60.0
    assert case.advection.velocity == pytest.approx((1.0e-4,))
    assert case.time.output_times == (0.0, 60.0)
    assert isinstance(case.time.output_times, tuple)
    assert case.domain.smoothing_ratio == 1.3
    assert case.domain.jitter == 0.0 and case.domain.seed == 0 and case.domain.skin_ratio == 0.1
    assert case.advection.amplitude == 1.0 and case.advection.regularisation_interval == 0
    assert case.case.description == ""
    assert case.time.progress is True


def test_output_times_accept_units():
    data = with_change("time", "output_times", [0, "30 s", "1 min"])
    assert load_case(data).time.output_times == (0.0, 30.0, 60.0)


def test_case_is_frozen():
    case = load_case(minimal_case())
    with pytest.raises(Exception):
        case.domain.spacing = 1.0


def test_to_dict_round_trips():
    case = load_case(minimal_case())
    plain = case.to_dict()
    assert plain["domain"]["spacing"] == pytest.approx(0.01)
    assert plain["time"]["output_times"] == [0.0, 60.0]
    assert load_case(plain) == case


def test_input_dict_not_modified():
    data = minimal_case()
    before = copy.deepcopy(data)
    load_case(data)
    assert data == before


def test_hash_stable_and_sensitive():
    first = load_case(minimal_case()).parameter_hash()
    assert first == load_case(minimal_case()).parameter_hash()
    assert len(first) == 64 and int(first, 16) >= 0
    assert load_case(case_path("advection_gaussian")).parameter_hash() == load_case(
        case_path("advection_gaussian")
    ).parameter_hash()
    changed = load_case(with_change("advection", "width", 0.04)).parameter_hash()
    assert changed != first
    # The same value written with a different unit gives the same case.
    same = load_case(with_change("domain", "spacing", 0.01)).parameter_hash()
    assert same == first


# ---------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("data", "fragments"),
    [
        (with_change("advection", "profil", "gaussian"), ["advection.profil: unknown key", "allowed: velocity, profile"]),
        (with_change("time", "time_step", -1.0), ["time.time_step = -1.0: must be positive (s)"]),
        (with_change("time", "time_step", "-2 s"), ["time.time_step = '-2 s': must be positive (s)"]),
        (with_change("domain", "jitter", 0.6), ["domain.jitter = 0.6: must lie in [0, 0.5)"]),
        (with_change("domain", "dimension", "two"), ["domain.dimension = 'two': expected an integer"]),
        (with_change("domain", "dimension", 4), ["domain.dimension = 4: must be 1, 2 or 3"]),
        (with_change("domain", "spacing", "1 parsec"), ["domain.spacing = '1 parsec': unknown length unit 'parsec'"]),
        (with_change("domain", "spacing", 0.5), ["domain.spacing = 0.5: too large", "0.25 m"]),
        (with_change("domain", "smoothing_ratio", 3.0), ["domain.smoothing_ratio = 3.0: must lie in [1, 2]"]),
        (with_change("domain", "seed", -1), ["domain.seed = -1: must be >= 0"]),
        (with_change("domain", "lower", [0.0, 0.0]), ["domain.lower = [0.0, 0.0]: expected 1 entry", "got 2"]),
        (with_change("domain", "upper", 1.0), ["domain.upper = 1.0: expected a list"]),
        (with_change("domain", "upper", [-1.0]), ["domain.upper[0] = -1.0: must exceed domain.lower[0]"]),
        (with_change("advection", "velocity", [0.1, 0.2]), ["advection.velocity = [0.1, 0.2]: expected 1 entry"]),
        (with_change("advection", "centre", [2.0]), ["advection.centre[0] = 2.0: must lie inside the domain"]),
        (with_change("advection", "profile", "square"), ["advection.profile = 'square': unknown profile"]),
        (with_change("advection", "width", 0), ["advection.width = 0: must be positive (m)"]),
        (with_change("advection", "regularisation_interval", 1.5), ["advection.regularisation_interval = 1.5: expected an integer"]),
        (with_change("case", "physics", "magnetism"), ["case.physics = 'magnetism': unknown physics 'magnetism' (use advection, seepage, erosion, simple_shear, consolidation)"]),
        (with_change("case", "name", "has space"), ["case.name = 'has space'"]),
        (with_change("time", "progress", "yes"), ["time.progress = 'yes': expected true or false"]),
        (with_change("time", "output_times", [0.0, 120.0]), ["time.output_times[1] = 120.0: must lie in [0, time.end_time = 60 s]"]),
        (with_change("time", "output_times", [10.0, 5.0]), ["time.output_times[1] = 5.0: must be later than"]),
        (with_change("time", "output_times", [0.0, 0.0005]), ["time.output_times[1] = 0.0005: must be at least one time step"]),
        (with_change("time", "end_time", 0.0005), ["time.end_time = 0.0005: must exceed time.time_step"]),
        (with_change("time", "output_times", []), ["time.output_times = []: must list at least one time"]),
        (with_change("domain", "velocity", 1.0), ["domain.velocity: unknown key"]),
    ],
)
def test_bad_values_name_key_and_value(data, fragments):
    message = error_of(data)
    for fragment in fragments:
        assert fragment in message
    assert "Traceback" not in message
    assert "pydantic" not in message and "errors.pydantic.dev" not in message


def test_missing_required_value():
    data = minimal_case()
    del data["domain"]["spacing"]
    assert "domain.spacing: missing required value" in error_of(data)


def test_missing_and_unknown_sections():
    data = minimal_case()
    del data["advection"]
    data["advektion"] = {}
    message = error_of(data)
    assert "advection: missing required section" in message
    assert "advektion: unknown section" in message


def test_section_not_a_table():
    data = minimal_case()
    data["domain"] = 5
    assert "domain = 5: expected a table" in error_of(data)


def test_every_problem_reported_at_once():
    data = with_change("time", "time_step", -1.0)
    data["domain"]["jitter"] = 0.6
    data["advection"]["profil"] = 1
    data["advection"]["width"] = "2 parsec"
    message = error_of(data)
    assert "4 problems" in message
    for key in ("time.time_step", "domain.jitter", "advection.profil", "advection.width"):
        assert key in message


def test_cross_checks_reported_with_field_errors_elsewhere():
    data = with_change("time", "time_step", -1.0)
    data["advection"]["velocity"] = [1.0, 2.0]
    message = error_of(data)
    assert "time.time_step = -1.0" in message
    assert "advection.velocity = [1.0, 2.0]: expected 1 entry" in message


def test_bad_file_message_names_file_and_key(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(
        '[case]\nname = "bad"\nphysics = "advection"\n'
        '[domain]\ndimension = 1\nlower = [0.0]\nupper = [1.0]\nspacing = 0.01\n'
        "[time]\ntime_step = -1.0\nend_time = 1.0\n"
        '[advection]\nvelocity = [0.1]\nprofile = "gaussian"\ncentre = [0.5]\nwidth = 0.1\n',
        encoding="utf-8",
    )
    message = error_of(path)
    assert str(path) in message
    assert "time.time_step = -1.0: must be positive (s)" in message


def test_not_a_path_or_dict():
    with pytest.raises(CaseError):
        load_case(42)


@pytest.mark.parametrize("change, message", [
    (lambda d: d["consolidation"]["boundaries"].update(top="slip"),
     'domain.ground_surface = {\'x\': [0.0, 0.8, 2.0, 2.8], \'z\': [1.2, 1.2, 0.6, 0.6]}: needs '
     'consolidation.boundaries.top = "free"'),
    (lambda d: d["domain"]["ground_surface"].update(x=[0.0, 0.8, 2.0, 2.5]),
     "domain.ground_surface.x = [0.0, 0.8, 2.0, 2.5]: must run from domain.lower[0] = 0 m to domain.upper[0] = 2.8 m"),
    (lambda d: d["domain"]["ground_surface"].update(z=[1.3, 1.2, 0.6, 0.6]),
     "domain.ground_surface.z[0] = 1.3: must lie in (domain.lower[1], domain.upper[1]] = (0, 1.2] m"),
    (lambda d: d["domain"]["ground_surface"].update(x=[0.0, 2.0, 0.8, 2.8]), "x must increase"),
])
def test_a_bad_ground_surface_is_refused_with_its_field(change, message):
    """[domain] ground_surface (docs/decisions.md D70): the field and the value are named."""
    data = load_case(case_path("geostatic_slope_2d")).to_dict()
    change(data)
    with pytest.raises(CaseError) as error:
        load_case(data)
    assert message in str(error.value)


def test_a_ground_surface_needs_a_2d_consolidation_case():
    data = load_case(case_path("geostatic_column_1d")).to_dict()
    data["domain"]["ground_surface"] = {"x": [0.0, 1.0], "z": [0.5, 0.5]}
    with pytest.raises(CaseError, match=r"domain.ground_surface = .*: needs a 2D domain \(domain.dimension = 1\)"):
        load_case(data)
