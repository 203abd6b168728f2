import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scenarios import PAPER_GAINS, circle_for, paper_reference, robot

import tsctl
from tsctl.control import joint_scaling_bounds, scaling_bounds, select_scaling_acceleration
from tsctl.control.feedback_kernels import BARRIER_SHARE, CLOSING_FRACTION
from tsctl.exceptions import ConfigError
from tsctl.paths import Circle
from tsctl.timing import PaperTiming

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


def loose(r: tsctl.Robot) -> tsctl.Robot:
    return r.replace(command_limit=r.command_limit * 1e3)


def closing_alpha(w, v_ref, v_max, e, e_dot):
    """The largest α ≤ 1 with |v_ref + α w| ≤ μ_c v_max (μ_c = CLOSING_FRACTION).

    On the joints whose reference moves slower than BARRIER_SHARE of their limit (the
    others are the arm-speed barrier's) and whose error is not growing (ė e ≤ 0: a
    joint driven away from the reference keeps its full stiffness).
    """
    alpha, band = 1.0, CLOSING_FRACTION * v_max
    for wj, vr, vm, bj, ej, edj in zip(w, v_ref, v_max, band, e, e_dot, strict=True):
        if np.isfinite(vm) and abs(vr) < BARRIER_SHARE * vm and -edj * ej >= 0 \
                and abs(vr + wj) > bj:
            alpha = min(alpha, (np.sign(wj) * bj - vr) / wj)
    return alpha


def feedback_16(M, kp, kv, e, e_dot, v_ref=None, v_max=None):
    """The feedback of (16): K_v ė + K_p e, through the factor of M̂ where the gains differ.

    With M̂ = L Lᵀ: L⁻ᵀ(K_p Lᵀ e + K_v Lᵀ ė) (tsctl.control.feedback_kernels.inertia_feedback),
    which is K_v ė + K_p e itself for one K_p and one K_v. With speed limits ``v_max``,
    e scaled by α (closing_alpha) so that the speeds it closes at, w (K_p/K_v e, or
    L⁻ᵀ (K_p/K_v) Lᵀ e), keep v_ref + α w within them (closing_scale).
    """
    uniform = np.all(kp == kp[0]) and np.all(kv == kv[0])
    L = None if uniform else np.linalg.cholesky(0.5 * (M + M.T))
    if v_max is not None:
        w = kp / kv * e if uniform else np.linalg.solve(L.T, kp / kv * (L.T @ e))
        e = closing_alpha(w, v_ref, v_max, e, e_dot) * e
    if uniform:
        return kv * e_dot + kp * e
    return np.linalg.solve(L.T, kp * (L.T @ e) + kv * (L.T @ e_dot))


def direct_15(ctl, q, v, t):
    """(15)-(16) evaluated term by term with CRBA and RNEA, from the controller's c, ċ, c̈."""
    d, m = ctl.diagnostics, ctl.estimate
    s, s_dot, s_ddot = ctl.reference.timing.evaluate(t)
    sigma = d.c * s
    sigma_dot = d.c_dot * s + d.c * s_dot
    sigma_ddot = d.c_ddot * s + 2 * d.c_dot * s_dot + d.c * s_ddot  # (13)-(14)
    qd, dqd, ddqd = ctl.reference.path.evaluate(sigma)
    M = m.mass_matrix(q).copy()  # the controller's model interface: CRBA
    q0_ddot = ddqd * sigma_dot**2 + dqd * sigma_ddot \
        + feedback_16(M, ctl.kp, ctl.kv, qd - q, dqd * sigma_dot - v, dqd * sigma_dot,
                      ctl.velocity_limit)  # (16), closing no faster than the limits
    h = m.inverse_dynamics(q, v, np.zeros_like(v)).copy()  # RNEA at q̈ = 0: Ĉq̇ + ĝ
    tau = M @ q0_ddot + h + m.friction_torque(v)  # (15), (33)
    return tau / m.robot.command_gain


