"""The identifier's parts: regressors, filter, estimator, consistency, stick exclusion."""

import numpy as np
import pinocchio as pin
import pytest
from scenarios import robot

import tsctl.exceptions as tsctl_errors
from tsctl.identification import (
    IdentificationOptions,
    Identifier,
    MomentumFilter,
    ParameterEstimator,
    dynamic_parameters,
    friction_parameters,
    friction_regressor,
    is_consistent,
    model_with,
    prior_scale,
    project,
    pseudo_inertia,
    torque_regressor,
)
from tsctl.identification.regressor import MomentumRegressor

ROBOTS = ("citedi_2dof", "panda")


def _states(r, count, seed=0):
    rng = np.random.default_rng(seed)
    n = r.dof
    return [(rng.uniform(-1.5, 1.5, n), rng.normal(size=n), rng.normal(size=n))
            for _ in range(count)]


@pytest.mark.parametrize("name", ROBOTS)
def test_regressor_reproduces_rnea(name):
    """Y(q, q̇, q̈)·θ equals RNEA of the model at random states (1e-10 relative)."""
    r = robot(name)
    theta, data = dynamic_parameters(r.model), r.model.createData()
    for q, v, a in _states(r, 5):
        tau = pin.rnea(r.model, data, q, v, a)
        Y = torque_regressor(r.model, data, q, v, a)
        np.testing.assert_allclose(Y @ theta, tau, rtol=1e-10, atol=1e-10 * np.abs(tau).max(),
                                   err_msg=name)


@pytest.mark.parametrize("name", ROBOTS)
def test_momentum_regressors(name):
    """Y_p·θ = M(q)q̇ and Y_h·θ = g(q) − C(q, q̇)ᵀq̇ (Pinocchio's C and g), 1e-7 relative."""
    r = robot(name)
    theta, data = dynamic_parameters(r.model), r.model.createData()
    reg = MomentumRegressor(r.model, r.pin_q)
    for q, v, _ in _states(r, 5, seed=1):
        y_p, y_h = reg.terms(q, v)
        M = pin.crba(r.model, data, q)
        np.testing.assert_allclose(y_p @ theta, M @ v, rtol=1e-10, atol=1e-12)
        C = pin.computeCoriolisMatrix(r.model, data, q, v)
        g = pin.computeGeneralizedGravity(r.model, data, q)
        want = g - C.T @ v
        np.testing.assert_allclose(y_h @ theta, want, atol=1e-7 * max(1.0, np.abs(want).max()),
                                   err_msg=name)


def test_friction_regressor_matches_friction():
    """Y_f(q̇)·θ_f equals Friction.torque(q̇), both directions and at q̇ = 0."""
    f = robot("citedi_2dof").friction
    for v in (np.array([0.3, -0.2]), np.array([-1.0, 0.0]), np.array([0.0, 2.0])):
        np.testing.assert_allclose(friction_regressor(v) @ friction_parameters(f), f.torque(v))


def test_filter_keeps_the_equation():
    """Filtered rows satisfy F[y] = F[Φ]x exactly when every raw row does."""
    rng = np.random.default_rng(2)
    x = rng.normal(size=4)
    filt = MomentumFilter(2, 4, 0.005, 20.0)
    P_prev = rng.normal(size=(2, 4))
    filt.sample(P_prev, np.zeros((2, 4)), np.zeros(2), np.ones(2, bool))
    for _ in range(20):
        P, G = rng.normal(size=(2, 4)), rng.normal(size=(2, 4))
        phi = (P - P_prev) / 0.005 + 0.5 * (filt._G_last + G)
        rows = filt.sample(P, G, phi @ x, np.array([True, rng.random() > 0.3]))
        P_prev = P
        np.testing.assert_allclose(filt.phi[rows] @ x, filt.y[rows], rtol=1e-12, atol=1e-12)


