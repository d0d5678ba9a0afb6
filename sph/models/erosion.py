r"""Erosion and deposition laws (paper Sec. 2.7, Table 1, Eqs. 19, 20, 50).

Rates are volume fractions per second; :math:`|\mathbf{q}|` is the Darcy
speed (m/s), so :math:`\lambda_e, \lambda_d` are in 1/m,
except deposition law 3, whose :math:`\lambda_d` is in s/m^2.

Erosion :math:`\hat n_e \ge 0`
    1. :math:`\lambda_e (f_c - f_{c\infty}) |\mathbf{q}|` (Cividini & Gioda; Sterpi with his :math:`f_{c\infty}`);
    2. :math:`\lambda_e (1 - \phi)(f_c - f_{c\infty}) |\mathbf{q}|` (Vardoulakis et al.);
    3. :math:`\lambda_e f_c |\mathbf{q}|` (Khalil et al.);
    zero where :math:`f_c \le f_{c\infty}`, where :math:`|\nabla H| \le i_c` or
    where :math:`S_r` is below a threshold: the gate of assumption (b) of
    Sec. 2.1, which Table 1 omits.

Deposition :math:`\hat n_d \ge 0`
    1. :math:`\lambda_d C |\mathbf{q}|`; 2. :math:`\lambda_d (1 - \phi) C |\mathbf{q}|`;
    3. :math:`\lambda_d (1 - \phi) C |\mathbf{q}|^2`.

Ultimate fines content :math:`f_{c\infty}`
    constant; Cividini & Gioda: :math:`f_{c0} - (f_{c0} - f^*_{c\infty}) |q|/q^*` for
    :math:`|q| \le q^*`, :math:`f^*_{c\infty} - \alpha_{er} \log(|q|/q^*)` above (kept >= 0);
    Sterpi: :math:`f_{c0} \exp(-t^b i^c / a)` with t in hours (converted from s) and i = |grad H|.

Net exchange (Eq. 50 with the sign of deposition corrected)
    :math:`\hat n^{ex} = \hat n_e - \hat n_d`: erosion raises the porosity
    (Eq. 19: :math:`\dot\phi = \hat n^{ex}` on rigid soil) and lowers the fines
    content (Eq. 20: :math:`\dot f_c = (f_c - 1)\hat n^{ex}/(1 - \phi)`);
    deposition does the opposite. The paper prints a plus sign with every
    deposition law positive, which would make deposition erode.
"""

from collections import namedtuple

import numpy as np

from sph.core.jit import inlined, serial

EROSION_LAWS = {"law1": 1, "law2": 2, "law3": 3}
DEPOSITION_LAWS = {"none": 0, "law1": 1, "law2": 2, "law3": 3}
ULTIMATE_FINES = {"constant": 0, "cividini_gioda": 1, "sterpi": 2}
HOUR = 3600.0


#: Rows of the rate-parameter vector the solvers' compiled loops take (:meth:`ErosionSettings.rate_parameters`
#: of :mod:`sph.solvers.seepage_erosion`): lambda_e (1/m), i_c (-), the saturation threshold (-), lambda_d
#: (1/m; s/m^2 for deposition law 3), rho_s and rho_w (kg/m^3).
(R_EROSION_COEFFICIENT, R_CRITICAL_GRADIENT, R_SATURATION_THRESHOLD, R_DEPOSITION_COEFFICIENT,
 R_SOLID_DENSITY, R_WATER_DENSITY) = range(6)
RATE_PARAMETER_COUNT = 6

@inlined
def ultimate_fines_content(model, parameters, darcy_speed, gradient, time):
    """f_c_inf (-). ``parameters``: constant [fc_inf]; cividini_gioda [fc0, fc_inf*, q* (m/s), alpha_er];
    sterpi [fc0, a, b, c]; ``time`` in s (converted to hours for Sterpi's law), ``gradient`` |grad H| (-)."""
    if model == 0:
        return parameters[0]
    if model == 1:
        initial, limit, reference_speed, slope = parameters[0], parameters[1], parameters[2], parameters[3]
        if darcy_speed <= reference_speed:
            return initial - (initial - limit) * darcy_speed / reference_speed
        return max(limit - slope * np.log10(darcy_speed / reference_speed), 0.0)
    initial, a, b, c = parameters[0], parameters[1], parameters[2], parameters[3]
    hours = time / HOUR
    if hours <= 0.0 or gradient <= 0.0:
        return initial
    return initial * np.exp(-(hours**b) * gradient**c / a)


@inlined
def erosion_rate(law, coefficient, porosity, fines_content, ultimate, darcy_speed):
    """n_e (1/s) of erosion law 1, 2 or 3; ``coefficient`` lambda_e (1/m), ``darcy_speed`` |q| (m/s)."""
    if law == 3:
        return coefficient * fines_content * darcy_speed
    excess = fines_content - ultimate
    if excess <= 0.0:
        return 0.0
    if law == 2:
        return coefficient * (1.0 - porosity) * excess * darcy_speed
    return coefficient * excess * darcy_speed