@pytest.mark.parametrize("name", ["citedi_2dof", "ur5"])
def test_affine_form_17_equals_15(name):
    """U = β1·c̈ + β2 (17)-(19) equals (15) evaluated directly, at random states."""
    r = robot(name)
    ref = paper_reference() if name == "citedi_2dof" else circle_for(r, (1, 2))
    ctl = tsctl.TimeScalingController(r, ref)
    rng = np.random.default_rng(3)
    for k in range(20):
        t = 0.05 * k
        ctl.c, ctl.c_dot, ctl.r = rng.uniform(0.6, 1.1), rng.normal(0, 0.3), rng.uniform(0.6, 1)
        q = ref.path.evaluate(ctl.c * ref.timing.evaluate(t)[0])[0] + rng.normal(0, 0.05, r.dof)
        v = rng.normal(0, 0.5, r.dof)
        u = ctl.step(t, q, v)
        np.testing.assert_allclose(u, direct_15(ctl, q, v, t), rtol=1e-9, atol=1e-9)


def test_classical_is_9_10():
    """The classical command equals (9)-(10) evaluated directly, with K⁻¹."""
    r = robot("citedi_2dof")
    ref = paper_reference()
    ctl = tsctl.ComputedTorque(r, ref, gains=PAPER_GAINS)
    rng = np.random.default_rng(4)
    data = r.model.createData()
    for t in (0.0, 0.4, 1.7, 3.2):
        q, v = rng.normal(size=(2, 2))
        s, sd, sdd = ref.timing.evaluate(t)
        qd, dqd, ddqd = ref.path.evaluate(s)
        a = ddqd * sd**2 + dqd * sdd + 3.5 * (dqd * sd - v) + 70.0 * (qd - q)
        tau = pin.crba(r.model, data, q) @ a + pin.nonLinearEffects(r.model, data, q, v) \
            + r.friction.torque(v)
        np.testing.assert_allclose(ctl.step(t, q, v), tau / r.command_gain, rtol=1e-10)


@pytest.mark.filterwarnings("ignore:overflow encountered")
@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(finite, finite), min_size=1, max_size=7), st.booleans())
def test_scaling_bounds_are_20_21(pairs, with_zero):
    """scaling_bounds is max/min over joints of the per-joint formulas printed after (19)."""
    beta1 = np.array([p[0] for p in pairs])
    beta2 = np.array([p[1] for p in pairs])
    if with_zero:
        beta1[0] = 0.0
    u_max = np.linspace(0.5, 3.0, beta1.size)
    lo_i, hi_i = joint_scaling_bounds(beta1, beta2, u_max)
    for i in range(beta1.size):
        if beta1[i] > 0:
            assert hi_i[i] == (u_max[i] - beta2[i]) / beta1[i]
            assert lo_i[i] == (-u_max[i] - beta2[i]) / beta1[i]
        elif beta1[i] < 0:
            assert hi_i[i] == (-u_max[i] - beta2[i]) / beta1[i]
            assert lo_i[i] == (u_max[i] - beta2[i]) / beta1[i]
        else:
            assert (lo_i[i], hi_i[i]) == (-np.inf, np.inf)
    lo, hi = scaling_bounds(beta1, beta2, u_max)
    assert lo == pytest.approx(lo_i.max(), rel=1e-12, abs=0)
    assert hi == pytest.approx(hi_i.min(), rel=1e-12, abs=0)


@pytest.mark.parametrize("v, lo, hi, expected", [
    (0.5, -1.0, 1.0, (0.5, False)),  # inside: c̈ = v
    (2.0, -1.0, 1.0, (1.0, False)),  # above: c̈max
    (-2.0, -1.0, 1.0, (-1.0, False)),  # below: c̈min
    (3.0, 2.0, 1.0, (2.0, True)),  # crossed, c̈min < v: c̈min
    (1.5, 2.0, 1.0, (1.5, True)),  # crossed, v <= c̈min: v
])
def test_switching_logic_26(v, lo, hi, expected):
    """select_scaling_acceleration follows (26) case by case."""
    assert select_scaling_acceleration(v, lo, hi) == expected


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from(["citedi_2dof", "ur5"]))
def test_command_inside_limits_whenever_bounds_do_not_cross(seed, name):
    """Whenever [c̈min, c̈max] is non-empty, every |u_i| <= u_i^max (to 1e-9)."""
    r = robot(name)
    ref = paper_reference() if name == "citedi_2dof" else circle_for(r, (1, 2), 0.5, 4.0)
    ctl = tsctl.TimeScalingController(r, ref)
    rng = np.random.default_rng(seed)
    t = rng.uniform(0, 5)
    ctl.c, ctl.c_dot, ctl.r = rng.uniform(0.3, 1.2), rng.normal(0, 1), rng.uniform(0.3, 1.2)
    q = ref.path.evaluate(ctl.c * ref.timing.evaluate(t)[0])[0] + rng.normal(0, 0.2, r.dof)
    v = rng.normal(0, 2.0, r.dof)
    u = ctl.step(t, q, v)
    if not ctl.diagnostics.crossed:
        assert np.all(np.abs(u) <= r.command_limit * (1 + 1e-9) + 1e-9)


