"""Actuator: saturation in command space and the command gain, (2), (27), (34).

:class:`Actuator` holds :math:`K` and :math:`u^{max}` and evaluates them on request;
the simulator's step applies them in its compiled kernel,
:func:`tsctl.simulation.kernels.actuate`, which the tests check against these methods.
"""

from __future__ import annotations

import numpy as np


class Actuator:
    """:math:`\\tau = K\\,\\mathrm{sat}(u)`, with :math:`|\\mathrm{sat}(u)_i| \\le u_i^{max}`.

    Parameters
    ----------
    command_gain:
        :math:`K` diagonal [N·m per command unit] (27).
    command_limit:
        :math:`u^{max}` [command unit] (34).
    """

    def __init__(self, command_gain: np.ndarray, command_limit: np.ndarray) -> None:
        self.gain = np.ascontiguousarray(command_gain, dtype=float)
        self.limit = np.ascontiguousarray(command_limit, dtype=float)
        self._lower = -self.limit

    def saturate(self, u: np.ndarray) -> np.ndarray:
        """The command the amplifier can deliver, :math:`\\mathrm{sat}(u)`."""
        return np.minimum(np.maximum(u, self._lower), self.limit)

    def torque(self, u_applied: np.ndarray) -> np.ndarray:
        """Joint torque :math:`K u` [N·m] of an applied command."""
        return self.gain * u_applied