def test_estimator_recovers_theta_on_exciting_data():
    """RLS on persistently exciting rows recovers θ where the data can see it.

    On noise-free Panda rows the estimate predicts the torque of fresh states to 1e-6,
    and moves nowhere in the directions the data does not see (they keep the prior).
    """
    r = robot("panda")
    model, data = r.model, r.model.createData()
    truth = dynamic_parameters(model)
    rng = np.random.default_rng(3)
    x0 = truth * (1 + 0.3 * rng.uniform(-1, 1, truth.size))
    scale = prior_scale(model, r.torque_limit, 1.0, friction=None)
    est = ParameterEstimator(x0, scale, np.full(r.dof, 1e-3))
    rows = []
    for q, v, a in _states(r, 200, seed=4):
        Y = torque_regressor(model, data, q, v, a)
        est.add(Y, Y @ truth, np.ones(r.dof, bool))
        rows.append(Y)
    x = est.solve()
    for q, v, a in _states(r, 10, seed=5):
        Y = torque_regressor(model, data, q, v, a)
        np.testing.assert_allclose(Y @ x, Y @ truth, atol=1e-6 * np.abs(Y @ truth).max())
    A = np.vstack(rows) * scale
    _, sv, Vt = np.linalg.svd(A, full_matrices=True)
    null = Vt[np.sum(sv > 1e-7 * sv[0]):]  # a clear gap: the spectrum drops below 1e-12
    assert null.shape[0] > 0
    # in prior standard deviations: only the solve's rounding (condition ~1e10) leaks there
    assert np.abs(null @ ((x - x0) / scale)).max() < 1e-5


def test_projection_keeps_consistency_on_adversarial_data():
    """Projected, θ stays physical however adversarial the data.

    Rows made from a body of negative mass drive the raw estimate out of the physical
    set; the projected θ has positive-definite pseudo-inertias and M(q) stays positive
    definite.
    """
    r = robot("citedi_2dof")
    model = r.model.copy()
    truth = dynamic_parameters(model)
    bad = truth.copy()
    bad[10] = -0.5  # body 2: negative mass
    bad[14:20] *= -3.0  # and inertia
    est = ParameterEstimator(truth, prior_scale(model, r.torque_limit, 1.0, None),
                             np.full(2, 1e-3))
    data = model.createData()
    for q, v, a in _states(r, 100, seed=6):
        Y = torque_regressor(model, data, q, v, a)
        est.add(Y, Y @ bad, np.ones(2, bool))
    x = est.solve()
    assert not is_consistent(x)
    eps = np.full(2, 1e-6)
    theta = project(x, eps)
    assert is_consistent(theta, 0.5e-6)
    for i in range(1, model.njoints):
        model.inertias[i] = pin.Inertia.FromDynamicParameters(theta[10 * i - 10:10 * i])
    for q, _, _ in _states(r, 10, seed=7):
        assert np.linalg.eigvalsh(pin.crba(model, data, q)).min() > 0
    np.testing.assert_array_equal(project(truth, eps), truth)  # a physical θ is untouched


def test_pseudo_inertia_matches_pinocchio():
    """pseudo_inertia(θ) is Pinocchio's PseudoInertia matrix of the same body."""
    inertia = robot("panda").model.inertias[3]
    J = pseudo_inertia(inertia.toDynamicParameters())
    np.testing.assert_allclose(J, inertia.toPseudoInertia().toMatrix(), atol=1e-12)


def test_a_resting_joint_keeps_its_rows_with_its_static_friction_as_noise():
    """A joint held at rest keeps its rows, their noise its static friction's bound.

    Joint 2 is held at rest by its Coulomb stick: its torque is the dynamics' plus
    whatever static friction takes, within its bound f_c^M. Its rows are kept (the
    torque still identifies its gravity and coupling), each with the standard deviation
    ``rest_friction``; the moving joint's rows identify its torque exactly, and joint
    2's residual is the static friction, within its bound.
    """
    r = robot("citedi_2dof")
    dt = 1e-3
    ident = Identifier(r, dt, IdentificationOptions(friction=False))
    model, data = r.model, r.model.createData()
    rng = np.random.default_rng(8)
    bound = r.friction.static_bound()[1]
    q, v = np.array([0.2, 0.5]), np.array([0.5, 0.0])
    for k in range(2000):
        a = np.array([np.cos(3e-3 * k), 0.0])
        tau = pin.rnea(model, data, q, v, a) + r.friction.torque(v)
        tau[1] = pin.rnea(model, data, q, v, a)[1] + rng.uniform(-bound, bound)  # the stick
        ident.observe(q, v, tau / r.command_gain)
        q, v = q + dt * v + 0.5 * dt * dt * a, v + dt * a
    assert ident.rows_per_joint[0] > 300 and ident.rows_per_joint[1] > 300
    kept = ident._rows[:, 1]
    np.testing.assert_allclose(ident._noise[kept, 1], ident.rest_friction[1], rtol=1e-9)
    assert ident.rest_friction[1] >= bound
    residual = ident.residual_rms(ident.estimator.solve())
    assert residual[0] < 1e-4 * r.torque_limit[0]
    assert residual[1] < bound  # the static friction's part, uniform within +-bound