def test_state_integration_22_23_25():
    """c, ċ advance exactly under c̈ held over a period; r by forward Euler of (25)."""
    r = robot("citedi_2dof")
    ctl = tsctl.TimeScalingController(r, paper_reference())
    dt = ctl.dt
    ctl.c, ctl.c_dot, ctl.r = 0.9, -0.2, 0.95
    ctl.step(0.5, np.array([1.0, 0.1]), np.zeros(2))
    d = ctl.diagnostics
    assert ctl.c == pytest.approx(0.9 - 0.2 * dt + 0.5 * dt * dt * d.c_ddot, rel=1e-14)
    assert ctl.c_dot == pytest.approx(-0.2 + dt * d.c_ddot, rel=1e-14)
    assert ctl.r == pytest.approx(0.95 - dt * ctl.scaling.kr * (0.95 - 0.9), rel=1e-14)


def test_paper_default_gains():
    """The gain records' defaults are the paper's (41)-(42) and section 5.2.3.

    Kp = 70, Kv = 3.5, kpc = 10, kvc = 2√kpc, kr = kpc/2.
    """
    ctl = tsctl.TimeScalingController(robot("citedi_2dof"), paper_reference(),
                                      gains=tsctl.TrackingGains())
    np.testing.assert_array_equal(ctl.kp, [70.0, 70.0])
    np.testing.assert_array_equal(ctl.kv, [3.5, 3.5])
    assert (ctl.scaling.kpc, ctl.scaling.kvc, ctl.scaling.kr) == (10.0, 2 * np.sqrt(10), 5.0)


@pytest.mark.parametrize("name", ["citedi_2dof", "panda", "ur5"])
def test_a_controller_given_no_gains_takes_the_robots_own(name):
    """Without gains, K_p = ω², K_v = 2ω per joint with ω = √(7 h_i / M_ii(q0)) (capped).

    h_i the static headroom τ_max − |g(q0)| − f_c at q0, M_ii the inertia there: every
    controller builds the same rule, critically damped; the bandwidth stays below
    2π rate / 50.
    """
    r = robot(name)
    M = pin.crba(r.model, r.model.createData(), r.pin_q(r.q_initial))
    g = pin.computeGeneralizedGravity(r.model, r.model.createData(), r.pin_q(r.q_initial))
    headroom = np.maximum(r.torque_limit - np.abs(g) - r.friction.static_bound(),
                          0.1 * r.torque_limit)
    omega = np.minimum(np.sqrt(7.0 * headroom / np.diag(M)), 2 * np.pi * 1000.0 / 50)
    for cls in (tsctl.ComputedTorque, tsctl.TimeScalingController, tsctl.LookaheadController):
        ctl = cls(r, tsctl.Reference(Circle(center=r.q_initial, radius=0.2, speed=2.0),
                                     PaperTiming()))
        np.testing.assert_allclose(ctl.kp, omega ** 2, rtol=1e-12)
        np.testing.assert_allclose(ctl.kv, 2.0 * omega, rtol=1e-12)
        assert np.all(ctl.kv / (2 * np.sqrt(ctl.kp)) == pytest.approx(1.0))
    slow = tsctl.TimeScalingController(r, tsctl.Reference(
        Circle(center=r.q_initial, radius=0.2, speed=2.0), PaperTiming()), rate=100.0)
    assert np.all(np.sqrt(slow.kp) <= 2 * np.pi * 100.0 / 50 * (1 + 1e-12))


@pytest.mark.parametrize("kwargs", [dict(kp=0.0), dict(kv=-1.0), dict(kp=float("nan")),
                                    dict(kp=(70.0, float("inf")))])
def test_bad_gains_are_refused(kwargs):
    """Zero, negative or non-finite gains raise ConfigError."""
    with pytest.raises(ConfigError, match="must be a finite number > 0"):
        tsctl.TrackingGains(**kwargs)


