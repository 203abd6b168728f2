r"""The measurement chain between plant and controller, and the command path back.

What a controller on real hardware sees is not the plant's :math:`q, \dot q`:

.. math::

    q_m[k] = \Delta\,\mathrm{round}\!\left(\frac{q[k - d] + w[k - d]}{\Delta}\right),
    \qquad \Delta = \frac{2\pi}{N}\ \text{(revolute)},\ \frac{1}{N}\ \text{(prismatic)}

with :math:`N` encoder counts per revolution (quadrature included) [counts/rev] or per
metre, :math:`w` seeded Gaussian position noise of standard deviation ``noise`` [rad],
added before the count (so :math:`q_m` stays a whole number of counts) and :math:`d`
whole periods of delay. The velocity the controller receives is an estimate from
:math:`q_m`, never the plant's :math:`\dot q`:

* ``difference``: backward difference :math:`(q_m[k] - q_m[k-1])/\Delta t` through
  ``filter_order`` (1 or 2) cascaded first-order low-passes at ``cutoff``
  :math:`f_c` [Hz], each :math:`y \mathrel{+}= \alpha (x - y)`,
  :math:`\alpha = 1 - e^{-2\pi f_c \Delta t}` (the exact discretisation of
  :math:`\tau\dot y = x - y`, :math:`\tau = 1/(2\pi f_c)`). At a constant speed the
  estimate converges to it with time constant :math:`\tau` per stage, within 1 % after
  :math:`5\tau` per stage (``settling_time``); while the speed ramps it lags by about
  :math:`\Delta t/2` (the difference) plus ``filter_order`` :math:`\cdot\tau`.
* ``observer``: a kinematic (alpha-beta) observer of the double integrator
  :math:`\ddot q = 0`, prediction :math:`\hat q^- = \hat q + \Delta t\,\hat v`,
  innovation :math:`\rho = q_m - \hat q^-`, :math:`\hat q = \hat q^- + \alpha\rho`,
  :math:`\hat v \mathrel{+}= (\beta/\Delta t)\rho`, with both poles at
  :math:`p = e^{-2\pi f_c\Delta t}`: :math:`\alpha = 1 - p^2`, :math:`\beta = (1-p)^2`.

The command path: a D/A converter of ``dac_bits`` over :math:`\pm` ``dac_range``
[command unit] (LSB :math:`2R/2^B`, round to nearest, clipped to the range and to
:math:`u^{max}`), then optionally a first-order actuator lag of time constant ``lag``
[s] (current-loop bandwidth :math:`1/(2\pi\,\mathrm{lag})`). The lag's state
:math:`y` follows :math:`\mathrm{lag}\,\dot y = u - y` exactly over each period; the
plant receives the mean of :math:`y` over the period,
:math:`u + (y_0 - u)\,(\mathrm{lag}/\Delta t)(1 - e^{-\Delta t/\mathrm{lag}})`.

Both are off by default (:func:`tsctl.simulate` with ``sensing=None``). Sources: the
paper's arm read quadrature encoders with a Sensoray 626 at 1 kHz and sent commands
through its D/A channels (section 5); ``docs/simulation.md``, ``docs/citedi_arm.md``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numba import njit

from ..exceptions import ConfigError
from ..robot.limits import per_joint
from ..run_size import MAX_STEPS, check_count

VELOCITY_ESTIMATORS = ("difference", "observer")
SETTLING_CONSTANTS = 5.0  # [-] time constants per stage counted as settled (e^-5 < 1 %)


@dataclass(frozen=True)
class Sensing:
    """What the controller measures and how its command reaches the motors.

    Parameters
    ----------
    encoder_counts:
        Counts per revolution, quadrature included (per metre for a prismatic joint),
        one for all joints or one per joint; ``None``: positions not quantised.
    velocity:
        ``"difference"`` (backward difference and low-pass) or ``"observer"``.
    cutoff:
        :math:`f_c` [Hz] of the low-pass, or the observer's bandwidth; ``None``: no
        low-pass (the raw difference; the observer needs a cut-off). Below the Nyquist
        rate :math:`\\text{rate}/2`.
    filter_order:
        Cascaded first-order stages of the low-pass, 1 or 2.
    noise:
        Standard deviation of the position noise [rad or m], seeded by ``seed``.
    seed:
        Seed of the noise generator.
    delay:
        Measurement delay in control periods, a whole number >= 0.
    dac_bits, dac_range:
        D/A resolution [bits] and its range :math:`\\pm R` [command unit] (one value or
        one per joint; default :math:`u^{max}`); ``dac_bits=None``: no D/A.
    lag:
        First-order actuator time constant [s], ``None``: none.
    """

    encoder_counts: float | tuple[float, ...] | None = None
    velocity: str = "difference"
    cutoff: float | None = None
    filter_order: int = 1
    noise: float = 0.0
    seed: int = 0
    delay: float = 0
    dac_bits: int | None = None
    dac_range: float | tuple[float, ...] | None = None
    lag: float | None = None

    def __post_init__(self) -> None:
        """Check the fields that do not depend on the robot or the rate (one-line errors)."""
        if self.encoder_counts is not None:
            counts = np.array(self.encoder_counts, dtype=float).reshape(-1)
            if not np.all(np.isfinite(counts) & (counts > 0)):
                raise ConfigError(f"encoder counts must be > 0, got {counts.tolist()}")
        if self.velocity not in VELOCITY_ESTIMATORS:
            raise ConfigError(f"velocity estimator must be one of {VELOCITY_ESTIMATORS}, got "
                              f"{self.velocity!r}")
        if self.cutoff is not None and not (math.isfinite(self.cutoff) and self.cutoff > 0):
            raise ConfigError(f"filter cut-off must be a finite number > 0 Hz, got "
                              f"{self.cutoff!r}")
        if self.velocity == "observer" and self.cutoff is None:
            raise ConfigError("the observer needs a bandwidth: give a cut-off [Hz]")
        if self.filter_order not in (1, 2):
            raise ConfigError(f"filter order must be 1 or 2, got {self.filter_order!r}")
        if not (math.isfinite(self.noise) and self.noise >= 0):
            raise ConfigError(f"position noise must be a finite number >= 0, got {self.noise!r}")
        if not (isinstance(self.delay, (int, float)) and math.isfinite(self.delay)
                and self.delay >= 0 and float(self.delay).is_integer()):
            raise ConfigError(f"measurement delay must be a whole number of periods >= 0, got "
                              f"{self.delay!r}")
        check_count("the measurement delay --delay (sensing.delay)", self.delay, MAX_STEPS,
                    "a delay longer than any run the control loop can hold")
        if self.dac_bits is not None and not (isinstance(self.dac_bits, int)
                                              and 1 <= self.dac_bits <= 32):
            raise ConfigError(f"D/A bits must be an integer in [1, 32], got {self.dac_bits!r}")
        if self.lag is not None and not (math.isfinite(self.lag) and self.lag > 0):
            raise ConfigError(f"actuator lag must be a finite number > 0 s, got {self.lag!r}")

    @property
    def measures(self) -> bool:
        """Whether the controller sees measured, not true, positions and velocities."""
        return (self.encoder_counts is not None or self.noise > 0 or self.delay > 0
                or self.cutoff is not None or self.velocity == "observer")

    @property
    def drives(self) -> bool:
        """Whether the command passes a D/A converter or an actuator lag."""
        return self.dac_bits is not None or self.lag is not None

    def check_rate(self, rate: float) -> None:
        """Raise :class:`~tsctl.ConfigError` if the cut-off is not below ``rate / 2``.

        Parameters
        ----------
        rate:
            Control rate [Hz].
        """
        if self.cutoff is not None and self.cutoff >= rate / 2.0:
            raise ConfigError(f"filter cut-off {self.cutoff:g} Hz is not below the Nyquist "
                              f"rate {rate / 2.0:g} Hz of the {rate:g} Hz control loop")

    def settling_time(self) -> float:
        """Time [s] after which the velocity estimate of a ramp has settled.

        :data:`SETTLING_CONSTANTS` time constants :math:`1/(2\\pi f_c)` per stage
        (two poles for the observer); 0 without a filter.
        """
        if self.cutoff is None:
            return 0.0
        stages = 2 if self.velocity == "observer" else self.filter_order
        return SETTLING_CONSTANTS * stages / (2.0 * math.pi * self.cutoff)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready dictionary of the fields."""
        out = asdict(self)
        for key in ("encoder_counts", "dac_range"):
            if isinstance(out[key], (tuple, list)):
                out[key] = [float(x) for x in out[key]]
        return out


