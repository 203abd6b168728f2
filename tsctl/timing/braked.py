r"""A timing law brought to rest: the stop of a run on its path.

:class:`Braked` slows any timing law down to rest by warping its time. From the braking
time :math:`t_b` on it follows :math:`s(\phi(t))`, where the warped time :math:`\phi`
slows from the speed of the clock to a stop over :math:`T` seconds:

.. math::

    \dot\phi = 1 - (3\tau^2 - 2\tau^3), \quad \tau = \frac{t - t_b}{T} \in [0, 1], \qquad
    \phi = t_b + T\left(\tau - \tau^3 + \tfrac{\tau^4}{2}\right)

so that :math:`\dot\phi` and :math:`\ddot\phi` are continuous (:math:`\ddot\phi = 0` at
both ends) and the path speed :math:`\dot s(\phi)\dot\phi` goes to 0 with a continuous
:math:`\ddot s`: the command a controller computes on the braked law has no jump, so no
torque step. The law ends at :math:`t_b + T`, at :math:`s(t_b + T/2)`, and holds it at rest.
"""

from __future__ import annotations

import math

from ..exceptions import ConfigError
from .timing_law import TimingLaw


class Braked(TimingLaw):
    """``base`` until ``t_brake`` [s], then slowed to rest over ``duration`` [s].

    Parameters
    ----------
    base:
        The timing law being followed.
    t_brake:
        :math:`t_b`, when braking starts [s]; ``base`` is followed unchanged before.
    duration:
        :math:`T > 0` [s]; the path speed reaches 0 at :math:`t_b + T`. The largest path
        deceleration is :math:`1.5\\,\\dot s(t_b)/T` (plus what ``base`` itself does).
    """

    def __init__(self, base: TimingLaw, t_brake: float, duration: float) -> None:
        if not (math.isfinite(t_brake) and t_brake >= 0):
            raise ConfigError(f"the braking time must be a finite time >= 0 s, got {t_brake!r}")
        if not (math.isfinite(duration) and duration > 0):
            raise ConfigError(f"the stop time must be a finite number > 0 s, got {duration!r}")
        self.base, self.t_brake, self.duration = base, float(t_brake), float(duration)
        self.s_start = base.s_start
        self.t_end = min(base.t_end, self.t_brake + self.duration)
        self.s_end = base.evaluate(self.t_brake + 0.5 * self.duration)[0] \
            if base.t_end > self.t_brake else base.s_end

    def warp(self, t: float) -> tuple[float, float, float]:
        r""":math:`(\phi, \dot\phi, \ddot\phi)` at time ``t``: the warped time [s, -, 1/s].

        Parameters
        ----------
        t:
            Time [s].
        """
        if t <= self.t_brake:
            return t, 1.0, 0.0
        T = self.duration
        x = min((t - self.t_brake) / T, 1.0)
        phi = self.t_brake + T * (x - x**3 + 0.5 * x**4)
        return phi, 1.0 - x * x * (3.0 - 2.0 * x), -6.0 * x * (1.0 - x) / T

    def evaluate(self, t: float) -> tuple[float, float, float]:
        """Return :math:`(s, \\dot s, \\ddot s)` of the braked law.

        Parameters
        ----------
        t:
            Time [s].
        """
        phi, dphi, ddphi = self.warp(t)
        s, ds, dds = self.base.evaluate(phi)
        return s, ds * dphi, dds * dphi * dphi + ds * ddphi