def test_time_scaling_reduces_to_classical_when_admissible():
    """With loose limits c stays 1 and the time-scaling command equals the classical one."""
    r = loose(robot("citedi_2dof"))
    ref = paper_reference()
    ts, ct = tsctl.TimeScalingController(r, ref), tsctl.ComputedTorque(r, ref)
    a = tsctl.simulate(ts, duration=2.0)
    b = tsctl.simulate(ct, duration=2.0)
    np.testing.assert_array_equal(a.c, 1.0)
    np.testing.assert_allclose(a.u, b.u, rtol=1e-9, atol=1e-12)


def smooth(r: tsctl.Robot) -> tsctl.Robot:
    """``r`` with loose limits and without Coulomb friction (viscous friction kept)."""
    n = r.dof
    return loose(r).replace(friction=tsctl.Friction(r.friction.viscous, np.zeros(n),
                                                    np.zeros(n)))


@pytest.mark.parametrize("controller", [tsctl.ComputedTorque, tsctl.TimeScalingController])
def test_exact_model_tracks_the_paper_circle(controller):
    """With the exact model, loose limits and no Coulomb friction the error stays < 1e-3 rad.

    The only error left is the zero-order hold's, about jerk·Δt/(2 Kp): 3.3e-3 rad at
    1 kHz on this circle (jerk r0·v0³ = 422 rad/s³), so the claim is checked at 5 kHz,
    and the next test checks that the error is the hold's (proportional to Δt). Coulomb
    friction is left out because (33) compensates +f_c⁺ at q̇ = 0: see
    test_coulomb_compensation_at_rest_follows_33.
    """
    r = smooth(robot("citedi_2dof"))
    res = tsctl.simulate(controller(r, paper_reference(), rate=5000.0), duration=10.0)
    assert res.error_norm.max() < 1e-3, res.error_norm.max()


def test_exact_model_error_is_the_zero_order_hold():
    """The exact-model tracking error halves when the control period halves (ZOH, O(Δt))."""
    r = smooth(robot("citedi_2dof"))
    errors = [tsctl.simulate(tsctl.ComputedTorque(r, paper_reference(), gains=PAPER_GAINS,
                                                  rate=rate),
                             duration=5.0).error_norm.max() for rate in (1000.0, 2000.0)]
    assert 1.8 < errors[0] / errors[1] < 2.2, errors


def test_coulomb_compensation_at_rest_follows_33():
    """At q̇ = 0 the estimate compensates f̂_c(0) = +θ9 (33): a joint can stick at the start.

    From rest towards q̇ < 0, the joint sticks until the PD term overcomes f_c⁺ + f_c⁻
    (exact model). The paper's circle starts joint 1 at rest with q̈_d < 0. The plant
    holds it exactly at rest (set-valued Coulomb friction) while the commanded net
    torque stays inside the friction box, and the PD term then drags it off: the error
    peaks early, far above the zero-order hold's, and the joint tracks again once it
    slides.
    """
    r = loose(robot("citedi_2dof"))
    ctl = tsctl.ComputedTorque(r, paper_reference(), gains=PAPER_GAINS, rate=1000.0)
    res = tsctl.simulate(ctl, duration=2.0)
    stuck = res.v[:, 0] == 0.0
    assert stuck[:50].all()  # at rest for the first 50 ms, compensated by +θ9
    assert not stuck[300:].any()  # sliding from 0.3 s on
    assert (res.v_ref[1:50, 0] < 0).all()  # while its reference moves backwards
    early, late = res.error_norm[:400].max(), res.error_norm[1000:].max()
    assert early > 3 * late, (early, late)
    # while stuck, the plant's friction balances the commanded torque inside its box
    m = r.model
    data = m.createData()
    fr = r.friction
    for k in range(1, 50, 7):
        q, v = res.q[k], res.v[k]
        tau = r.command_gain * res.u_applied[k] - fr.viscous * v
        a = pin.aba(m, data, q, v, tau)  # acceleration without Coulomb friction
        # the Coulomb torque f on joint 1 alone that makes q̈1 = a1 - (M⁻¹)11 f vanish
        f_needed = a[0] / np.linalg.inv(pin.crba(m, data, q))[0, 0]
        assert -fr.coulomb_negative[0] <= f_needed <= fr.coulomb_positive[0]


