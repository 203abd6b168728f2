"""Exceptions raised by tsctl.

Every error tsctl raises on bad input is a :class:`TsctlError`; the subclasses carry
the data a caller needs to fix the input (the joint, the valid names, the time).
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Sequence


class TsctlError(Exception):
    """Base class of every error raised by tsctl."""


class ConfigError(TsctlError, ValueError):
    """A parameter, gain, limit or scenario entry is invalid."""


class RobotNotFound(TsctlError, LookupError):
    """A robot specification is neither a URDF file nor a known robot name.

    Attributes
    ----------
    spec:
        The specification that was given.
    close:
        Known names close to ``spec``, best first.
    """

    def __init__(self, spec: str, known: Iterable[str]) -> None:
        self.spec = spec
        self.close = difflib.get_close_matches(spec, sorted(known), n=3, cutoff=0.5)
        hint = f" Did you mean {', '.join(self.close)}?" if self.close else ""
        super().__init__(
            f"unknown robot '{spec}': not a file and not a known robot name.{hint} "
            "Run 'tsctl robots' to list them, or give a path to a .urdf file."
        )


class URDFError(TsctlError):
    """A URDF file could not be read or describes no usable arm."""


class JointError(TsctlError, ValueError):
    """A joint is unknown, unsupported, or lacks data tsctl needs.

    Attributes
    ----------
    joint:
        Name of the offending joint.
    """

    def __init__(self, joint: str, message: str, valid: Sequence[str] | None = None) -> None:
        self.joint = joint
        self.valid = list(valid) if valid is not None else None
        if valid is not None:
            message += f" Valid joints: {', '.join(valid)}."
        super().__init__(message)


class PlantModelError(ConfigError):
    """A model file cannot be the true plant (an MJCF, or a URDF MuJoCo compiles).

    Attributes
    ----------
    path:
        The model file.
    joint:
        The joint at fault, if one is.
    """

    def __init__(self, path: object, message: str, joint: str | None = None) -> None:
        self.path = path
        self.joint = joint
        super().__init__(message)


class FrameNotFound(TsctlError, LookupError):
    """A frame name is not in the model; ``valid`` lists the frames that are."""

    def __init__(self, frame: str, valid: Sequence[str]) -> None:
        self.frame = frame
        self.valid = list(valid)
        close = difflib.get_close_matches(frame, self.valid, n=3, cutoff=0.5)
        hint = f" Did you mean {', '.join(close)}?" if close else ""
        shown = ", ".join(self.valid[:12]) + (f" and {len(self.valid) - 12} more"
                                               if len(self.valid) > 12 else "")
        super().__init__(f"frame '{frame}' is not in the model.{hint} Valid frames: {shown}.")


class PathError(TsctlError, ValueError):
    """A path or timing law violates an assumption of the method (4)-(6)."""


class PlanningError(PathError):
    """An offline planner found no torque-feasible timing for the path."""


class SimulationDiverged(TsctlError, RuntimeError):
    """The simulated plant produced NaN, inf or a velocity beyond its bound.

    Attributes
    ----------
    time:
        Simulation time [s] at which the divergence was detected.
    """

    def __init__(self, time: float, reason: str) -> None:
        self.time = time
        self.reason = reason
        super().__init__(f"simulation diverged at t = {time:.4f} s: {reason}")


class ControllerDiverged(SimulationDiverged):
    """A controller's own state or command left every sensible range (NaN, inf, huge).

    Raised where it happens, before the plant diverges, or in place of the plant's
    divergence it caused.

    Attributes
    ----------
    controller:
        Name of the controller.
    time:
        Simulation time [s] of the first step at which the controller went wrong.
    """

    def __init__(self, controller: str, time: float, reason: str) -> None:
        self.controller = controller
        SimulationDiverged.__init__(self, time, reason)
        self.args = (f"controller '{controller}' diverged at t = {time:.4f} s: {reason}",)

    def __str__(self) -> str:
        return str(self.args[0])


class MissingExtra(TsctlError, ImportError):
    """An optional dependency is not installed; the message names the extra."""

    def __init__(self, module: str, extra: str) -> None:
        self.module = module
        self.extra = extra
        super().__init__(
            f"{module} is not installed; install it with: pip install 'tsctl[{extra}]'"
        )


class RobotError(TsctlError, RuntimeError):
    """A robot (:mod:`tsctl.hardware`) could not be reached, or refused or lost the control.

    The message is libfranka's, with what tsctl was doing; for a connection refused or
    lost it says what to check (address, FCI, network).
    """


class StartRefused(ConfigError):
    """A run on a robot would not start safely; nothing moved (:mod:`tsctl.hardware`).

    The arm is away from the path's start, a limit of the scenario is beyond the arm's,
    or the robot is not ready; the message names the joint and the value, and the way out
    (``--approach``, a slower scenario, clearing the robot's errors).
    """


class RunStopped(TsctlError):
    """A run on a robot ended early; its recorded steps were written.

    Attributes
    ----------
    kind:
        ``"interrupted"`` (Ctrl-C, SIGTERM), ``"control"`` (the robot refused or aborted the
        motion: libfranka's ControlException), ``"network"`` (the connection was lost),
        ``"diverged"`` (the controller), ``"deadline"`` (too many missed periods),
        ``"limit"`` (a joint left the arm's range or speed limit).
    time:
        Time of the step at which the stop began [s].
    how:
        ``"path"``: brought to rest on its path by the controller; ``"robot"``: ended by
        the robot's own stop (the motion finished at once, or the robot's reflex).
    out:
        The results folder written, or ``None``.
    """

    def __init__(self, message: str, kind: str, time: float, how: str,
                 out: str | None = None) -> None:
        self.kind, self.time, self.how, self.out = kind, time, how, out
        super().__init__(message)

    @property
    def terminated(self) -> bool:
        """Whether SIGTERM stopped it (exit 143 on the command line; Ctrl-C: 130)."""
        return self.kind == "interrupted" and "(SIGTERM)" in str(self)


class ViewerError(TsctlError):
    """A written HTML animation does not render in a browser (see ``tsctl.viewer.browser``)."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the program is, so that it unwinds as on Ctrl-C.

    The command line exits with 143 on it, and with 130 on Ctrl-C (``docs/cli.md``).
    """


class SweepInterrupted(TsctlError):
    """A sweep stopped by Ctrl-C or SIGTERM (``terminated``); its finished rows are on disk.

    ``done`` rows of ``total`` are in ``table``; ``--resume`` completes the sweep.
    """

    def __init__(self, done: int, total: int, table: str, terminated: bool = False) -> None:
        self.done, self.total, self.table = done, total, table
        self.terminated = terminated
        stopped = "terminated" if terminated else "interrupted"
        super().__init__(f"sweep {stopped}: {done} of {total} runs in {table}; finish it "
                         "with --resume")


class AssumptionWarning(UserWarning):
    """A soft assumption of the method (e.g. (3)) does not hold; the run goes on."""


class PositionLimitWarning(UserWarning):
    """A joint of the plant left its URDF position range during a run."""


class DefaultPathWarning(UserWarning):
    """The default path of a robot does not do what it is for (reach the torque limits)."""


class MissingMeshWarning(UserWarning):
    """Some mesh files of a robot do not resolve; it is drawn with simple shapes."""
