"""Compiled arithmetic of the MuJoCo plant's step (numba): before and after ``mj_step``.

:func:`drive` turns the command into the torque MuJoCo applies, in one pass, and
:func:`read_state` copies the new state out of MuJoCo's arrays and screens it, so that
a step is one compiled call, ``mj_step`` (``substeps`` times, in C), one compiled call,
without a Python loop or an allocation.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..kernels import saturate

# Rows of the plant's constants, one (ROWS, n) array: u_max, K, the model's torque
# bounds, the constant torque added (the asymmetric part of Coulomb friction), |q̇| bound.
LIMIT, GAIN, LOW, HIGH, OFFSET, BOUND = range(6)
ROWS = 6
STEP_OK, STEP_BAD = 0, 1


@njit(cache=True)
def drive(u: np.ndarray, plant: np.ndarray, vadr: np.ndarray, qfrc: np.ndarray,
          u_applied: np.ndarray) -> int:
    r"""Write :math:`\tau = K\,\mathrm{sat}(u)`, within the model's bounds, to ``qfrc``.

    ``qfrc``: MuJoCo's ``qfrc_applied``; joint ``i`` is its entry ``vadr[i]``, which
    gets :math:`\tau_i` clipped to ``[plant[LOW, i], plant[HIGH, i]]`` plus
    ``plant[OFFSET, i]``. ``u_applied`` gets the command that torque is,
    :math:`\tau_i / K_i`. Returns :data:`STEP_BAD` if a command is NaN (MuJoCo would
    apply no force for it, silently), else :data:`STEP_OK`.
    """
    state = STEP_OK
    for i in range(u.shape[0]):
        gain = plant[GAIN, i]
        tau = gain * saturate(u[i], plant[LIMIT, i])
        if tau > plant[HIGH, i]:
            tau = plant[HIGH, i]
        elif tau < plant[LOW, i]:
            tau = plant[LOW, i]
        u_applied[i] = tau / gain
        qfrc[vadr[i]] = tau + plant[OFFSET, i]
        if tau != tau:  # NaN
            state = STEP_BAD
    return state


@njit(cache=True)
def read_state(qpos: np.ndarray, qvel: np.ndarray, qadr: np.ndarray, vadr: np.ndarray,
               plant: np.ndarray, q_next: np.ndarray, v_next: np.ndarray) -> int:
    """Copy the joints' ``qpos``, ``qvel`` out; :data:`STEP_BAD` if not finite or too fast."""
    state = STEP_OK
    for i in range(q_next.shape[0]):
        qi, vi = qpos[qadr[i]], qvel[vadr[i]]
        q_next[i], v_next[i] = qi, vi
        if not (abs(vi) <= plant[BOUND, i] and abs(qi) < np.inf):  # False for NaN too
            state = STEP_BAD
    return state
