r"""The compiled part of the hardware loop: from the controller's command to the arm's.

:func:`shape_command` is the last line of defence between a controller and the arm,
one call per step:

1. :math:`\tau = \mathrm{sat}(K u;\ \tau^{max})`, the torque the controller asks for,
   within the torque limits (the actuator's saturation (34) of a simulated run);
2. :math:`\tau_c = \mathrm{sat}(\tau - g;\ \tau^{max})`, the gravity :math:`g` the arm
   adds taken out, within the limits the arm accepts for a command;
3. :math:`\tau_c = \mathrm{sat}(\tau_c;\ \tau_c^{-} - \Delta\tau^{max},\ \tau_c^{-} +
   \Delta\tau^{max})`, the change since the last command :math:`\tau_c^{-}` within the
   torque-rate limit, :math:`\Delta\tau^{max} = \dot\tau^{max}\Delta t`.

A joint whose torque any of the three changed is saturated at that step; one changed
by the third is rate-limited.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def shape_command(u: np.ndarray, gain: np.ndarray, tau_max: np.ndarray, g: np.ndarray,
                  last: np.ndarray, step_max: np.ndarray, command: np.ndarray,
                  saturated: np.ndarray, rate_limited: np.ndarray) -> bool:
    """Write the arm's command into ``command`` (module docstring); return whether it is finite.

    Parameters
    ----------
    u:
        The controller's command (n,) [command unit].
    gain:
        :math:`K` (n,) [N·m per command unit].
    tau_max:
        :math:`\\tau^{max}` (n,) [N·m].
    g:
        The gravity the arm adds (n,) [N·m].
    last:
        The last command sent (n,) [N·m].
    step_max:
        :math:`\\Delta\\tau^{max}` (n,) [N·m per step] (``inf``: no rate limit).
    command, saturated, rate_limited:
        Outputs (n,): the command [N·m], and the flags of the joints clipped.
    """
    finite = True
    for i in range(u.shape[0]):
        tau = gain[i] * u[i]
        if not (tau == tau) or abs(tau) == np.inf:  # NaN or inf: nothing is sent
            finite = False
            tau = 0.0
        limit = tau_max[i]
        sat = False
        if tau > limit:
            tau, sat = limit, True
        elif tau < -limit:
            tau, sat = -limit, True
        c = tau - g[i]
        if c > limit:
            c, sat = limit, True
        elif c < -limit:
            c, sat = -limit, True
        low, high = last[i] - step_max[i], last[i] + step_max[i]
        clipped = False
        if c > high:
            c, clipped = high, True
        elif c < low:
            c, clipped = low, True
        command[i] = c
        saturated[i] = sat or clipped
        rate_limited[i] = clipped
    return finite


@njit(cache=True, nogil=True)
def first_outside(q: np.ndarray, v: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                  v_max: np.ndarray) -> int:
    """The first joint outside its range or above its speed limit: its index, else -1.

    A joint is outside with :math:`q_i < q_i^{min}`, :math:`q_i > q_i^{max}` or
    :math:`|\\dot q_i| > \\dot q_i^{max}`; NaN counts as outside.
    """
    for i in range(q.shape[0]):
        if not (lower[i] <= q[i] <= upper[i] and abs(v[i]) <= v_max[i]):
            return i
    return -1
