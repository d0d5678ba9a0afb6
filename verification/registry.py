"""The registry of verification cases.

A case is a :class:`VerificationCase`: plain data (name, title, ladder per
level, the comparisons and order checks with their tolerances and where the
tolerances come from) plus a function that runs SPH and the reference at one
spacing. A comparison is an accuracy claim (a target fixed before the run) or
a regression baseline (a value measured at a stated commit, with a band):
docs/decisions.md D66. Registering it with :func:`register` makes it visible to the
command line, the report and the test suite, which parametrises over
:func:`names`.
"""

import math
import re
from dataclasses import dataclass, field
from typing import Callable

LEVELS = ("ci", "full")

_CASES = {}


#: The two kinds of comparison. An accuracy claim has a target whose rule is fixed before the run, from one
#: of :data:`TARGET_BASES` (a number, or for "ladder" and "consistency" a rule on the run's own errors); a
#: regression baseline is a value measured on a stated date and commit with a band around it: it guards
#: against change and fails the run when the result gets worse, but it says nothing of how accurate the
#: result is.
ACCURACY = "accuracy"
REGRESSION = "regression"

#: Where the target of an accuracy claim comes from.
TARGET_BASES = {
    "physical scale": "a stated fraction of a physical scale of the problem (a head range, a load, an initial "
                      "value), fixed before the run",
    "paper": "the paper's own figure",
    "round-off": "the problem is solved exactly by the discrete equations; only round-off is allowed",
    "consistency": "two solutions of the same problem by the solver (the two head modes, the two forms of the "
                   "momentum balance) agree within a stated fraction of the error of one of them against the "
                   "reference, measured in the same run",
    "specification": "an acceptance figure of the project for a property other than an error (a step count)",
    "ladder": "the finest error allowed by the ladder: the reference's estimated error plus F_s = 1.25 times "
              "the SPH discretisation error the two finest rungs extrapolate to at an order fixed in the case "
              "(the order check's minimum, or theory where the ladder is asymptotic): a GCI band",
}


@dataclass(frozen=True)
class Baseline:
    """Where a regression baseline was measured: ``measured`` and ``where`` per level (value and spacing),
    on ``date`` (ISO) at ``commit`` (the commit that recorded the value)."""

    measured: dict
    where: dict
    date: str
    commit: str


@dataclass(frozen=True)
class Comparison:
    """A compared quantity at one rung, with its tolerance.

    ``tolerance`` maps level -> largest allowed normalised error; ``rung`` is
    the index into the level's ladder (default: the finest); ``source`` says
    where the tolerance comes from; ``scale`` what the error is divided by.
    ``kind`` is :data:`ACCURACY` (then ``basis`` names one of
    :data:`TARGET_BASES`) or :data:`REGRESSION` (then ``baseline`` says where
    the value was measured). Build them with :func:`accuracy_claim` and
    :func:`regression_baseline`.
    """

    quantity: str
    norm: str
    tolerance: dict
    source: str
    scale: str
    rung: int = -1
    kind: str = ACCURACY
    basis: str = ""
    baseline: Baseline = None
    #: basis "ladder" only: the reference's own estimated error per level, on the comparison's scale.
    reference_error: dict = None
    #: basis "ladder" only: the order at which the ladder's two finest rungs are extrapolated.
    order: float = None
    #: basis "ladder" only: a cap on the target per level, a fraction of a physical scale (None: no cap), so
    #: that a coarse rung gone wild cannot widen the band without limit.
    at_most: dict = None

    def __post_init__(self):
        if self.kind == ACCURACY:
            if self.basis not in TARGET_BASES:
                raise ValueError(f"accuracy claim {self.quantity!r}: basis = {self.basis!r}, "
                                 f"expected one of {sorted(TARGET_BASES)}")
            if self.basis == "ladder" and (self.reference_error is None or not self.order or self.order <= 0):
                raise ValueError(f"accuracy claim {self.quantity!r}: basis 'ladder' needs reference_error and a "
                                 f"positive order")
        elif self.kind == REGRESSION:
            if self.baseline is None:
                raise ValueError(f"regression baseline {self.quantity!r}: give the baseline (value, date, commit)")
        else:
            raise ValueError(f"comparison {self.quantity!r}: kind = {self.kind!r}, expected {ACCURACY!r} or "
                             f"{REGRESSION!r}")

    @property
    def label(self):
        """How the check is named in ``wrong_input_caught_by`` and the report."""
        return check_label(self.kind, self.quantity, self.norm)


def stored_kind(record):
    """The kind of a stored comparison record, "accuracy" or "regression". Records stored before the two were
    told apart carry no kind: a tolerance from a band around a measured value ("x measured") was a baseline."""
    kind = record.get("kind")
    if kind in (ACCURACY, REGRESSION):
        return kind
    return REGRESSION if "x measured" in str(record.get("tolerance_source") or "") else ACCURACY


def check_label(kind, quantity, norm):
    """The name of a check: ``"accuracy: head at 1 day (Linf)"``, ``"order: ..."`` or ``"regression: ..."``."""
    return f"{kind}: {quantity} ({norm})"


def accuracy_claim(quantity, norm, target, basis, source, scale, rung=-1):
    """An accuracy claim: the normalised error at ``rung`` is at most ``target`` (a number, or a dict by level),
    a target fixed before the run on ``basis`` (one of :data:`TARGET_BASES`), with ``source`` saying which
    figure it is and why."""
    tolerance = target if isinstance(target, dict) else {level: float(target) for level in LEVELS}
    return Comparison(quantity, norm, tolerance, source, scale, rung, ACCURACY, basis)


