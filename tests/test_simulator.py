import numpy as np
import pinocchio as pin
import pytest
from scenarios import robot

import tsctl
from tsctl.exceptions import ConfigError, SimulationDiverged
from tsctl.robot.friction import Friction
from tsctl.simulation import Simulator


def frictionless(name: str, gravity: bool = True) -> tsctl.Robot:
    r = robot(name)
    model = r.model.copy()
    if not gravity:
        model.gravity.linear[:] = 0.0
    return r.replace(model=model, friction=Friction.zero(r.dof))


def energy(r: tsctl.Robot, q: np.ndarray, v: np.ndarray) -> float:
    data = r.model.createData()
    pq = r.pin_q(q)
    return pin.computeKineticEnergy(r.model, data, pq, v) + \
        pin.computePotentialEnergy(r.model, data, pq)


def energy_error(name: str, substeps: int) -> float:
    """Max |E(t) - E(0)| over 10 s of free motion, relative to the max kinetic energy."""
    r = frictionless(name)
    sim = Simulator(r, rate=1000.0, substeps=substeps)
    q0 = r.q_initial + 0.3
    v0 = np.linspace(1.0, -1.0, r.dof)
    sim.reset(q0, v0)
    e0 = energy(r, q0, v0)
    zero = np.zeros(r.dof)
    data = r.model.createData()
    worst = kinetic = 0.0
    for _ in range(10000):
        q, v = sim.step(zero)
        worst = max(worst, abs(energy(r, q, v) - e0))
        kinetic = max(kinetic, pin.computeKineticEnergy(r.model, data, r.pin_q(q), v))
    return worst / kinetic


@pytest.mark.parametrize("name, substeps, tol", [("citedi_2dof", 1, 1e-3), ("ur5", 16, 5e-3)])
def test_unactuated_frictionless_arm_conserves_energy(name, substeps, tol):
    """A frictionless, unactuated arm keeps its energy over 10 s.

    Tolerances of docs/simulation.md: 1e-3 of the peak kinetic energy for the paper arm
    at h = 1 ms, 5e-3 for a free-swinging UR5 under gravity at h = 62.5 µs.
    """
    error = energy_error(name, substeps)
    assert error < tol, f"{name}: relative energy error {error:.2e}"


def test_energy_error_is_first_order():
    """Semi-implicit Euler is first order: h / 4 divides the energy error by about 4."""
    ratio = energy_error("citedi_2dof", 1) / energy_error("citedi_2dof", 4)
    assert 3.0 < ratio < 5.0, ratio


@pytest.mark.parametrize("name", ["citedi_2dof", "ur5", "panda", "kinova"])
def test_aba_equals_minv_tau_minus_h(name):
    """Pinocchio ABA equals M⁻¹(τ − h) with M from CRBA and h from RNEA at q̈ = 0."""
    r = robot(name)
    rng = np.random.default_rng(1)
    data = r.model.createData()
    for _ in range(5):
        q, v, tau = rng.normal(size=(3, r.dof))
        pq = r.pin_q(q)
        M = pin.crba(r.model, data, pq).copy()
        h = pin.rnea(r.model, data, pq, v, np.zeros(r.dof)).copy()
        a = pin.aba(r.model, data, pq, v, tau)
        np.testing.assert_allclose(a, np.linalg.solve(M, tau - h), rtol=1e-9, atol=1e-9)


def test_one_step_is_semi_implicit_euler():
    """Without Coulomb friction a step is v+ = v + h·ABA(q, v, K·sat(u) − Fv v), q+ = q + h v+."""
    r = robot("ur5").replace(friction=Friction(np.full(6, 0.5), np.zeros(6), np.zeros(6)))
    sim = Simulator(r, rate=500.0)
    q, v = r.q_initial.copy(), np.full(6, 0.2)
    sim.reset(q, v)
    u = np.array([500.0, -3.0, 2.0, 1.0, 0.5, 0.0])  # joint 0 beyond its limit
    q1, v1 = sim.step(u)
    tau = np.clip(u, -r.command_limit, r.command_limit) * r.command_gain - 0.5 * v
    a = pin.aba(r.model, r.model.createData(), q, v, tau)
    np.testing.assert_allclose(v1, v + a / 500.0)
    np.testing.assert_allclose(q1, q + v1 / 500.0)
    assert sim.u_applied[0] == r.command_limit[0]