def test_physical_mode_keeps_what_the_data_determined():
    """The posterior's physical mode predicts the data's torques; a plain projection does not.

    Horizontal 2-DOF arm, plant 1.5 × the prior: the masses are unidentifiable and stay
    at the prior, so the raw estimate is not physical. The constrained mode is physical
    and predicts the torque of fresh states to 1e-3 of the largest; the body-wise
    projection is 10 × worse.
    """
    from tsctl.identification.constrained import ConstrainedMode

    r = robot("citedi_2dof")
    model, data = r.model, r.model.createData()
    x0 = dynamic_parameters(model)
    truth = 1.5 * x0
    scale = prior_scale(model, r.torque_limit, 1.0, friction=None)
    est = ParameterEstimator(x0, scale, np.full(2, 1e-3))
    for q, v, a in _states(r, 200, seed=9):
        Y = torque_regressor(model, data, q, v, a)
        est.add(Y, Y @ truth, np.ones(2, bool))
    x = est.solve()
    assert not is_consistent(x)
    eps = np.full(2, 1e-8)
    mode = ConstrainedMode(x0, scale, x0.size, eps, iterations=20)
    theta = mode.solve((x - x0) / scale, est.information())
    assert is_consistent(theta, 0.99e-8)
    plain = project(x, eps)

    def worst(th):
        errs = [torque_regressor(model, data, q, v, a) @ (th - truth)
                for q, v, a in _states(r, 20, seed=10)]
        return np.abs(errs).max() / np.abs([torque_regressor(model, data, q, v, a) @ truth
                                            for q, v, a in _states(r, 20, seed=10)]).max()

    assert worst(theta) < 1e-3
    assert worst(plain) > 10 * worst(theta)


def test_margin_rule_follows_the_evidence():
    """The margin and the trust test follow the evidence.

    μ is μ_min without enough rows, μ_max − (kσ + r̄)/τ^max with them, clipped; a model
    is trusted only with enough rows and every residual under trust × τ^max.
    """
    from tsctl.identification import MarginRule

    rule = MarginRule(low=0.7, high=0.95, sigmas=3.0, min_rows=200, trust=0.01, adopt_rows=50)
    limit = np.array([4.0, 1.0])
    small, zero = np.array([0.004, 0.001]), np.zeros(2)
    enough, few = np.array([200, 200]), np.array([200, 199])
    assert rule.margin(small, zero, limit, few) == 0.7
    assert rule.margin(small, zero, limit, enough) == pytest.approx(0.95 - 0.003)
    assert rule.margin(small, np.array([0.0, 0.5]), limit, enough) == 0.7  # clipped
    assert rule.trusted(np.array([0.039, 0.009]), limit, np.array([50, 50]))
    assert not rule.trusted(np.array([0.039, 0.011]), limit, np.array([50, 50]))
    assert not rule.trusted(zero, limit, np.array([50, 49]))
    assert rule.trusted(zero, limit, np.array([90, 10]))  # counted in total by default
    assert not rule.trusted(zero, limit, np.array([0, 0]))
    # rows counted per joint: 300 rows on one joint and 10 on the other are not enough
    per = MarginRule(adopt_rows=50, per_joint=True)
    assert not per.trusted(zero, limit, np.array([300, 10]))
    assert per.trusted(zero, limit, np.array([300, 0]))  # a joint that never moved
    assert not per.trusted(zero, limit, np.array([0, 0]))
    # one that moved a little long ago is not asked for rows; one moving now is
    assert per.trusted(zero, limit, np.array([300, 12]), moving=np.array([True, False]))
    assert not per.trusted(zero, limit, np.array([300, 12]), moving=np.array([True, True]))
    # the noise the fit measures is discounted: 0.05 residual of which 0.049 is noise
    assert rule.trusted(np.array([0.05, 0.0]), limit, np.array([50, 50]),
                        noise_rms=np.array([0.049, 0.0]))
    assert not rule.trusted(np.array([0.05, 0.0]), limit, np.array([50, 50]))
    assert not rule.trusted(zero, limit, np.array([50, 50]), std=np.array([0.02, 0.0]))
    with pytest.raises(tsctl_errors.ConfigError):
        MarginRule(low=0.96)