@pytest.mark.parametrize("value", [np.int64(70), np.float32(70.0), 70])
def test_numpy_scalars_are_gains(value):
    """Gains given as numpy scalars are accepted and stored as floats."""
    assert tsctl.TrackingGains(kp=value).kp == 70.0
    assert tsctl.ScalingGains(kpc=value).kpc == 70.0


@pytest.mark.parametrize("value", [None, "abc", True])
def test_non_numbers_are_not_gains(value):
    """A gain that is not a number (or one per joint) raises ConfigError, not TypeError."""
    with pytest.raises(ConfigError, match="kp must be"):
        tsctl.TrackingGains(kp=value)


def test_estimated_model_can_change_during_a_run():
    """A new estimate assigned to controller.estimate.robot takes effect at the next step.

    The command then equals that of a controller built on that estimate from the start,
    with the same gains (a controller's default gains come from the robot it is built on).
    """
    r = robot("ur5")
    heavier = tsctl.make_plant(r, tsctl.ModelError(mass_scale=1.5)).replace(name="heavier")
    ref = circle_for(r, (1, 2))
    gains = tsctl.TrackingGains.for_robot(r)
    swapped = tsctl.TimeScalingController(r, ref, gains=gains)
    fresh = tsctl.TimeScalingController(heavier, ref, gains=gains)
    q, v = r.q_initial + 0.01, np.full(6, 0.05)
    before = swapped.step(0.3, q, v)
    swapped.reset()
    swapped.estimate.robot = heavier
    expected = fresh.step(0.3, q, v)
    np.testing.assert_allclose(swapped.step(0.3, q, v), expected, rtol=1e-12)
    assert not np.allclose(before, expected)


@pytest.mark.parametrize("controller", [tsctl.ComputedTorque, tsctl.TimeScalingController])
def test_step_inputs_and_outputs_do_not_alias(controller):
    """Each step returns new u, q_ref, v_ref; feeding v_ref back as v gives the same u."""
    r = robot("citedi_2dof")
    ctl = controller(r, paper_reference())
    q, v = np.array([0.9, 0.1]), np.array([0.3, -0.2])
    ctl.step(0.5, q, v)
    d = ctl.diagnostics
    held = d.v_ref
    q2, v2 = d.q_ref.copy(), d.v_ref.copy()
    state = ctl.state.copy()
    u_alias = ctl.step(0.6, q2, held)  # v is the array the last step returned as v_ref
    np.testing.assert_array_equal(held, v2)  # not overwritten by the step
    assert d.v_ref is not held
    ctl.state[:] = state
    np.testing.assert_array_equal(ctl.step(0.6, q2, v2), u_alias)


@pytest.mark.parametrize("controller", [tsctl.ComputedTorque, tsctl.TimeScalingController])
def test_gains_can_be_changed_after_construction(controller):
    """Assigning or editing kp, kv changes the next command; bad gains are refused."""
    r = robot("citedi_2dof")
    q, v = np.array([0.9, 0.1]), np.array([0.3, -0.2])
    ref = paper_reference()
    reference = controller(r, ref, gains=tsctl.TrackingGains(kp=140.0, kv=(3.5, 7.0)))
    ctl = controller(r, ref, gains=PAPER_GAINS)
    ctl.kp = 140.0
    ctl.kv[1] = 7.0
    np.testing.assert_array_equal(ctl.step(0.5, q, v), reference.step(0.5, q, v))
    with pytest.raises(ConfigError, match="kp"):
        ctl.kp = (1.0, -1.0)
    with pytest.raises(ConfigError, match="q and v"):
        ctl.step(0.5, q.reshape(2, 1), v)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["citedi_2dof", "panda"])
@pytest.mark.parametrize("controller", [tsctl.TimeScalingController, tsctl.LookaheadController])
def test_torque_rate_limit_is_kept_through_the_scaling(name, controller):
    """With torque_rate_limit, every step's |Δu| is within it, and the path is kept as well.

    The limit is half the largest |Δu|/Δt of the same run without it, so that it binds.
    The run keeps its RMS error and its progress along the path; a clip counts as a
    saturation.
    """
    r = robot(name).replace(torque_rate_limit=None)
    reference = paper_reference() if name == "citedi_2dof" else circle_for(r, (1, 3))
    run = tsctl.simulate(controller(r, reference, velocity_limit=True), duration=4.0)
    assert run.rate_limited is None
    step = np.abs(np.diff(run.u, axis=0)).max(axis=0) * run.rate * r.command_gain
    limited = r.replace(torque_rate_limit=0.5 * step)
    result = tsctl.simulate(controller(limited, reference, velocity_limit=True), duration=4.0)
    du = np.abs(np.diff(result.u, axis=0)) * limited.command_gain * result.rate
    assert np.all(du <= limited.torque_rate_limit * (1 + 1e-9)), name
    free, kept = run.metrics(), result.metrics()
    assert kept.rms_error <= 1.1 * free.rms_error + 1e-3, name
    assert kept.progress >= 0.95 * free.progress, name
    assert np.all(result.saturated[result.rate_limited]), name
    assert kept.rate_limited_steps == int(result.rate_limited.any(axis=1).sum())