def test_joint_below_static_friction_stays_at_rest():
    """A torque below static friction leaves the paper arm exactly at rest for 2 s."""
    r = robot("citedi_2dof")
    sim = Simulator(r)
    q0 = np.array([0.4, -0.3])
    sim.reset(q0, np.zeros(2))
    # Below f_c^+ on joint 1 (positive push) and below f_c^- on joint 2 (negative push).
    tau = np.array([0.9 * r.friction.coulomb_positive[0], -0.9 * r.friction.coulomb_negative[1]])
    u = tau / r.command_gain
    for _ in range(2000):
        q, v = sim.step(u)
    np.testing.assert_array_equal(v, 0.0)
    np.testing.assert_array_equal(q, q0)


def test_torque_above_static_friction_moves_the_joint():
    """Just above f_c^+ the joint accelerates in the push direction."""
    r = robot("citedi_2dof")
    sim = Simulator(r)
    sim.reset(np.zeros(2), np.zeros(2))
    u = np.array([1.2 * r.friction.coulomb_positive[0], 0.0]) / r.command_gain
    for _ in range(200):
        q, v = sim.step(u)
    assert v[0] > 0 and q[0] > 0


def test_reversal_through_zero_velocity_does_not_chatter():
    """A joint braked by friction to rest stops once and stays; no sign flips after."""
    r = robot("citedi_2dof")
    sim = Simulator(r)
    sim.reset(np.zeros(2), np.array([0.5, -0.5]))
    velocities = np.array([sim.step(np.zeros(2))[1].copy() for _ in range(3000)])
    for j in range(2):
        signs = np.sign(velocities[:, j])
        flips = np.count_nonzero(signs[1:] * signs[:-1] < 0)
        assert flips == 0, f"joint {j} velocity changed sign {flips} times"
        assert velocities[-1, j] == 0.0


def test_divergence_raises_with_time():
    """A plant driven past its velocity bound stops with SimulationDiverged carrying t."""
    r = frictionless("citedi_2dof", gravity=False)
    sim = Simulator(r, velocity_bound=5.0)
    sim.reset(np.zeros(2), np.zeros(2))
    with pytest.raises(SimulationDiverged, match=r"at t = .* speed .* exceeds") as info:
        for _ in range(100000):
            sim.step(np.array([2.0, -2.0]))
    assert 0 < info.value.time < 100.0


def test_bad_simulator_settings():
    """Non-positive rate or substeps are refused."""
    with pytest.raises(ConfigError):
        Simulator(robot("citedi_2dof"), rate=0.0)
    with pytest.raises(ConfigError):
        Simulator(robot("citedi_2dof"), substeps=0)


def test_compiled_actuation_matches_the_actuator():
    """Compiled sat(u), K·sat(u), τ − F_v q̇ − f_c(q̇) equal Actuator's and Friction's.

    A NaN command stays NaN.
    """
    from tsctl.simulation import Actuator
    from tsctl.simulation.kernels import TAU, TAU_NET, actuate

    rng = np.random.default_rng(7)
    gain, limit = rng.uniform(0.5, 3.0, 5), rng.uniform(0.5, 2.0, 5)
    viscous, v = rng.uniform(0, 1, 5), rng.normal(size=5)
    v[1] = 0.0  # f_c(0) = f_c^+
    act = Actuator(gain, limit)
    for coulomb in (False, True):
        fr = Friction(viscous, *(rng.uniform(0, 1, (2, 5)) * coulomb))
        plant = np.array([limit, gain, viscous, fr.coulomb_positive, fr.coulomb_negative,
                          np.full(5, 50.0), np.empty(5), np.empty(5)])  # + rows TAU, TAU_NET
        u = rng.normal(0, 2.0, 5)
        u[0] = np.nan
        u_applied = np.empty(5)
        actuate(u, v, plant, u_applied)
        sat = act.saturate(u)
        np.testing.assert_array_equal(u_applied, sat)  # NaN compares equal to NaN here
        np.testing.assert_array_equal(plant[TAU], act.torque(sat))
        np.testing.assert_allclose(plant[TAU_NET], act.torque(sat) - fr.torque(v), rtol=1e-15)
        assert np.isnan(u_applied[0]) and np.all(np.abs(u_applied[1:]) <= limit[1:])


