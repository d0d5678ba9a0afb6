r"""Slope stability by limit equilibrium: Bishop's simplified method on circular slip surfaces.

A homogeneous slope in plane strain, its ground surface a polyline :math:`y_s(x)` rising to the right
(toe on the left), soil of unit weight :math:`\gamma`, effective cohesion :math:`c'` and friction angle
:math:`\phi'`, pore pressure :math:`u = r_u \gamma h` (Bishop and Morgenstern's pore-pressure ratio), and
a firm base below which no slip surface passes. A circle of centre :math:`(x_c, y_c)` and radius
:math:`R` cuts the sliding mass between the two points where it meets the surface; the mass is cut into
vertical slices of width :math:`b`, height :math:`h` at their middle and base inclination
:math:`\sin\alpha = (x - x_c)/R`. Moment equilibrium about the centre, with the interslice shear
neglected (Bishop 1955, Geotechnique 5, 7-17), gives

.. math::
    F = \frac{\sum [c' b + (W - u b) \tan\phi'] / m_\alpha}{\sum W \sin\alpha}, \qquad
    m_\alpha = \cos\alpha + \frac{\sin\alpha \tan\phi'}{F},

solved by fixed-point iteration; :math:`W = \gamma b h`. For :math:`\phi' = 0` it is the exact moment
balance :math:`F = c' R L / \sum W (x - x_c)` of a rigid circular block. The factor of safety of the slope
is the smallest F over all circles: a grid of centres and radii, then Nelder-Mead from the best of them.

Nothing here imports the solver: the reference of the slope-stability verification cases.
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

#: Slices of a slip circle; the slice sums converge at second order in the slice width.
SLICES = 400
#: Fixed-point iterations of Bishop's F: tolerance (relative) and most iterations.
TOLERANCE = 1e-12
MOST_ITERATIONS = 200


@dataclass(frozen=True)
class Slope:
    """A homogeneous slope: surface polyline (m; x increasing, the toe on the left), unit weight (N/m^3),
    effective cohesion (Pa), friction angle (rad), pore-pressure ratio r_u (-), firm base elevation (m)."""

    surface_x: tuple
    surface_y: tuple
    unit_weight: float
    cohesion: float
    friction_angle: float
    pore_pressure_ratio: float = 0.0
    base: float = -math.inf

    @classmethod
    def simple(cls, height, angle, unit_weight, cohesion, friction_angle, depth_factor=1.0,
               pore_pressure_ratio=0.0, margin=3.0):
        """A slope of ``height`` (m) at ``angle`` (rad) from a toe at (0, 0), with flat ground of ``margin``
        heights in front of the toe and behind the crest, and the firm base at ``depth_factor`` x height
        below the crest (1: at the toe's level, as in Taylor's toe circles)."""
        if not height > 0 or not 0 < angle <= math.pi / 2:
            raise ValueError(f"height = {height!r} m and angle = {angle!r} rad: need height > 0, 0 < angle <= pi/2")
        run = height / math.tan(angle) if angle < math.pi / 2 else 0.0
        xs = (-margin * height, 0.0, run, run + margin * height)
        ys = (0.0, 0.0, height, height)
        return cls(xs, ys, unit_weight, cohesion, friction_angle, pore_pressure_ratio,
                   height * (1.0 - depth_factor))

    def surface(self, x):
        """Ground elevation (m) at ``x`` (m)."""
        return np.interp(x, self.surface_x, self.surface_y)


def _depth(slope, xc, yc, radius, x):
    """Surface minus the circle's lower arc at x (positive inside the sliding mass)."""
    return slope.surface(x) - (yc - np.sqrt(np.maximum(radius**2 - (x - xc) ** 2, 0.0)))


def _crossings(slope, xc, yc, radius):
    """Abscissae where the circle's lower arc meets the surface polyline, exactly (segment by segment)."""
    found = []
    for x0, y0, x1, y1 in zip(slope.surface_x[:-1], slope.surface_y[:-1], slope.surface_x[1:], slope.surface_y[1:]):
        dx, dy = x1 - x0, y1 - y0
        fx, fy = x0 - xc, y0 - yc
        a, b, c = dx * dx + dy * dy, 2.0 * (fx * dx + fy * dy), fx * fx + fy * fy - radius**2
        discriminant = b * b - 4.0 * a * c
        if a == 0 or discriminant < 0:
            continue
        for t in ((-b - math.sqrt(discriminant)) / (2 * a), (-b + math.sqrt(discriminant)) / (2 * a)):
            if 0.0 <= t <= 1.0 and y0 + t * dy <= yc:
                found.append(x0 + t * dx)
    return sorted(set(found))


