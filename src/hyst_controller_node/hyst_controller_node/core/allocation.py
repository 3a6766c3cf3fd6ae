"""Bias plus differential split of a net force over two opposing actuators.

Actuator 1 pulls in +x, actuator 2 in -x, and each can only pull
(``F1, F2 >= 0``). For ``|F_d| <= 2 F0`` both carry the bias ``F0`` and share
the demand: ``F1 = F0 + F_d/2``, ``F2 = F0 - F_d/2``. Beyond that the actuator
that would go negative is switched off and the other carries all of it. The
split is continuous and always gives ``F1 - F2 = F_d``.
"""

from __future__ import annotations

from hyst_common.jit import kernel


@kernel
def split_force(f_d: float, f_bias: float) -> tuple[float, float]:
    """Split a net force demand into two non-negative actuator forces.

    Parameters
    ----------
    f_d : float
        Net force demand along +x [N].
    f_bias : float
        Bias force ``F0`` of each actuator [N], ``>= 0``.

    Returns
    -------
    f1, f2 : float
        Force demands of actuator 1 (+x) and actuator 2 (-x) [N].
    """
    half = 0.5 * f_d
    if half > f_bias:
        return f_d, 0.0
    if -half > f_bias:
        return 0.0, -f_d
    return f_bias + half, f_bias - half
