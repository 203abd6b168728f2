"""The MuJoCo plant engine against the Pinocchio one: same URDF, first order in the step."""

import numpy as np
import pinocchio as pin
import pytest

pytest.importorskip("mujoco")

from scenarios import circle_for, robot  # noqa: E402

from tsctl import simulate  # noqa: E402
from tsctl.control import TimeScalingController, TrackingGains  # noqa: E402
from tsctl.exceptions import ConfigError, ControllerDiverged, SimulationDiverged  # noqa: E402
from tsctl.model_error import ModelError, estimated, make_plant_engine  # noqa: E402
from tsctl.simulation import Simulator  # noqa: E402
from tsctl.simulation.mujoco_engine import urdf_plant  # noqa: E402

CASES = [("citedi_2dof", (0, 1)), ("ur5", (1, 3)), ("panda", (1, 3))]
SUBSTEPS = (1, 2, 4)
FINE = 64  # substeps of the reference
EXCITATIONS = 6  # seeded open-loop torque profiles per robot


def open_loop(engine, r, seed, duration=0.5):
    """The joint values over ``duration`` s under gravity held at q(0) plus a seeded sine [rad].

    Amplitude :math:`a M_{ii}(q_0)` with :math:`a` of 1-4 rad/s², 0.5-2 Hz, random
    phases: on the paper arm the joints stick and slip on its Coulomb friction.
    """
    rng = np.random.default_rng(seed)
    frequency = rng.uniform(0.5, 2.0)
    data = r.model.createData()
    amplitude = rng.uniform(1.0, 4.0) * np.diag(pin.crba(r.model, data, r.pin_q(r.q_initial)))
    phase = rng.uniform(0.0, 2 * np.pi, r.dof)
    g = pin.computeGeneralizedGravity(r.model, data, r.pin_q(r.q_initial))
    engine.reset(r.q_initial, np.zeros(r.dof))
    steps = int(duration * engine.rate)
    out = np.empty((steps, r.dof))
    for k in range(steps):
        t = k * engine.dt
        tau = g + amplitude * np.sin(2 * np.pi * frequency * t + phase)
        out[k], _ = engine.step(tau / r.command_gain)
    return out


def closed_loop(engine, r, joints, duration=1.5):
    """The joint values of the time-scaling controller on a circle, until its first bound crossing.

    The estimate leaves Coulomb friction out (the plant keeps it): with it, a joint held
    by static friction is a discontinuity of the loop (test below).
    """
    est = estimated(r, ModelError(friction_scale=0.0))
    result = simulate(TimeScalingController(est, circle_for(r, joints, speed=3.0)), engine,
                      duration=duration)
    first = int(np.argmax(result.crossed)) if result.crossed.any() else len(result.t)
    return result.q[:first]


def ratios(runs):
    """Error ratios of h to h/2 against the fine reference, per engine, and of the gap.

    ``runs``: ``fine`` (q), ``pinocchio`` and ``mujoco`` (q per substep count). A gap at
    round-off (the engines' updates coincide without friction) has no ratio (``nan``).
    """
    reference = runs["fine"]
    out: dict[str, list[float]] = {"pinocchio": [], "mujoco": [], "gap": [], "excess": []}

    def error(a, b):
        n = min(len(a), len(b))
        return np.abs(a[:n] - b[:n]).max()

    for h in range(len(SUBSTEPS) - 1):
        for engine in ("pinocchio", "mujoco"):
            out[engine].append(error(runs[engine][h], reference)
                               / error(runs[engine][h + 1], reference))
        gaps = [error(runs["pinocchio"][k], runs["mujoco"][k]) for k in (h, h + 1)]
        out["gap"].append(gaps[0] / gaps[1] if gaps[0] > 1e-9 else np.nan)
        own = max(error(runs[e][h], reference) for e in ("pinocchio", "mujoco"))
        out["excess"].append(gaps[0] / own)  # the gap against the engines' own errors
    return out