def test_a_clearly_better_model_is_trusted_whatever_its_absolute_residual():
    """A model leaving half the residual of the model in use is adopted, even above trust.

    The model in use explains the recent rows to 0.5 N·m on joint 1 (12 % of its limit):
    a model leaving 0.2 N·m is trusted although 0.2 exceeds trust × τ^max = 0.04; one
    leaving 0.3 (more than half) is not, nor one whose uncertainty is that large, nor any
    when the model in use is itself within the bound (nothing to correct). Its residual
    still narrows the margin.
    """
    from tsctl.identification import MarginRule

    rule = MarginRule(trust=0.01, adopt_rows=50, sigmas=3.0)
    limit, rows = np.array([4.0, 1.0]), np.array([50, 50])
    in_use = np.array([0.5, 0.005])
    assert rule.trusted(np.array([0.2, 0.004]), limit, rows, residual_in_use=in_use)
    assert not rule.trusted(np.array([0.2, 0.004]), limit, rows)  # no comparison given
    assert not rule.trusted(np.array([0.3, 0.004]), limit, rows, residual_in_use=in_use)
    assert not rule.trusted(np.array([0.2, 0.004]), limit, rows, std=np.array([0.1, 0.0]),
                            residual_in_use=in_use)
    assert not rule.trusted(np.array([0.2, 0.004]), limit, np.array([10, 10]),
                            residual_in_use=in_use)  # not enough rows
    assert not rule.trusted(np.array([0.05, 0.004]), limit, rows,
                            residual_in_use=np.array([0.03, 0.005]))
    # trusted, but its residual is charged against the margin: 0.95 - 0.2 / 4
    assert rule.margin(np.zeros(2), np.array([0.2, 0.004]), limit, np.array([300, 300])) \
        == pytest.approx(0.90)


def test_a_joint_the_evidence_leaves_uncertain_does_not_veto_a_better_model():
    """A joint whose prediction is uncertain is left out of the trust test, and is unsure.

    Joint 1 moves and the model in use misses it (0.5 N·m of 4); the identified model
    explains it (0.01). Joint 2 is held at rest in stiction: no model explains it, the
    prediction's 3σ is 0.06 N·m of 1, above the bound (0.01) and the model in use's
    residual there (0). Before, joint 2 vetoed the model; now it is unsure, the adopted
    model keeps the estimate's rows on it, and the model is trusted. A model worse than
    the one in use on a joint it is sure of is still refused, and one that improves no
    joint it is sure of too.
    """
    from tsctl.identification import MarginRule

    rule = MarginRule(trust=0.01, adopt_rows=50, sigmas=3.0)
    limit, rows = np.array([4.0, 1.0]), np.array([60, 60])
    mine, std, in_use = np.array([0.01, 0.0]), np.array([0.001, 0.02]), np.array([0.5, 0.0])
    np.testing.assert_array_equal(rule.unsure(std, limit, residual_in_use=in_use),
                                  [False, True])
    assert rule.trusted(mine, limit, rows, std=std, residual_in_use=in_use)
    assert not rule.trusted(np.array([0.01, 0.03]), limit, rows, std=np.array([0.001, 0.0]),
                            residual_in_use=in_use)  # joint 2 sure and worse than in use
    assert not rule.trusted(mine, limit, rows, std=np.array([0.3, 0.02]),
                            residual_in_use=in_use)  # joint 1 unsure too: nothing gained


@pytest.mark.parametrize("make", [
    lambda m: m.AdaptationOptions(update_period="x"),
    lambda m: m.AdaptationOptions(identification={"cutoff": 5.0}),
    lambda m: m.IdentificationOptions(forgetting="a"),
    lambda m: m.IdentificationOptions(order=2.5),
    lambda m: m.MarginRule(low="a"),
    lambda m: m.MarginRule(min_rows=1.5),
    lambda m: m.MarginRule(rise=0.0),
])
def test_option_records_refuse_bad_values(make):
    """Every option record refuses a bad value with a one-line ConfigError."""
    import tsctl.identification as m

    with pytest.raises(tsctl_errors.ConfigError):
        make(m)


def test_adapt_refuses_a_dict():
    """``controller.adapt({...})`` is a ConfigError, not an AttributeError."""
    from scenarios import paper_reference

    import tsctl

    controller = tsctl.TimeScalingController(robot("citedi_2dof"), paper_reference())
    with pytest.raises(tsctl_errors.ConfigError, match="AdaptationOptions"):
        controller.adapt({"update_period": 0.1})