def test_the_rate_band_in_the_kernels():
    """rate_scaling_bounds, keep_command_rate and swing_time against their definitions."""
    from tsctl.control.kernels import (
        LAST_U,
        RATE_CLIPPED,
        RATE_TOL,
        STEP_MAX,
        WORK_ROWS,
        keep_command_rate,
        swing_time,
    )
    from tsctl.control.scaling_bounds import rate_scaling_bounds

    rng = np.random.default_rng(3)
    for _ in range(200):
        n = 4
        b1, b2, last = rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
        step = rng.uniform(0.05, 1.0, n)
        step[rng.random(n) < 0.2] = np.inf
        last[rng.random(n) < 0.1] = np.nan
        lo, hi = rate_scaling_bounds(b1, b2, last, step)
        bound = np.isfinite(step) & ~np.isnan(last)

        def inside(x: float, b1=b1, b2=b2, last=last, bound=bound, step=step) -> bool:
            return bool(np.all(np.abs(b1 * x + b2 - last)[bound] <= step[bound] * (1 + 1e-12)))

        if not bound.any():
            assert (lo, hi) == (-np.inf, np.inf)
        elif lo < hi:  # every x of the interval keeps every band, and none just outside it
            assert all(inside(x) for x in np.linspace(lo, hi, 50))
            width = 1e-6 * max(1.0, abs(lo), abs(hi))
            assert not inside(lo - width) and not inside(hi + width)
        else:  # disjoint bands: no x keeps them all; the midpoint of the gap
            assert lo == hi
            assert not any(inside(x) for x in np.linspace(lo - 1e3, lo + 1e3, 2001))
        work = np.zeros((WORK_ROWS, n))
        work[LAST_U], work[STEP_MAX] = last, step
        x = rng.normal()
        expected = np.nanmax(np.where(np.isfinite(step) & ~np.isnan(last),
                                      np.abs(b2 + b1 * x - last) / step, 0.0)) * 1e-3
        assert swing_time(b1, b2, x, work, 1e-3) == pytest.approx(expected, rel=1e-12, abs=0)
        given = b1 * x + b2
        want = np.where(np.isnan(last), given, np.clip(given, last - step, last + step))
        cmd = given.copy()
        keep_command_rate(cmd, work)
        np.testing.assert_array_equal(cmd, want)
        np.testing.assert_array_equal(work[LAST_U], want)
        excess = np.abs(given - want)  # flagged beyond the rounding of a command on the bound
        np.testing.assert_array_equal(work[RATE_CLIPPED] != 0, excess > RATE_TOL * step)
    work = np.zeros((WORK_ROWS, 2))
    work[LAST_U], work[STEP_MAX] = [1.0, 1.0], [0.5, 0.5]
    cmd = np.array([1.5 + 1e-14, 1.5 + 1e-6])  # on the bound up to rounding, and past it
    keep_command_rate(cmd, work)
    assert list(cmd) == [1.5, 1.5] and list(work[RATE_CLIPPED]) == [0.0, 1.0]


def _random_inertia(rng, n, spread):
    """An SPD matrix with eigenvalues spread over ``spread`` decades, random axes."""
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return (Q * 10.0 ** rng.uniform(-spread, 0, n)) @ Q.T


