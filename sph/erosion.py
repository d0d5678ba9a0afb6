r"""Erosion and deposition laws (paper Sec. 2.7, Table 1, Eqs. 19, 20, 50).

Rates are volume fractions per second; :math:`|\mathbf{q}|` is the Darcy
speed (m/s), so :math:`\lambda_e, \lambda_d` are in 1/m (spec-notes item 4),
except deposition law 3, whose :math:`\lambda_d` is in s/m^2.

Erosion :math:`\hat n_e \ge 0`
    1. :math:`\lambda_e (f_c - f_{c\infty}) |\mathbf{q}|` (Cividini & Gioda; Sterpi with his :math:`f_{c\infty}`);
    2. :math:`\lambda_e (1 - \phi)(f_c - f_{c\infty}) |\mathbf{q}|` (Vardoulakis et al.);
    3. :math:`\lambda_e f_c |\mathbf{q}|` (Khalil et al.);
    zero where :math:`f_c \le f_{c\infty}`, where :math:`|\nabla H| \le i_c` or
    where :math:`S_r` is below a threshold: the gate of assumption (b) of
    Sec. 2.1, which Table 1 omits (spec-notes item 3).

Deposition :math:`\hat n_d \ge 0`
    1. :math:`\lambda_d C |\mathbf{q}|`; 2. :math:`\lambda_d (1 - \phi) C |\mathbf{q}|`;
    3. :math:`\lambda_d (1 - \phi) C |\mathbf{q}|^2`.

Ultimate fines content :math:`f_{c\infty}`
    constant; Cividini & Gioda: :math:`f_{c0} - (f_{c0} - f^*_{c\infty}) |q|/q^*` for
    :math:`|q| \le q^*`, :math:`f^*_{c\infty} - \alpha_{er} \log(|q|/q^*)` above (kept >= 0);
    Sterpi: :math:`f_{c0} \exp(-t^b i^c / a)` with t in hours (spec-notes item 4).

Net exchange (Eq. 50 corrected, spec-notes item 2)
    :math:`\hat n^{ex} = \hat n_e - \hat n_d`: erosion raises the porosity
    (Eq. 19: :math:`\dot\phi = \hat n^{ex}` on rigid soil) and lowers the fines
    content (Eq. 20: :math:`\dot f_c = (f_c - 1)\hat n^{ex}/(1 - \phi)`);
    deposition does the opposite. The paper prints a plus sign with every
    deposition law positive, which would make deposition erode.
"""

import numpy as np

from sph._jit import serial

EROSION_LAWS = {"law1": 1, "law2": 2, "law3": 3}
DEPOSITION_LAWS = {"none": 0, "law1": 1, "law2": 2, "law3": 3}
ULTIMATE_FINES = {"constant": 0, "cividini_gioda": 1, "sterpi": 2}
HOUR = 3600.0


@serial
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


@serial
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


@serial
def deposition_rate(law, coefficient, porosity, concentration, darcy_speed):
    """n_d (1/s) of deposition law 1, 2 or 3 (0 for none); ``coefficient`` lambda_d (1/m; s/m^2 for law 3)."""
    if law == 0 or concentration <= 0.0:
        return 0.0
    if law == 1:
        return coefficient * concentration * darcy_speed
    if law == 2:
        return coefficient * (1.0 - porosity) * concentration * darcy_speed
    return coefficient * (1.0 - porosity) * concentration * darcy_speed * darcy_speed


@serial
def erosion_active(gradient, saturation, critical_gradient, saturation_threshold):
    """The gate: erosion only where |grad H| > i_c and S_r >= the threshold."""
    return gradient > critical_gradient and saturation >= saturation_threshold


@serial
def porosity_rate(exchange):
    """Eq. 19 on rigid soil: d phi / dt = n_ex (1/s)."""
    return exchange


@serial
def fines_content_rate(exchange, porosity, fines_content):
    """Eq. 20: d fc / dt = (fc - 1) n_ex / (1 - phi) (1/s)."""
    return (fines_content - 1.0) * exchange / (1.0 - porosity)


def law_code(table, name, key):
    """The code of a law by name, with an error naming ``key`` and the value."""
    if name not in table:
        raise ValueError(f"{key} = {name!r}: use one of {', '.join(table)}")
    return table[name]