def assert_first_order(name, all_ratios):
    """Halving the step halves each engine's error and the gap: median ratio in [1.7, 2.4].

    Each engine's error never grows when the step halves and shrinks at most 4-fold
    (single ratios in (1, 4): stick and release on Coulomb friction fall on the step
    grid, which scatters one run's error around C h), and the gap
    between the engines never exceeds twice their own error at that step.
    """
    for key in ("pinocchio", "mujoco", "gap"):
        values = np.array([x for r in all_ratios for x in r[key] if np.isfinite(x)])
        if key == "gap" and values.size == 0:
            continue  # the engines agree to round-off
        assert 1.7 < np.median(values) < 2.4, f"{name} {key}: ratios {values.round(2)}"
        if key != "gap":
            assert np.all((values > 1.0) & (values < 4.0)), f"{name} {key}: {values.round(2)}"
    excess = max(x for r in all_ratios for x in r["excess"])
    assert excess < 2.0, f"{name}: gap {excess:.2f} x the engines' own error"


def engines(r, substeps):
    return (Simulator(r, substeps=substeps),
            make_plant_engine(r, ModelError(plant_engine="mujoco"), substeps=substeps))


@pytest.mark.slow
@pytest.mark.parametrize("name, joints", CASES)
def test_open_loop_agrees_to_first_order(name, joints):
    """Open loop, same URDF: both engines converge to the fine reference at first order."""
    r = robot(name)
    found = []
    for seed in range(EXCITATIONS):
        runs = {"fine": open_loop(Simulator(r, substeps=FINE), r, seed), "pinocchio": [],
                "mujoco": []}
        for sub in SUBSTEPS:
            pin_engine, mj_engine = engines(r, sub)
            runs["pinocchio"].append(open_loop(pin_engine, r, seed))
            runs["mujoco"].append(open_loop(mj_engine, r, seed))
        found.append(ratios(runs))
    assert_first_order(name, found)


@pytest.mark.slow
@pytest.mark.parametrize("name, joints", CASES)
def test_closed_loop_agrees_to_first_order_before_the_first_crossing(name, joints):
    """Closed loop, same URDF, up to the first bound crossing: first order in the step."""
    r = robot(name)
    runs = {"fine": closed_loop(Simulator(r, substeps=FINE), r, joints),
            "pinocchio": [], "mujoco": []}
    for sub in SUBSTEPS:
        pin_engine, mj_engine = engines(r, sub)
        runs["pinocchio"].append(closed_loop(pin_engine, r, joints))
        runs["mujoco"].append(closed_loop(mj_engine, r, joints))
    assert min(len(x) for x in runs["mujoco"]) > 500, "crossed too early to compare"
    assert_first_order(name, [ratios(runs)])


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_frictionless_engines_agree_to_round_off(name):
    """Without friction MuJoCo's Euler (damping explicit) is tsctl's update, to round-off."""
    r = robot(name)
    for sub in (1, 3):
        pin_engine, mj_engine = engines(r, sub)
        gap = np.abs(open_loop(pin_engine, r, 0, 0.2) - open_loop(mj_engine, r, 0, 0.2)).max()
        assert gap < 1e-12, (name, sub, gap)


def test_frictionloss_creep_at_rest_shrinks_with_the_step():
    """A joint held by static friction creeps in MuJoCo (a soft constraint), at a speed ∝ h.

    Pinocchio's implicit Coulomb keeps it at rest exactly. A controller that compensates
    Coulomb friction by the sign of q̇ switches on that creep: why the closed-loop
    cross-check above leaves the estimate's Coulomb friction out.
    """
    r = robot("citedi_2dof")
    u = 0.5 * r.friction.coulomb_negative / r.command_gain  # inside the static band
    speeds = []
    for sub in (1, 2, 4):
        engine = urdf_plant(r, substeps=sub)
        engine.reset(r.q_initial, np.zeros(2))
        for _ in range(200):
            _, v = engine.step(-u)
        speeds.append(np.abs(v).max())
        pinocchio = Simulator(r, substeps=sub)
        pinocchio.reset(r.q_initial, np.zeros(2))
        for _ in range(200):
            _, v_pin = pinocchio.step(-u)
        assert np.all(v_pin == 0.0)
    assert 0 < speeds[0] < 1e-3
    assert 1.8 < speeds[0] / speeds[1] < 2.2 and 1.8 < speeds[1] / speeds[2] < 2.2, speeds