def _feedback_matrices(M, kp, kv):
    """(F_p, F_v): the step's feedback acceleration a_fb = F_p e + F_v ė, column by column."""
    from tsctl.control.feedback_kernels import KP, KV, add_feedback

    n = M.shape[0]
    gains = np.vstack([kp, kv])
    assert (KP, KV) == (0, 1)
    F = np.zeros((2, n, n))
    for k in range(n):
        for which in range(2):
            unit = np.eye(n)[k]
            q, v = (-unit, np.zeros(n)) if which == 0 else (np.zeros(n), -unit)
            a = np.zeros(n)  # the feedforward part: none
            add_feedback(q, v, np.zeros(n), np.zeros(n), 0.0, M, gains, np.full(n, np.inf),
                         np.zeros(n), np.zeros((n, n)), np.zeros(n), a)
            F[which][:, k] = a
    return F[0], F[1]


def _loop_eigenvalues(M_plant, M_hat, Fp, Fv):
    """Eigenvalues of ë = -M⁻¹ M̂ (F_p e + F_v ė): computed torque on a plant of inertia M."""
    n = M_hat.shape[0]
    G = np.linalg.solve(M_plant, M_hat)
    return np.linalg.eigvals(np.block([[np.zeros((n, n)), np.eye(n)], [-G @ Fp, -G @ Fv]]))


def test_inertia_feedback_is_stable_for_every_plant_inertia():
    """Per-joint gains through M̂'s factor: no inertia error destabilises the loop.

    Over random estimated and plant inertias (condition numbers to 10³, the plant's
    unrelated to the estimate's) and random per-joint bandwidths (10-130 rad/s), every
    eigenvalue of the error dynamics has a negative real part. The same gains on the
    diagonal, M̂(K_v ė + K_p e), are unstable on some of the same cases: the test
    tells the two apart.
    """
    rng = np.random.default_rng(11)
    worst_factor, unstable_diagonal = -np.inf, 0
    for _ in range(300):
        n = int(rng.integers(2, 8))
        M_hat, M_plant = _random_inertia(rng, n, 3), _random_inertia(rng, n, 3)
        omega = rng.uniform(10, 130, n)
        kp, kv = omega**2, 2 * rng.uniform(0.5, 1.0, n) * omega
        Fp, Fv = _feedback_matrices(M_hat, kp, kv)
        worst_factor = max(worst_factor, _loop_eigenvalues(M_plant, M_hat, Fp, Fv).real.max())
        diagonal = _loop_eigenvalues(M_plant, M_hat, np.diag(kp), np.diag(kv)).real.max()
        unstable_diagonal += diagonal > 0
    assert worst_factor < 0
    assert unstable_diagonal > 0


def test_inertia_feedback_with_the_exact_model_sets_each_coordinate_bandwidth():
    """With M = M̂, z = Lᵀe obeys z̈ = -K_v ż - K_p z: the loop's roots are each joint's own."""
    rng = np.random.default_rng(12)
    for _ in range(50):
        n = int(rng.integers(2, 8))
        M = _random_inertia(rng, n, 2)
        omega, zeta = rng.uniform(10, 130, n), 0.7
        kp, kv = omega**2, 2 * zeta * omega
        roots = _loop_eigenvalues(M, M, *_feedback_matrices(M, kp, kv))
        want = np.concatenate([-zeta * omega + 1j * omega * np.sqrt(1 - zeta**2),
                               -zeta * omega - 1j * omega * np.sqrt(1 - zeta**2)])
        np.testing.assert_allclose(np.sort_complex(roots), np.sort_complex(want), rtol=1e-8)


def test_inertia_feedback_with_equal_gains_is_the_diagonal_feedback():
    """One K_p and one K_v: L⁻ᵀ(K_p Lᵀe + K_v Lᵀė) = K_p e + K_v ė (the step then skips L)."""
    from tsctl.control.feedback_kernels import uniform_gains

    rng = np.random.default_rng(13)
    M = _random_inertia(rng, 5, 2)
    Fp, Fv = _feedback_matrices(M, np.full(5, 70.0), np.full(5, 3.5))
    np.testing.assert_allclose(Fp, 70.0 * np.eye(5), atol=1e-9)
    np.testing.assert_allclose(Fv, 3.5 * np.eye(5), atol=1e-9)
    assert uniform_gains(np.vstack([np.full(5, 70.0), np.full(5, 3.5)]))
    assert not uniform_gains(np.vstack([[70.0, 70.0, 71.0], [3.5, 3.5, 3.5]]))