def ladder_claim(quantity, norm, reference_error, order, why, scale, at_most=None):
    """An accuracy claim on the finest rung with the target the ladder supports (basis "ladder").

    With E_f and E_c the errors at the finest and the next rung, r their spacing ratio and p = ``order``
    (fixed before the run: the order check's minimum, or theory where the ladder is asymptotic), the SPH
    discretisation error at the finest rung extrapolates to D_f = (E_c - E_f) / (r^p - 1); the target is
    ``reference_error`` + F_s D_f with F_s = 1.25. An error that stops converging (a wrong parameter, a
    floor) leaves D_f small and fails; so does a finest error that the reference's error does not explain.
    The band bounds how the error converges, not how large it is: ``at_most`` (a number or a dict by level,
    a fraction of a physical scale) caps the target, so that a coarse rung gone wild cannot widen it.
    ``why`` says where p, the reference's error and the cap come from; the source reads "the band the ladder
    supports at order p; why".
    """
    def by_level(value):
        return value if isinstance(value, dict) or value is None else {level: float(value) for level in LEVELS}

    source = f"the band the ladder supports at order {order:g}; {why}"
    return Comparison(quantity, norm, {level: math.nan for level in LEVELS}, source, scale, -1, ACCURACY,
                      "ladder", reference_error=by_level(reference_error), order=float(order),
                      at_most=by_level(at_most))


@dataclass(frozen=True)
class OrderCheck:
    """Observed order over the ladder against theory: passes when observed >= minimum."""

    quantity: str
    norm: str
    expected: float
    minimum: float
    reason: str

    @property
    def label(self):
        return check_label("order", self.quantity, self.norm)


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
    study(parameters, level, sph_scaling) -> optional dict of extra tables, figures,
    arrays and notes (for example a parameter sweep); it carries no checks.
    wrong_input: an ``sph_scaling`` (for example a 5 % error in one
    parameter) under which the case must fail; wrong_input_caught_by: the
    labels (:func:`check_label`) of the accuracy claims or order checks that
    fail under it; the test suite checks that each of them does, and that
    none is a regression baseline.
    paper_section: where the problem is in the paper ("4.5", or "-" for a
    check of the method the paper does not run); reference: the reference
    and its method, in a few words; headline: the label of the accuracy
    claim the report's first page shows (default: the first one).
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
    wrong_input_caught_by: tuple = ()
    paper_section: str = "-"
    reference: str = ""
    headline: str = ""
    figures: Callable = None
    tables: Callable = None
    study: Callable = None

    def spacings(self, level):
        if level not in self.ladder:
            raise ValueError(f"level = {level!r}: case {self.name} has levels {sorted(self.ladder)}")
        return list(self.ladder[level])

    def accuracy_claims(self):
        return [c for c in self.comparisons if c.kind == ACCURACY]

    def baselines(self):
        return [c for c in self.comparisons if c.kind == REGRESSION]

    def headline_label(self):
        """The label of the headline accuracy claim (the first one unless ``headline`` names another)."""
        if self.headline:
            return self.headline
        claims = self.accuracy_claims()
        return claims[0].label if claims else ""


#: Width of a regression baseline's band: it fails when the value grows above REGRESSION_BAND x the value
#: measured at its commit, and is reported as changed (without failing) when it falls below measured /
#: REGRESSION_BAND. It is not Roache's safety factor, which multiplies a grid-convergence estimate of an
#: unknown error, and it does not say how accurate the result is: that is what accuracy claims are for.
REGRESSION_BAND = 1.25


def regression_baseline(quantity, norm, measured, where, scale, rung=-1, *, date, commit):
    """A regression baseline: the error ``measured`` per level, at ``where`` (for example "dx = 0.005 m"), on
    ``date`` at ``commit``; it fails above REGRESSION_BAND x the measured value (see :data:`REGRESSION_BAND`)."""
    tolerance = {level: float(f"{REGRESSION_BAND * value:.3g}") for level, value in measured.items()}
    details = "; ".join(f"{level}: {measured[level]:.3g} at {where[level]}" for level in measured)
    source = f"regression: {REGRESSION_BAND:g} x measured on {date} at {commit} ({details})"
    return Comparison(quantity, norm, tolerance, source, scale, rung, REGRESSION,
                      baseline=Baseline(dict(measured), dict(where), date, commit))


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
    if not case.accuracy_claims():
        raise ValueError(f"case {case.name}: give at least one accuracy claim (a target fixed before the run)")
    labels = {c.label: c for c in case.comparisons} | {o.label: o for o in case.orders}
    claims = [c.label for c in case.accuracy_claims()] + [o.label for o in case.orders]
    repeated = sorted({label for label in claims if claims.count(label) > 1})
    if repeated:
        raise ValueError(f"case {case.name}: accuracy claims or order checks named twice: {repeated}")
    if not case.wrong_input_caught_by:
        raise ValueError(f"case {case.name}: name the accuracy claims or order checks that catch its wrong input")
    for label in case.wrong_input_caught_by:
        if label not in labels:
            raise ValueError(f"case {case.name}: wrong_input_caught_by names {label!r}, which is not one of its checks")
        if getattr(labels[label], "kind", ACCURACY) == REGRESSION:
            raise ValueError(f"case {case.name}: {label!r} is a regression baseline; the wrong input must be caught "
                             f"by an accuracy claim or an order check")
    if case.headline and case.headline not in {c.label for c in case.accuracy_claims()}:
        raise ValueError(f"case {case.name}: headline = {case.headline!r} is not one of its accuracy claims")
    for level in LEVELS:
        if level not in case.ladder:
            raise ValueError(f"case {case.name}: no ladder for level {level!r}")
        spacings = list(case.ladder[level])
        if any(fine >= coarse for coarse, fine in zip(spacings, spacings[1:])):
            raise ValueError(f"case {case.name}: ladder[{level!r}] = {spacings} must run from coarse to fine")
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