POINT_MASS = """<?xml version="1.0"?>
<robot name="pm">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.25 0 0"/><mass value="1.0"/>
    <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.2 0 0"/><mass value="0.5"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit effort="20" velocity="10" lower="-3" upper="3"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.5 0 0"/><axis xyz="0 0 1"/>
    <limit effort="10" velocity="10" lower="-3" upper="3"/></joint>
</robot>
"""


def test_adapt_on_a_point_mass_link(tmp_path):
    """A link that is a point mass (a rank-1 pseudo-inertia) adapts without error.

    The physical mode starts from the nearest pseudo-inertia above its floor; every
    model it uses is physical.
    """
    import tsctl
    from tsctl.paths import Circle
    from tsctl.timing import PaperTiming

    path = tmp_path / "pm.urdf"
    path.write_text(POINT_MASS)
    r = tsctl.load_robot(str(path))
    controller = tsctl.TimeScalingController(
        r, tsctl.Reference(Circle(center=np.zeros(2), radius=0.5, speed=2.0), PaperTiming()))
    controller.adapt()
    res = tsctl.simulate(controller, duration=0.5)
    # updates start every 50 steps and land `latency` steps later: the 10th, started at
    # the run's last step, has not landed
    assert res.adaptation["theta"].shape[0] == 9
    latency = controller.adaptation.options.latency
    np.testing.assert_allclose(res.adaptation["t"], (np.arange(1, 10) * 50 + latency) * 1e-3)
    for theta in res.adaptation["theta"]:  # physical: J ⪰ 0 (the prior's is singular)
        for b in range(2):
            assert np.linalg.eigvalsh(pseudo_inertia(theta[10 * b:10 * b + 10])).min() > -1e-12


def test_momentum_terms_take_four_regressor_calls(monkeypatch):
    """(Y_p, Y_h) need four regressor calls (a gravity-free copy gives M(q)w in one).

    And they still match the definitions: Y_p θ = M(q) q̇ from CRBA.
    """
    import tsctl.identification.regressor as reg

    r = robot("panda")
    calls = []
    original = reg.torque_regressor
    monkeypatch.setattr(reg, "torque_regressor", lambda *a: calls.append(1) or original(*a))
    terms = reg.MomentumRegressor(r.model, r.pin_q)
    q, v = r.q_initial + 0.1, np.linspace(-1.0, 1.0, r.dof)
    y_p, _ = terms.terms(q, v)
    assert len(calls) == 4
    M = pin.crba(r.model, r.model.createData(), r.pin_q(q))
    M = np.triu(M) + np.triu(M, 1).T
    np.testing.assert_allclose(y_p @ dynamic_parameters(r.model), M @ v, atol=1e-9)


def test_forgetting_discounts_the_data_and_never_the_prior():
    """Forgetting ρ < 1 weights the rows by ρ^(age) and the prior by 1: unseen, it stays.

    The estimate is the ρ-weighted least squares of the rows, with the prior at full
    weight; a direction no row excites keeps its prior mean and variance. One parameter
    is seen by rows y_k = φ_k x + e, the other never: in the normalised
    coordinate z = (x - x0)/s the posterior is z = Σ ρ^(N-k) a_k b_k / (1 + Σ ρ^(N-k) a_k²),
    a_k = φ_k s / σ, b_k = (y_k - φ_k x0) / σ, variance s² / (1 + Σ ρ^(N-k) a_k²); the
    unseen one keeps x0 and s². Forgetting the prior too would shrink its 1 by ρ^N.
    """
    x0, scale, sigma, rho = np.array([2.0, -1.0]), np.array([0.5, 3.0]), 0.1, 0.8
    est = ParameterEstimator(x0, scale, np.array([sigma]), forgetting=rho)
    rng = np.random.default_rng(7)
    phi = rng.uniform(0.5, 1.5, 40)
    y = np.where(np.arange(40) < 20, 2.6, 1.4) * phi  # the parameter changes half way
    for p, target in zip(phi, y, strict=True):
        est.add(np.array([[p, 0.0]]), np.array([target]), np.ones(1, bool))
    x, cov = est.solve(), est.covariance()
    w = rho ** np.arange(39, -1, -1)  # weight of row k after the last update
    a, b = phi * scale[0] / sigma, (y - phi * x0[0]) / sigma
    info = 1.0 + np.sum(w * a * a)
    assert x[0] == pytest.approx(x0[0] + scale[0] * np.sum(w * a * b) / info, rel=1e-12)
    assert cov[0, 0] == pytest.approx(scale[0] ** 2 / info, rel=1e-12)
    assert x[1] == x0[1] and cov[1, 1] == pytest.approx(scale[1] ** 2, rel=1e-12)
    assert abs(x[0] - 1.4) < abs(x[0] - 2.6)  # ρ = 0.8 follows the recent rows
    steady = ParameterEstimator(x0, scale, np.array([sigma]))  # ρ = 1: every row alike
    for p, target in zip(phi, y, strict=True):
        steady.add(np.array([[p, 0.0]]), np.array([target]), np.ones(1, bool))
    assert steady.solve()[0] > x[0] + 0.3


