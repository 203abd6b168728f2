"""A Franka arm through libfranka (``pylibfranka``, the extra ``tsctl[franka]``).

:func:`connect` opens a :class:`FrankaArm`: the robot, its model (for the gravity the
robot adds) and the torque control. This is the only module that imports pylibfranka,
and it does so when called, so that ``import tsctl.hardware`` works without it.

What libfranka does that the loop relies on (checked against libfranka 0.21.3 and the
franky-sim server, ``docs/hardware.md``):

- the arm adds its own gravity model to the command, so the loop sends
  :math:`\\tau - g` (:attr:`FrankaArm.gravity`);
- ``readOnce`` blocks until the next 1 ms state and returns the robot time since the
  last one (missed periods show as a longer one); it holds the GIL while it waits;
- every exception derives from ``RuntimeError``, not from ``FrankaException``;
- only one client may control a robot; a second connection waits for the first.
"""

from __future__ import annotations

import importlib
from typing import Any

import numpy as np

from ..exceptions import MissingExtra, RobotError

GRAVITY_VECTOR = (0.0, 0.0, -9.81)  # [m/s²] libfranka's O_ddP_O of an arm at rest
REALTIME = ("enforce", "ignore")
"""libfranka's real-time check: ``enforce`` refuses a kernel without real-time
scheduling (what a real arm needs); ``ignore`` runs anyway (a simulator, a first test)."""


def pylibfranka() -> Any:
    """The ``pylibfranka`` module, or :class:`~tsctl.exceptions.MissingExtra` naming ``franka``."""
    try:
        return importlib.import_module("pylibfranka")
    except ImportError as error:
        raise MissingExtra("pylibfranka", "franka") from error


def franka_errors(pf: Any) -> dict[str, type]:
    """The exception classes of libfranka by the kind of stop they cause (:class:`RunStopped`)."""
    return {"network": pf.NetworkException, "control": pf.ControlException,
            "command": pf.CommandException, "operation": pf.InvalidOperationException}


class FrankaArm:
    """A connected Franka arm: state, the gravity it adds, and its torque control.

    Parameters
    ----------
    host:
        The arm's address (the FCI address set in Desk; a real arm is often
        ``172.16.0.2``). tsctl contacts nothing by default: the address is always given.
    realtime:
        ``"enforce"`` (default, a real arm) or ``"ignore"`` (:data:`REALTIME`).
    """

    def __init__(self, host: str, realtime: str = "enforce") -> None:
        if realtime not in REALTIME:
            raise RobotError(f"realtime must be one of {', '.join(REALTIME)}, got {realtime!r}")
        pf = self.pf = pylibfranka()
        self.host = host
        config = pf.RealtimeConfig.kEnforce if realtime == "enforce" else \
            pf.RealtimeConfig.kIgnore
        try:
            self.robot = pf.Robot(host, config)
            self.model = self.robot.load_model()
        except pf.RealtimeException as error:
            raise RobotError(f"{error} Run on a real-time (PREEMPT_RT) kernel, or pass "
                             "--realtime ignore for a simulator (docs/hardware.md)") from None
        except RuntimeError as error:  # NetworkException and the others
            raise RobotError(f"cannot connect to the robot at {host}: {error} (check the "
                             "address, the network and that FCI is enabled in Desk)") from None
        self.version = str(getattr(pf, "__version__", "?"))
        self._fix_gravity = False
        self.errors = franka_errors(pf)

    def read(self) -> Any:
        """One state, outside a control (``Robot.read_once``)."""
        try:
            state = self.robot.read_once()
        except RuntimeError as error:
            raise RobotError(f"cannot read the robot's state at {self.host}: {error}") from None
        # libfranka's O_ddP_O is the gravity vector of an arm at rest; a simulator may
        # leave it 0, and then Model.gravity would be 0: the vector an arm reports is used
        self._fix_gravity = not any(state.O_ddP_O)
        return state

    def gravity(self, state: Any) -> list[float]:
        """The gravity torque the robot adds to the command at ``state`` [N·m] (7 values).

        libfranka's ``Model.gravity``: the robot's own model, its end-effector and load
        (``m_total``, ``F_x_Ctotal``) included.
        """
        if self._fix_gravity:
            state.O_ddP_O = GRAVITY_VECTOR
        return self.model.gravity(state)  # type: ignore[no-any-return]

    def start_torque_control(self) -> Any:
        """Start the 1 kHz torque loop: the ``ActiveControlBase`` of libfranka."""
        try:
            return self.robot.start_torque_control()
        except RuntimeError as error:
            raise RobotError(f"the robot at {self.host} refused torque control: {error}"
                             ) from None

    def torques(self, values: np.ndarray, finished: bool = False) -> Any:
        """The ``Torques`` command of libfranka: ``values`` [N·m]; ``finished`` ends the motion."""
        command = self.pf.Torques(values.tolist())
        if finished:
            command.motion_finished = True
        return command

    def close(self) -> None:
        """Release the connection (another client may connect afterwards)."""
        self.robot = self.model = None


def connect(host: str, realtime: str = "enforce") -> FrankaArm:
    """Connect to the Franka arm at ``host`` (:class:`FrankaArm`)."""
    return FrankaArm(host, realtime)