def slip_interval(slope, xc, yc, radius):
    """(x_entry, x_exit) of the sliding mass: the stretch between crossings of the lower arc and the surface
    where the arc is below the ground and which holds the most soil (touching stretches count as one); None
    when the circle cuts no mass inside the modelled ground."""
    crossings = _crossings(slope, xc, yc, radius)
    stretches = []
    for left, right in zip(crossings[:-1], crossings[1:]):
        middle = np.linspace(left, right, 9)[1:-1]
        depth = _depth(slope, xc, yc, radius, middle)
        if right > left and np.all(depth > 0):
            if stretches and stretches[-1][1] == left:
                stretches[-1][1] = right
            else:
                stretches.append([left, right])
    if not stretches:
        return None
    areas = [float(np.mean(_depth(slope, xc, yc, radius, np.linspace(lo, hi, 33))) * (hi - lo))
             for lo, hi in stretches]
    entry, exit_ = stretches[int(np.argmax(areas))]
    return float(entry), float(exit_)


def slices(slope, xc, yc, radius, count=SLICES):
    """Midpoints x (m), widths b (m), heights h (m) and sin(alpha) of the slices of a circle; None if it cuts
    no sliding mass or passes below the firm base."""
    interval = slip_interval(slope, xc, yc, radius)
    if interval is None:
        return None
    edges = np.linspace(*interval, count + 1)
    x = 0.5 * (edges[1:] + edges[:-1])
    base = yc - np.sqrt(radius**2 - (x - xc) ** 2)
    if base.min() < slope.base - 1e-9 * max(1.0, abs(slope.base)):
        return None
    return x, np.diff(edges), slope.surface(x) - base, (x - xc) / radius


def bishop_factor(slope, xc, yc, radius, count=SLICES):
    """Bishop's simplified factor of safety of one circle (-); inf where the circle is not a slip surface."""
    cut = slices(slope, xc, yc, radius, count)
    if cut is None:
        return math.inf
    x, width, height, sine = cut
    cosine = np.sqrt(1.0 - sine**2)
    weight = slope.unit_weight * width * height
    driving = float(np.sum(weight * sine))
    if not driving > 0:
        return math.inf
    pore = slope.pore_pressure_ratio * slope.unit_weight * height
    tan_phi = math.tan(slope.friction_angle)
    resisting = slope.cohesion * width + (weight - pore * width) * tan_phi
    factor = 1.0
    for _ in range(MOST_ITERATIONS):
        m_alpha = cosine + sine * tan_phi / factor
        if np.any(m_alpha <= 0):
            return math.inf
        updated = float(np.sum(resisting / m_alpha)) / driving
        if abs(updated - factor) <= TOLERANCE * updated:
            return updated
        factor = updated
    raise RuntimeError(f"Bishop's iteration did not converge for the circle ({xc}, {yc}, {radius})")


@dataclass(frozen=True)
class CriticalCircle:
    """The least factor of safety found (-) and its circle (m)."""

    factor: float
    centre_x: float
    centre_y: float
    radius: float


def critical_circle(slope, grid=14):
    """The smallest Bishop factor of safety over circles that cut the slope (a grid of ``grid`` centre
    abscissae, ordinates and radii, then Nelder-Mead from the three best)."""
    xs, ys = np.asarray(slope.surface_x), np.asarray(slope.surface_y)
    height = ys.max() - ys.min()
    toe = xs[np.argmax(ys > ys.min()) - 1]
    crest = xs[np.argmax(ys >= ys.max())]
    width = max(crest - toe, height)
    candidates = []
    for xc in np.linspace(toe - 0.5 * width, crest + 0.5 * width, grid):
        for yc in np.linspace(ys.max() + 0.1 * height, ys.max() + 3.0 * height, grid):
            deepest = yc - max(slope.base, ys.min() - 2.0 * height)
            for radius in np.linspace(yc - ys.max() + 0.05 * height, deepest, grid):
                candidates.append((bishop_factor(slope, xc, yc, radius, 60), xc, yc, radius))
    candidates.sort()
    best = None

    def objective(point):
        return bishop_factor(slope, *point)

    for factor, *start in candidates[:3]:
        if not math.isfinite(factor):
            continue
        result = minimize(objective, start, method="Nelder-Mead",
                          options={"xatol": 1e-4 * height, "fatol": 1e-7, "maxiter": 2000})
        if best is None or result.fun < best.factor:
            best = CriticalCircle(float(result.fun), *map(float, result.x))
    if best is None:
        raise ValueError("no circle of the search cuts the slope")
    return best