def count_size(sensing: Sensing, robot) -> np.ndarray:  # type: ignore[no-untyped-def]
    """:math:`\\Delta` per joint [rad or m]: :math:`2\\pi/N` revolute, :math:`1/N` prismatic.

    Zero where positions are not quantised.
    """
    counts = per_joint(sensing.encoder_counts, robot.dof, "encoder counts")
    if counts is None:
        return np.zeros(robot.dof)
    model = robot.model
    size = np.empty(robot.dof)
    for j in range(1, model.njoints):
        joint = model.joints[j]
        prismatic = joint.shortname().removeprefix("JointModel").startswith("P")
        i = joint.idx_v
        size[i] = (1.0 if prismatic else 2.0 * math.pi) / counts[i]
    return size


@njit(cache=True)
def measure_step(q: np.ndarray, noise: np.ndarray, count: np.ndarray, ring: np.ndarray,
                 head: np.ndarray, est: np.ndarray, params: np.ndarray, q_out: np.ndarray,
                 v_out: np.ndarray) -> None:
    """One period of the measurement chain (module docstring), compiled.

    ``ring`` ``(d + 1, n)`` holds the last counts, ``head[0]`` the slot written now;
    ``est`` ``(3, n)``: previous sample and the two filter stages (difference), or
    :math:`\\hat q, \\hat v` (observer). ``params = [mode, α, β, order, Δt]``, mode 0
    difference, 1 observer. Writes the delayed measurement ``q_out`` and the velocity
    estimate ``v_out``.
    """
    n = q.shape[0]
    k = head[0]
    d1 = ring.shape[0]
    for i in range(n):
        x = q[i] + noise[i]
        c = count[i]
        if c > 0.0:
            x = c * np.rint(x / c)  # a whole number of counts
        ring[k, i] = x
    k_old = (k + 1) % d1  # the sample written d periods ago
    head[0] = k_old
    mode, alpha, beta, order, dt = params[0], params[1], params[2], params[3], params[4]
    for i in range(n):
        y = ring[k_old, i]
        q_out[i] = y
        if mode == 0.0:
            raw = (y - est[0, i]) / dt  # backward difference
            est[0, i] = y
            est[1, i] += alpha * (raw - est[1, i])
            if order == 2.0:
                est[2, i] += alpha * (est[1, i] - est[2, i])
                v_out[i] = est[2, i]
            else:
                v_out[i] = est[1, i]
        else:
            pred = est[0, i] + dt * est[1, i]
            rho = y - pred
            est[0, i] = pred + alpha * rho
            est[1, i] += beta / dt * rho
            v_out[i] = est[1, i]


