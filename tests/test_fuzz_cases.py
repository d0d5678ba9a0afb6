"""Property-based test: nothing a user writes in a case file crashes ``sph run`` (docs/decisions.md D64).

For every shipped case, shortened to a few of its own time steps (``verification.mutation.shorten``) and held
to small run limits (:data:`PARTICLE_LIMIT`, :data:`STEP_LIMIT`, so a draw cannot make a long run), hypothesis
draws one location of the file (a key, a list entry, a list, or a numeric key left at its default) and one
value: of the key's own type (near the shipped value, across its range and far beyond it) or of another type
(NaN, infinity, booleans, strings). ``sph run`` runs in this process and each draw must

* be rejected by name (exit code 2, an ``error:`` line naming the key),
* stop with a diagnostic (exit code 3), or
* complete with every stored field finite and every fraction within [0, 1]
  (``verification.mutation.result_problems``).

A traceback fails the test; a signal (a segmentation fault) kills the test process, which fails it too.
The budget is fixed (:data:`EXAMPLES_PER_CASE` draws per case) and so is the seed, so CI draws the same
values every time; the measurement over every key and value is ``python -m verification sweep``.
"""

import pytest
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

from sph.io.case import available_cases
from verification.mutation import TEXT_VALUES, VALUES, classify, key_paths, path_text, set_value, shipped_case, shorten

#: Draws per shipped case: 22 cases x 6 draws run in about a minute on two cores once compiled.
EXAMPLES_PER_CASE = 15

#: Particle limit of the drawn cases (domain.max_particles): ten times the largest shipped case's lattice is
#: still a run of seconds, so a draw that refines the spacing is refused by name instead of running for hours.
PARTICLE_LIMIT = 40_000

#: Step limit of the drawn cases (time.max_steps): the base case runs 4 steps.
STEP_LIMIT = 200

#: Factors applied to a shipped number: within its range and just outside it.
FACTORS = (0.99, 1.01, 0.5, 2.0, 0.0, 1e-6, 1e3, -1.0)


def _base(name):
    data = shorten(shipped_case(name))
    data["domain"]["max_particles"] = PARTICLE_LIMIT
    data["time"]["max_steps"] = STEP_LIMIT
    return data


#: How a value is drawn, with the weights that let most draws reach the solver: of the key's own type near
#: the shipped value (within and just outside its range), of its type anywhere, or of another type.
DRAW_KINDS = ("near",) * 6 + ("anywhere", "other type")


def _values_for(original, kind):
    """A strategy for a value replacing ``original``, of the given kind of :data:`DRAW_KINDS`."""
    text = st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=6)
    other_types = st.one_of(st.sampled_from(VALUES), st.booleans(), text,
                            st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**15, 10**15))
    if kind == "other type" or original is None:
        return other_types
    if isinstance(original, bool):
        return st.booleans()
    if isinstance(original, (int, float)):
        if kind == "near":
            return st.sampled_from(FACTORS).map(lambda factor: type(original)(original * factor) if original
                                                 else type(original)(factor))
        return st.floats(min_value=-1e12, max_value=1e12) if isinstance(original, float) else st.integers(
            -10**15, 10**15)
    if isinstance(original, list):
        if kind == "near":
            return st.lists(st.sampled_from(FACTORS), min_size=len(original), max_size=len(original)).map(
                lambda factors: [item * factor if isinstance(item, (int, float)) and not isinstance(item, bool)
                                 else item for item, factor in zip(original, factors)])
        return st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=4)
    return text if kind == "anywhere" else st.sampled_from(TEXT_VALUES)


@pytest.mark.slow
@pytest.mark.parametrize("name", available_cases())
def test_no_draw_crashes_the_run(name, tmp_path_factory):
    base = _base(name)
    paths = key_paths(base)

    @seed(34)
    @settings(max_examples=EXAMPLES_PER_CASE, deadline=None, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
    @given(data=st.data())
    def draw(data):
        path = data.draw(st.sampled_from(paths), label="key")
        original = base
        for part in path:
            original = original[part] if isinstance(original, (dict, list)) and (
                isinstance(original, list) or part in original) else None
        kind = data.draw(st.sampled_from(DRAW_KINDS), label="kind")
        value = data.draw(_values_for(original, kind), label="value")
        outcome, message = classify(set_value(base, path, value), tmp_path_factory.mktemp("draw"))
        where = f"{name}: {path_text(path)} = {value!r}"
        assert outcome in ("rejected", "stopped", "completed"), f"{where}: {outcome}: {message}"
        if outcome == "rejected":
            assert message.startswith("error:"), f"{where}: {message}"

    draw()


@pytest.mark.parametrize("name", available_cases())
def test_base_case_completes(name, tmp_path):
    """The shortened base of each shipped case completes within bounds: the draws start from a healthy run."""
    outcome, message = classify(_base(name), tmp_path)
    assert outcome == "completed", f"{name}: {outcome}: {message}"