@inlined
def deposition_rate(law, coefficient, porosity, concentration, darcy_speed):
    """n_d (1/s) of deposition law 1, 2 or 3 (0 for none); ``coefficient`` lambda_d (1/m; s/m^2 for law 3)."""
    if law == 0 or concentration <= 0.0:
        return 0.0
    if law == 1:
        return coefficient * concentration * darcy_speed
    if law == 2:
        return coefficient * (1.0 - porosity) * concentration * darcy_speed
    return coefficient * (1.0 - porosity) * concentration * darcy_speed * darcy_speed


#: Relative margin of the critical-gradient gate: a gradient equal to i_c up to
#: round-off (an SPH gradient of a uniform flow is exact to about 1e-14) must not erode.
GATE_TOLERANCE = 1.0e-9


@inlined
def erosion_active(gradient, saturation, critical_gradient, saturation_threshold):
    """The gate: erosion only where |grad H| > i_c (1 + GATE_TOLERANCE) and S_r >= the threshold."""
    return gradient > critical_gradient * (1.0 + GATE_TOLERANCE) and saturation >= saturation_threshold


#: An erosion law as the compiled loops take it: ``law`` (a code of :data:`EROSION_LAWS`), ``coefficient``
#: lambda_e (1/m), ``ultimate`` (a code of :data:`ULTIMATE_FINES`) with its ``ultimate_parameters`` (see
#: :func:`ultimate_fines_content`), ``critical_gradient`` i_c (-) and ``saturation_threshold`` (-) of the gate.
ErosionLaw = namedtuple("ErosionLaw", ["law", "coefficient", "ultimate", "ultimate_parameters", "critical_gradient",
                                       "saturation_threshold"])


@inlined
def gated_erosion_rate(time, porosity, fines_content, darcy_speed, gradient, saturation, erosion):
    r"""The erosion rate :math:`\hat n_e` (1/s) at a particle: :func:`erosion_rate` of the :class:`ErosionLaw`
    ``erosion`` with :math:`f_{c\infty}` of :func:`ultimate_fines_content`, where the gate
    :func:`erosion_active` is open (:math:`|\nabla H| > i_c`, :math:`S_r` at or above the threshold), else 0
    (Table 1, Sec. 2.1 (b)).

    ``time`` (s), ``porosity``, ``fines_content``, ``saturation`` (-), ``darcy_speed`` :math:`|\mathbf{q}|`
    (m/s), ``gradient`` :math:`|\nabla H|` (-).
    """
    if not erosion_active(gradient, saturation, erosion.critical_gradient, erosion.saturation_threshold):
        return 0.0
    ultimate = ultimate_fines_content(erosion.ultimate, erosion.ultimate_parameters, darcy_speed, gradient, time)
    return erosion_rate(erosion.law, erosion.coefficient, porosity, fines_content, ultimate, darcy_speed)


@inlined
def exchange_rates(time, porosity, fines_content, concentration, darcy_speed, gradient, saturation, erosion,
                   deposition_law, deposition_coefficient):
    r"""The exchange rates :math:`(\hat n_e, \hat n_d)` (1/s) at a particle, whose net
    :math:`\hat n^{ex} = \hat n_e - \hat n_d` drives Eqs. 19, 20, 75, 76 and 80: the gated erosion of
    :func:`gated_erosion_rate` and the deposition of :func:`deposition_rate` (law ``deposition_law``,
    ``deposition_coefficient`` :math:`\lambda_d` in 1/m, s/m^2 for law 3) at the concentration C (-).
    The other arguments as in :func:`gated_erosion_rate`.
    """
    eroded = gated_erosion_rate(time, porosity, fines_content, darcy_speed, gradient, saturation, erosion)
    deposited = deposition_rate(deposition_law, deposition_coefficient, porosity, concentration, darcy_speed)
    return eroded, deposited


@inlined
def exchange_sources(net, concentration, beta, saturation, porosity):
    r"""The sources of the net exchange :math:`\hat n^{ex}` (``net``, 1/s) in the pore-fluid balances:

    * head, Eq. 80: :math:`(\beta - S_r)\,\hat n^{ex}` (1/s; divided by :math:`C_r` it is a rate of h in m/s);
    * concentration, Eq. 76: :math:`\hat n^{ex} (1 - \beta C) / (S_r \phi)` (1/s), 0 where :math:`S_r\phi = 0`.

    ``beta`` the mixture factor of :func:`sph.models.phases.mixture_factor`; C, :math:`S_r`, :math:`\phi` (-).
    Evaluated as ``(beta - saturation) * net`` and ``net * (1.0 - beta * concentration) / (saturation * porosity)``.
    """
    head_source = (beta - saturation) * net
    pore_water = saturation * porosity
    concentration_source = net * (1.0 - beta * concentration) / pore_water if pore_water > 0.0 else 0.0
    return head_source, concentration_source


@inlined
def porosity_rate(exchange):
    """Eq. 19 on rigid soil: d phi / dt = n_ex (1/s)."""
    return exchange


@inlined
def fines_content_rate(exchange, porosity, fines_content):
    """Eq. 20: d fc / dt = (fc - 1) n_ex / (1 - phi) (1/s)."""
    return (fines_content - 1.0) * exchange / (1.0 - porosity)