def numpy_coulomb_step(r: tsctl.Robot, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                       h: float, f_warm: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    """The plant substep as tsctl 0.1.0 wrote it in numpy (the oracle of the kernels)."""
    from test_friction_solver import numpy_solve_coulomb

    model, data, pq, fr = r.model, r.model.createData(), r.pin_q(q), r.friction
    f_c = fr.coulomb(v)
    v_try = v + h * pin.aba(model, data, pq, v, tau - fr.viscous * v - f_c)
    if np.all(v_try * v > 0.0):
        return q + h * v_try, v_try, False
    W = h * pin.computeMinverse(model, data, pq)
    f_warm[:], v_plus = numpy_solve_coulomb(W, v_try + W @ f_c, fr.coulomb_positive,
                                      fr.coulomb_negative, f_warm)
    return q + h * v_plus, v_plus, True


def test_compiled_coulomb_step_equals_the_numpy_step():
    """The compiled plant step repeats the numpy Moreau-Jean step bit for bit.

    On the paper arm, pushed around static friction: starts, stops and reversals.
    """
    r = robot("citedi_2dof")
    sim = Simulator(r, substeps=2)
    rng = np.random.default_rng(3)
    q, v, warm = np.array([0.3, -0.2]), np.zeros(2), np.zeros(2)
    sim.reset(q, v)
    implicit = 0
    for k in range(1500):
        push = np.sin(0.004 * k * np.array([1.0, 1.7])) * 1.5 + rng.normal(0, 0.05, 2)
        u = push * r.friction.coulomb_positive / r.command_gain  # around static friction
        tau = r.command_gain * np.clip(u, -r.command_limit, r.command_limit)
        for _ in range(2):
            q, v, rest = numpy_coulomb_step(r, q, v, tau, sim.h, warm)
            implicit += rest
        sq, sv = sim.step(u)
        assert np.array_equal(sq, q) and np.array_equal(sv, v), f"step {k}: {sq - q}, {sv - v}"
    assert implicit > 200  # the test went through the implicit branch


def test_substeps_are_repeated_semi_implicit_euler():
    """With substeps = k, F_v q̇ is re-evaluated at every substep of the held command."""
    r = robot("ur5").replace(friction=Friction(np.full(6, 0.5), np.zeros(6), np.zeros(6)))
    sim = Simulator(r, rate=500.0, substeps=4)
    q, v = r.q_initial.copy(), np.full(6, 0.2)
    sim.reset(q, v)
    u = np.array([1.0, -3.0, 2.0, 1.0, 0.5, 0.0])
    q1, v1 = sim.step(u)
    data, h = r.model.createData(), 1.0 / 2000.0
    tau = np.clip(u, -r.command_limit, r.command_limit) * r.command_gain
    for _ in range(4):
        v = v + h * pin.aba(r.model, data, q, v, tau - 0.5 * v)
        q = q + h * v
    np.testing.assert_allclose(v1, v, rtol=1e-13)
    np.testing.assert_allclose(q1, q, rtol=1e-13)


def test_nan_command_stops_the_run():
    """A NaN command reaches the plant as NaN and raises SimulationDiverged."""
    r = frictionless("citedi_2dof")
    sim = Simulator(r)
    sim.reset(np.zeros(2), np.zeros(2))
    with pytest.raises(SimulationDiverged, match="NaN"):
        sim.step(np.array([np.nan, 0.0]))


def test_command_of_the_wrong_length_is_refused():
    """A command with too few or too many entries is a ConfigError; a scalar is broadcast."""
    r = frictionless("citedi_2dof")
    sim = Simulator(r)
    for bad in (np.ones(1), np.ones(3), np.ones((2, 1)), "x"):
        with pytest.raises(ConfigError, match="command"):
            sim.step(bad)
    sim.reset(np.zeros(2), np.zeros(2))
    sim.step(0.5)
    np.testing.assert_array_equal(sim.u_applied, [0.5, 0.5])
    sim.step([0.5, -0.5])  # a list is a command too
    np.testing.assert_array_equal(sim.u_applied, [0.5, -0.5])