def test_the_identifier_forgets_per_sample_as_its_option_says():
    """IdentificationOptions.forgetting ρ per sample reaches the estimator as ρ^decimation."""
    r = robot("citedi_2dof")
    identifier = Identifier(r, 1e-3, IdentificationOptions(forgetting=0.99))
    assert identifier.decimation == 5  # 200 Hz samples of a 1 kHz loop
    assert identifier.estimator.forgetting == pytest.approx(0.99 ** 5)
    assert Identifier(r, 1e-3).estimator.forgetting == 1.0


def _identify_armature(name: str, seconds: float) -> tuple:
    """Identify a plant whose rotors add 30 % to each joint's inertia at q = 0.

    The estimate is the URDF (no armature). The arm follows a sum of sinusoids under a
    stiff computed torque on the plant's own model, integrated as tsctl's plant is
    (semi-implicit Euler); the identifier sees q and the torque. Returns the robot, the
    plant model, the true armature, the identifier and its x̂.
    """
    r = robot(name)
    n, dt = r.dof, 1e-3
    plant = r.model.copy()
    rigid = np.diag(pin.crba(plant, plant.createData(), pin.neutral(plant))).copy()
    truth = 0.3 * rigid
    plant.armature = truth
    data = plant.createData()
    ident = Identifier(r, dt, IdentificationOptions())
    rng = np.random.default_rng(1)
    w, phase = rng.uniform(1.0, 4.0, n), rng.uniform(0.0, 2 * np.pi, n)
    q, v = r.q_initial.copy(), np.zeros(n)
    for k in range(int(seconds / dt)):
        t = k * dt
        qd = r.q_initial + 0.6 * np.sin(w * t + phase)
        vd, ad = 0.6 * w * np.cos(w * t + phase), -0.6 * w * w * np.sin(w * t + phase)
        a = ad + 400.0 * (qd - q) + 40.0 * (vd - v)
        tau = pin.rnea(plant, data, r.pin_q(q), v, a) + r.friction.torque(v)
        ident.observe(q, v, tau / r.command_gain)
        v = v + dt * a
        q = q + dt * v
    return r, plant, truth, ident, ident.estimator.solve()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["citedi_2dof", "panda"])
def test_the_identifier_recovers_the_armature(name):
    """A plant's armature, which no URDF carries, is recovered to 2 % where it is separable.

    Where the motion separates it from the links' inertia (its posterior standard
    deviation below 5 % of it), and M̂ + diag(â) is the plant's M to 1 %. A joint's
    armature adds to M_ii only; the first joint's is exactly the first link's inertia
    about the same axis, which nothing separates (on the 2-DOF arm; nearly so on
    Panda's joints 1 and 3 under this motion): there the posterior keeps a large
    standard deviation, and only the sum is determined (the M test).
    """
    r, plant, truth, ident, x = _identify_armature(name, 10.0)
    k, n = ident.inertial, r.dof
    lam = ident.estimator.information()
    lam = np.tril(lam) + np.tril(lam, -1).T
    std = np.sqrt(np.diag(np.linalg.inv(lam)))[k:k + n] * ident.estimator.scale[k:k + n]
    separated = std < 0.05 * truth
    assert separated.sum() >= (1 if n == 2 else 4), std / truth
    error = np.abs(x[k:k + n] - truth) / truth
    assert np.all(error[separated] <= 0.02), (error, std / truth)
    identified = model_with(r.model, x[:k + n])
    assert np.allclose(identified.armature, np.maximum(x[k:k + n], 0.0))
    data, mine = plant.createData(), identified.createData()
    for q in np.random.default_rng(2).uniform(-np.pi, np.pi, (10, n)):
        M = pin.crba(plant, data, r.pin_q(q))
        assert np.linalg.norm(pin.crba(identified, mine, r.pin_q(q)) - M, 2) \
            <= 0.01 * np.linalg.norm(M, 2)