def law_code(table, name, key):
    """The code of a law by name, with an error naming ``key`` and the value."""
    if name not in table:
        raise ValueError(f"{key} = {name!r}: use one of {', '.join(table)}")
    return table[name]


@serial
def _local_rates(time, porosity, fines, speed, gradient, saturation, erosion):
    exchange = gated_erosion_rate(time, porosity, fines, speed, gradient, saturation, erosion)
    return porosity_rate(exchange), fines_content_rate(exchange, porosity, fines)


@serial
def _integrate_local(porosity, fines, speed, gradient, saturation, erosion, time_step, output_steps, porosity_out,
                     fines_out):
    """Leap-frog (sph.core.integrate's half-step predictor) of Eqs. 19-20 at every particle, flow held fixed, under
    the :class:`ErosionLaw` ``erosion``."""
    count = porosity.shape[0]
    half_porosity = np.empty(count)
    half_fines = np.empty(count)
    rate_porosity = np.empty(count)
    rate_fines = np.empty(count)
    for i in range(count):
        rate_porosity[i], rate_fines[i] = _local_rates(0.0, porosity[i], fines[i], speed[i], gradient[i], saturation[i],
                                                       erosion)
        half_porosity[i] = porosity[i] + 0.5 * time_step * rate_porosity[i]
        half_fines[i] = fines[i] + 0.5 * time_step * rate_fines[i]
    output = 0
    if output_steps.shape[0] > 0 and output_steps[0] == 0:
        porosity_out[0] = porosity
        fines_out[0] = fines
        output = 1
    last = output_steps[-1] if output_steps.shape[0] > 0 else 0
    for step in range(1, last + 1):
        time = step * time_step
        for i in range(count):
            whole_porosity = half_porosity[i] + 0.5 * time_step * rate_porosity[i]
            whole_fines = half_fines[i] + 0.5 * time_step * rate_fines[i]
            rate_porosity[i], rate_fines[i] = _local_rates(time, whole_porosity, whole_fines, speed[i], gradient[i],
                                                           saturation[i], erosion)
            half_porosity[i] += time_step * rate_porosity[i]
            half_fines[i] += time_step * rate_fines[i]
            if output < output_steps.shape[0] and step == output_steps[output]:
                porosity_out[output, i] = whole_porosity
                fines_out[output, i] = whole_fines
        if output < output_steps.shape[0] and step == output_steps[output]:
            output += 1


def integrate_local_erosion(porosity, fines_content, darcy_speed, hydraulic_gradient, saturation, *, erosion_law,
                            erosion_coefficient, ultimate_fines, ultimate_parameters, critical_gradient,
                            saturation_threshold, time_step, output_steps):
    """Erosion at every particle under a flow held fixed (rigid soil, steady seepage, no deposition).

    Arrays (n,): porosity, fines content (-), Darcy speed |q| (m/s), |grad H| (-),
    S_r (-). Laws by name (see :data:`EROSION_LAWS`, :data:`ULTIMATE_FINES`);
    ``erosion_coefficient`` lambda_e (1/m); ``time_step`` (s). Returns
    (porosity, fines content), each (len(output_steps), n), at the whole steps
    ``output_steps``. Leaves the concentration to the transport step of a
    coupled run: here no fines are deposited again.
    """
    arrays = [np.ascontiguousarray(a, dtype=np.float64) for a in (porosity, fines_content, darcy_speed,
                                                                     hydraulic_gradient, saturation)]
    count = arrays[0].shape[0]
    if any(a.shape != (count,) for a in arrays):
        raise ValueError("porosity, fines_content, darcy_speed, hydraulic_gradient, saturation: need one shape (n,)")
    if np.any((arrays[0] <= 0) | (arrays[0] >= 1)):
        raise ValueError("porosity: every value must lie in (0, 1)")
    steps = np.asarray(output_steps, dtype=np.int64)
    if steps.ndim != 1 or np.any(np.diff(steps) <= 0) or np.any(steps < 0):
        raise ValueError(f"output_steps = {steps.tolist()}: must be increasing and non-negative")
    porosity_out = np.empty((steps.size, count))
    fines_out = np.empty((steps.size, count))
    erosion = ErosionLaw(law_code(EROSION_LAWS, erosion_law, "erosion_law"), float(erosion_coefficient),
                         law_code(ULTIMATE_FINES, ultimate_fines, "ultimate_fines"),
                         np.asarray(ultimate_parameters, dtype=np.float64), float(critical_gradient),
                         float(saturation_threshold))
    _integrate_local(*arrays, erosion, float(time_step), steps, porosity_out, fines_out)
    bad = (porosity_out <= 0) | (porosity_out >= 1) | (fines_out < 0) | (fines_out > 1)
    if np.any(bad):
        snapshot, particle = np.argwhere(bad)[0]
        raise FloatingPointError(
            f"a volume fraction left [0, 1] at output {snapshot} (step {steps[snapshot]}), particle {particle}: "
            f"porosity {porosity_out[snapshot, particle]:.6g}, fines content {fines_out[snapshot, particle]:.6g}"
        )
    return porosity_out, fines_out