def test_default_gains_keep_an_unmodelled_payload_loop_stable():
    """Kinova's default gains with an unmodelled payload: the step's own loop is stable.

    Its wrist gets about six times its shoulder's bandwidth. The diagonal form of those
    gains had an eigenvalue of +10 1/s here (1.4 kg at the tool, masses x0.87).
    """
    r = robot("kinova")
    est, plant = tsctl.estimate_and_plant(r, tsctl.ModelError(mass_scale=0.8685,
                                                               payload_mass=1.381))
    ctl = tsctl.LookaheadController(est, circle_for(est, (1, 2)))
    q = est.q_initial

    def inertia(rb):
        M = pin.crba(rb.model, rb.model.createData(), rb.pin_q(q))  # armature included
        return np.triu(M) + np.triu(M, 1).T

    M_hat, M_plant = inertia(est), inertia(plant)
    kp, kv = np.array(ctl.kp), np.array(ctl.kv)
    assert kp.max() / kp.min() > 10
    assert _loop_eigenvalues(M_plant, M_hat, np.diag(kp), np.diag(kv)).real.max() > 1.0
    assert _loop_eigenvalues(M_plant, M_hat, *_feedback_matrices(M_hat, kp, kv)).real.max() < 0


def test_the_feedback_law_with_speed_limits_against_its_definition():
    """add_feedback with speed limits equals feedback_16's closing-speed clip, both forms.

    Random inertias, gains (equal and per joint), errors large enough that some joints'
    closing speeds w pass their limits and others do not; and the limits ``inf``.
    """
    from tsctl.control.feedback_kernels import add_feedback

    rng = np.random.default_rng(21)
    clipped_cases = 0
    for k in range(300):
        n = 5
        M = _random_inertia(rng, n, 2)
        uniform = k % 3 == 0
        omega = np.full(n, 30.0) if uniform else rng.uniform(10.0, 120.0, n)
        kp, kv = omega**2, 2.0 * omega
        e, e_dot = rng.normal(0.0, 0.05, n), rng.normal(0.0, 0.5, n)
        dqd, sigma_dot = rng.normal(0.0, 1.0, n), rng.uniform(0.0, 1.0)
        v_max = rng.uniform(1.0, 3.0, n)
        v_max[rng.random(n) < 0.2] = np.inf
        v_ref = dqd * sigma_dot
        q, v = -e, v_ref - e_dot  # q_d = 0
        a = np.zeros(n)
        add_feedback(q, v, np.zeros(n), dqd, sigma_dot, M, np.vstack([kp, kv]), v_max,
                     np.zeros(n), np.zeros((n, n)), np.zeros(n), a)
        want = feedback_16(M, kp, kv, e, e_dot, v_ref, v_max)
        np.testing.assert_allclose(a, want, rtol=1e-9, atol=1e-9)
        free = np.zeros(n)  # no limits: the plain law
        add_feedback(q, v, np.zeros(n), dqd, sigma_dot, M, np.vstack([kp, kv]),
                     np.full(n, np.inf), np.zeros(n), np.zeros((n, n)), np.zeros(n), free)
        np.testing.assert_allclose(free, feedback_16(M, kp, kv, e, e_dot), rtol=1e-9,
                                   atol=1e-9)
        clipped_cases += not np.allclose(a, free)
    assert 50 < clipped_cases < 250  # both kinds of case were drawn


@pytest.mark.parametrize("name", ["ur10", "ur5"])
def test_the_feedback_closes_a_large_error_within_the_speed_limits(name):
    """From 0.3 rad off on every joint, the arm's speeds stay within its limits.

    Exact model, default gains (per joint: through the factor of M̂), torque limits
    loosened so that only the feedback law is tested. The classical controller (no speed
    limits) closes the same error at more than the limits allow: the test tells the two
    apart.
    """
    r = robot(name)
    ref = circle_for(r, (1, 2), radius=0.2, speed=1.0)
    q0 = ref.path.evaluate(ref.timing.s_start)[0] + 0.3
    v_max = np.asarray(r.velocity_limit)
    peaks = {}
    for ctl in (tsctl.TimeScalingController(r, ref, velocity_limit=True),
                tsctl.ComputedTorque(r, ref)):
        res = tsctl.simulate(ctl, loose(r), duration=0.5, q0=q0)
        peaks[ctl.name] = float(np.max(np.abs(res.v) / v_max))
    assert peaks["time-scaling"] <= CLOSING_FRACTION + 1e-6, peaks
    assert peaks["classical"] > 1.2, peaks