@njit(cache=True)
def drive_step(u: np.ndarray, lsb: np.ndarray, top: np.ndarray, lag_state: np.ndarray,
               decay: float, mean: float, lagged: bool, out: np.ndarray) -> None:
    """D/A conversion and actuator lag of one period (module docstring), compiled.

    ``lsb`` 0 means no D/A; ``top`` is :math:`\\min(R, u^{max})`. With ``lagged``,
    ``lag_state`` :math:`y` advances by ``decay`` :math:`= e^{-\\Delta t/\\mathrm{lag}}`
    and ``out`` is its mean over the period (``mean`` :math:`= (\\mathrm{lag}/\\Delta t)
    (1 - e^{-\\Delta t/\\mathrm{lag}})`).
    """
    for i in range(u.shape[0]):
        x = u[i]
        if lsb[i] > 0.0:
            x = lsb[i] * np.rint(x / lsb[i])
        if x > top[i]:
            x = top[i]
        elif x < -top[i]:
            x = -top[i]
        if lagged:
            y0 = lag_state[i]
            out[i] = x + (y0 - x) * mean
            lag_state[i] = x + (y0 - x) * decay
        else:
            out[i] = x


class Measurement:
    """The measurement chain of one run: call it once per period with the plant's ``q``.

    ``measure(q)`` returns new arrays ``(q_m, v_hat)``. Built by :func:`tsctl.simulate`.
    """

    def __init__(self, sensing: Sensing, robot, rate: float, steps: int,  # type: ignore[no-untyped-def]
                 q0: np.ndarray, v0: np.ndarray) -> None:
        sensing.check_rate(rate)
        n, dt = robot.dof, 1.0 / rate
        self.count = count_size(sensing, robot)
        rng = np.random.default_rng(sensing.seed)
        self._noise = (rng.normal(0.0, sensing.noise, (steps, n)) if sensing.noise > 0
                       else np.zeros((1, n)))
        self._noisy = sensing.noise > 0
        self._k = 0
        quantised = self.count > 0
        q_first = np.where(quantised, self.count * np.rint(q0 / np.where(quantised,
                                                                        self.count, 1.0)), q0)
        self._ring = np.tile(q_first, (int(sensing.delay) + 1, 1))
        self._head = np.zeros(1, dtype=np.int64)
        observer = sensing.velocity == "observer"
        self._est = np.vstack((q_first, v0, v0)).astype(float)
        alpha, beta = 1.0, 0.0
        if sensing.cutoff is not None:
            p = math.exp(-2.0 * math.pi * sensing.cutoff * dt)
            alpha, beta = (1.0 - p * p, (1.0 - p) ** 2) if observer else (1.0 - p, 0.0)
        self._params = np.array([1.0 if observer else 0.0, alpha, beta,
                                 float(sensing.filter_order), dt])

    def __call__(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Measured position and estimated velocity for this period (new arrays)."""
        n = q.shape[0]
        q_out, v_out = np.empty(n), np.empty(n)
        noise = self._noise[self._k] if self._noisy else self._noise[0]
        self._k += 1
        measure_step(q, noise, self.count, self._ring, self._head, self._est, self._params,
                     q_out, v_out)
        return q_out, v_out


class Drive:
    """D/A converter and actuator lag of one run: ``drive(u)`` is what the amplifier applies."""

    def __init__(self, sensing: Sensing, robot, rate: float) -> None:  # type: ignore[no-untyped-def]
        n, dt = robot.dof, 1.0 / rate
        limit = np.asarray(robot.command_limit, dtype=float)
        span = per_joint(sensing.dac_range, n, "D/A range")
        span = limit.copy() if span is None else span
        self.lsb = (2.0 * span / 2.0**sensing.dac_bits if sensing.dac_bits is not None
                    else np.zeros(n))
        self.top = np.minimum(span, limit)
        self._lagged = sensing.lag is not None
        tau = sensing.lag if sensing.lag is not None else 1.0
        self._decay = math.exp(-dt / tau)
        self._mean = tau / dt * (1.0 - self._decay)
        self._state = np.zeros(n)

    def __call__(self, u: np.ndarray) -> np.ndarray:
        """The command delivered over this period [command unit] (a new array)."""
        out = np.empty(u.shape[0])
        drive_step(np.asarray(u, dtype=float), self.lsb, self.top, self._state, self._decay,
                   self._mean, self._lagged, out)
        return out


REALISTIC = {"velocity": "difference", "cutoff": 50.0, "filter_order": 1, "delay": 1,
             "dac_bits": 14}
"""The ``realistic`` preset besides the robot's encoder: one period of delay, backward
difference through a 50 Hz first-order low-pass, a 14-bit D/A (the Sensoray 626's
analog outputs, ±10 V for a robot commanded in volts; else over :math:`\\pm u^{max}`).
See ``docs/citedi_arm.md``."""
SENSING_PRESETS = ("ideal", "realistic")
DAC_VOLTS = 10.0  # [V] output range of the Sensoray 626 D/A channels


def sensing_preset(name: str, robot, **overrides: object) -> Sensing | None:  # type: ignore[no-untyped-def]
    """The named measurement chain for ``robot``: ``ideal`` (``None``) or ``realistic``.

    ``realistic`` needs the robot's encoder counts (sidecar key ``encoder_counts``,
    :attr:`tsctl.Robot.encoder_counts`) unless ``encoder_counts`` is among
    ``overrides``, which replace fields of the preset.

    Parameters
    ----------
    name:
        A preset of :data:`SENSING_PRESETS`.
    robot:
        The (estimated) :class:`tsctl.Robot`: its encoder counts and command unit (a
        robot commanded in volts gets a D/A range in volts).
    **overrides:
        Fields of :class:`Sensing` that replace the preset's (with ``ideal``: a chain of
        these fields alone).
    """
    if name not in SENSING_PRESETS:
        raise ConfigError(f"unknown sensing preset {name!r}; choose one of "
                          f"{', '.join(SENSING_PRESETS)}")
    if name == "ideal":
        return Sensing(**overrides) if overrides else None  # type: ignore[arg-type]
    fields: dict[str, object] = dict(REALISTIC)
    if robot.command_unit == "V":
        fields["dac_range"] = DAC_VOLTS
    counts = robot.encoder_counts
    if "encoder_counts" not in overrides:
        if counts is None or not all(c > 0 for c in counts):
            raise ConfigError(f"the realistic sensing preset needs the encoder counts of every "
                              f"joint of {robot.name}: set encoder_counts in its sidecar or "
                              "give --encoder-counts")
        fields["encoder_counts"] = tuple(counts)
    fields.update(overrides)
    return Sensing(**fields)  # type: ignore[arg-type]
