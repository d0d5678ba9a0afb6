"""The registry of verification cases.

A case is a :class:`VerificationCase`: plain data (name, title, ladder per
level, the comparisons and order checks with their tolerances and where the
tolerances come from) plus a function that runs SPH and the reference at one
spacing. Registering it with :func:`register` makes it visible to the
command line, the report and the test suite, which parametrises over
:func:`names`.
"""

import re
from dataclasses import dataclass, field
from typing import Callable

LEVELS = ("ci", "full")

_CASES = {}


@dataclass(frozen=True)
class Comparison:
    """A compared quantity at one rung, with its tolerance.

    ``tolerance`` maps level -> largest allowed normalised error; ``rung`` is
    the index into the level's ladder (default: the finest); ``source`` says
    where the tolerance comes from; ``scale`` what the error is divided by.
    """

    quantity: str
    norm: str
    tolerance: dict
    source: str
    scale: str
    rung: int = -1


@dataclass(frozen=True)
class OrderCheck:
    """Observed order over the ladder against theory: passes when observed >= minimum."""

    quantity: str
    norm: str
    expected: float
    minimum: float
    reason: str


@dataclass
class RungOutput:
    """What one rung returns.

    errors: {quantity: {norm: value}} normalised errors.
    arrays: named arrays to store (profiles, positions) for figures.
    extra: JSON-able scalars worth recording (steps, particle count, ...).
    """

    errors: dict
    arrays: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)


@dataclass(frozen=True)
class VerificationCase:
    """A registered verification case.

    run_rung(spacing, parameters, sph_scaling) -> RungOutput runs SPH and the
    reference at one spacing; ``sph_scaling`` ({parameter: factor}) perturbs
    the SPH side only, so that tests can show a comparison fails on a wrong input.
    figures(rungs, ladder) -> list of figure dicts referring to stored arrays.
    tables(rungs, ladder) -> list of table dicts (title, columns, rows).
    study(parameters, level) -> optional dict of extra tables, figures, arrays,
    notes and comparisons (for example a parameter sweep).
    wrong_input: an ``sph_scaling`` (for example a 5 % error in one
    parameter) under which the case must fail; the test suite checks that it does.
    """

    name: str
    title: str
    description: str
    ladder: dict
    comparisons: tuple
    orders: tuple
    parameters: Callable
    run_rung: Callable
    wrong_input: dict = None
    figures: Callable = None
    tables: Callable = None
    study: Callable = None

    def spacings(self, level):
        if level not in self.ladder:
            raise ValueError(f"level = {level!r}: case {self.name} has levels {sorted(self.ladder)}")
        return list(self.ladder[level])


#: Factor from an error measured on the ladder to its tolerance: a band of 25 % above the value measured on
#: the given date. Such a tolerance is a regression baseline (it fails when the result gets worse), not an
#: accuracy target fixed before the run. It is not Roache's safety factor either, which multiplies a
#: grid-convergence estimate of an unknown error; separating the two kinds of check is issue 29.
TOLERANCE_FACTOR = 1.25


def measured_comparison(quantity, norm, measured, where, scale, rung=-1, date="2026-12-13"):
    """A :class:`Comparison` with tolerance TOLERANCE_FACTOR x the error ``measured`` per level: a regression
    baseline (see :data:`TOLERANCE_FACTOR`).

    ``measured`` and ``where`` map each level to the measured value and to
    where it was measured (for example "dx = 0.005 m"); ``date``: when.
    """
    tolerance = {level: float(f"{TOLERANCE_FACTOR * value:.3g}") for level, value in measured.items()}
    details = "; ".join(f"{level}: {measured[level]:.3g} at {where[level]}" for level in measured)
    source = f"{TOLERANCE_FACTOR:g} x measured on {date} ({details})"
    return Comparison(quantity, norm, tolerance, source, scale, rung)


def plain_text(docstring):
    """A module docstring without reStructuredText markup, for the report's case description."""
    text = re.sub(r":(?:math|mod|func|class|data):`([^`]*)`", r"\1", docstring)
    text = text.replace("``", "")
    text = re.sub(r"\\(hat|mathbf|left|right|Big|tfrac|frac)\b", "", text)
    return text.strip()


def register(case):
    """Add ``case`` to the registry (names are unique) and return it."""
    if case.name in _CASES:
        raise ValueError(f"case {case.name!r} is registered twice")
    if not case.wrong_input:
        raise ValueError(f"case {case.name}: give a wrong_input under which it must fail")
    for level in LEVELS:
        if level not in case.ladder:
            raise ValueError(f"case {case.name}: no ladder for level {level!r}")
    _CASES[case.name] = case
    return case


def get(name):
    """The registered case called ``name``."""
    _load_cases()
    if name not in _CASES:
        raise KeyError(f"no verification case {name!r}; registered: {', '.join(sorted(_CASES))}")
    return _CASES[name]


def names():
    """Names of all registered cases, sorted."""
    _load_cases()
    return sorted(_CASES)


def _load_cases():
    # importing the package registers every case module it lists
    import verification.cases  # noqa: F401