@pytest.mark.slow
def test_coulomb_compensation_switches_on_the_creep():
    """With the estimate's Coulomb compensation the engines part after the first stick.

    f̂_c(q̇) flips with the sign of the creep of a joint MuJoCo's soft frictionloss holds,
    where Pinocchio keeps q̇ = 0: with the paper's gains the gap is above 1e-2 rad at
    every step size.
    """
    r = robot("citedi_2dof")
    paper = TrackingGains(70.0, 3.5)  # (41)-(42)
    for sub in SUBSTEPS:
        runs = [simulate(TimeScalingController(r, circle_for(r, (0, 1), speed=3.0), paper),
                         engine, duration=1.5).q for engine in engines(r, sub)]
        assert np.abs(runs[0] - runs[1]).max() > 1e-2, sub


def test_step_holds_the_torque_for_the_period():
    """qfrc_applied holds K sat(u) over every substep; time advances one period per step."""
    r = robot("ur5")
    engine = make_plant_engine(r, ModelError(plant_engine="mujoco"), rate=500.0, substeps=3)
    assert engine.model.opt.timestep == pytest.approx(1 / 1500)
    u = np.linspace(-200, 200, 6)
    q_next, v_next, applied = np.empty(6), np.empty(6), np.empty(6)
    engine.step_into(u, q_next, v_next, applied)
    assert np.allclose(applied, np.clip(u, -r.command_limit, r.command_limit))
    assert np.allclose(engine.data.qfrc_applied, r.command_gain * applied)
    assert engine.data.time == pytest.approx(3 / 1500) and engine.t == pytest.approx(1 / 500)
    assert engine.q is q_next and engine.v is v_next and engine.u_applied is applied


def test_reset_sets_the_state_and_clears_the_data():
    r = robot("panda")
    engine = urdf_plant(r)
    engine.step(np.full(r.dof, 5.0))
    engine.reset(r.q_initial + 0.1, np.full(r.dof, 0.2))
    assert np.allclose(engine.q, r.q_initial + 0.1) and engine.data.time == 0.0
    assert np.all(engine.data.qfrc_applied == 0.0)
    with pytest.raises(ConfigError, match="7 positions"):
        engine.reset(np.zeros(3), np.zeros(7))


def test_divergence_is_reported_not_reset():
    """A NaN command or a runaway speed stops the run: MuJoCo's autoreset is off."""
    r = robot("ur5")
    engine = urdf_plant(r, velocity_bound=1.0)
    with pytest.raises(SimulationDiverged, match="speed"):
        for _ in range(1000):
            engine.step(np.full(6, 150.0))
    engine.reset(r.q_initial, np.zeros(6))
    with pytest.raises(SimulationDiverged, match="NaN"):
        engine.step(np.full(6, np.nan))


def test_a_controller_run_on_the_mujoco_plant_records_it():
    """A run of simulate on a MuJoCo engine: the result names the engine, file and limits."""
    r = robot("citedi_2dof")
    engine = make_plant_engine(r, ModelError(plant_engine="mujoco"))
    result = simulate(TimeScalingController(r, circle_for(r, (0, 1))), engine, duration=0.5)
    info = result.info["plant_model"]
    assert info["engine"] == "mujoco" and info["model"].endswith("citedi_2dof.urdf")
    assert result.info["substeps"] == 1
    with pytest.raises(ConfigError, match="steps at 500 Hz"):
        simulate(TimeScalingController(r, circle_for(r, (0, 1))),
                 make_plant_engine(r, ModelError(plant_engine="mujoco"), rate=500.0))


def test_a_diverging_controller_is_blamed_on_the_mujoco_plant_too():
    r = robot("citedi_2dof")

    class Wild(TimeScalingController):
        reads_back = True
        def step_into(self, t, q, v, u, q_ref, v_ref):  # type: ignore[no-untyped-def]
            super().step_into(t, q, v, u, q_ref, v_ref)
            if t > 0.1:
                u[:] = np.nan

    with pytest.raises(ControllerDiverged):
        simulate(Wild(r, circle_for(r, (0, 1))),
                 make_plant_engine(r, ModelError(plant_engine="mujoco")), duration=0.5)
