"""The estimated model as the controllers see it (tsctl.control.model): adopted rows."""

import numpy as np
import pinocchio as pin
from scenarios import robot

from tsctl.control.kernels import FEEDBACK_INERTIA
from tsctl.control.model import EstimatedModel
from tsctl.identification import dynamic_parameters
from tsctl.robot.friction import Friction


def _heavier(estimate, seed=0):
    """θ of ``estimate`` with every body 1.5x heavier and friction that is not the robot's."""
    theta = 1.5 * dynamic_parameters(estimate.robot.model)
    n = estimate.robot.dof
    rng = np.random.default_rng(seed)
    friction = Friction(viscous=rng.uniform(0.1, 1.0, n),
                        coulomb_positive=rng.uniform(0.1, 1.0, n),
                        coulomb_negative=rng.uniform(0.1, 1.0, n))
    return theta, friction


def test_own_joints_keep_the_estimates_rows_and_the_others_take_the_new_parameters():
    """Rows of own_joints are the given estimate's M, h, friction; the others the new model's."""
    r = robot("ur5")
    given, new, mixed = EstimatedModel(r), EstimatedModel(r), EstimatedModel(r)
    theta, friction = _heavier(new)
    new.own_model()
    new.set_parameters(theta, friction)
    mixed.own_model()
    own = np.array([False, False, True, False, False, True])
    mixed.adopt(mixed.prepare_parameters(theta, friction, own_joints=own))
    rng = np.random.default_rng(1)
    for _ in range(5):
        q, v, a = (rng.uniform(-2.0, 2.0, r.dof) for _ in range(3))
        nle, M = (x.copy() for x in mixed.dynamics_terms(q, v))
        nle_g, M_g = (x.copy() for x in given.dynamics_terms(q, v))
        nle_n, M_n = (x.copy() for x in new.dynamics_terms(q, v))
        np.testing.assert_allclose(nle[own], nle_g[own], atol=1e-12)
        np.testing.assert_allclose(nle[~own], nle_n[~own], atol=1e-12)
        np.testing.assert_allclose(M[own], M_g[own], atol=1e-12)
        np.testing.assert_allclose(M[~own], M_n[~own], atol=1e-12)
        # the feedback law factors the identified model's M̂ (symmetric), not the mixed one
        np.testing.assert_allclose(mixed.kernel_model[FEEDBACK_INERTIA:], M_n, atol=1e-12)
        assert np.isnan(new.kernel_model[FEEDBACK_INERTIA:]).all()
        np.testing.assert_allclose(mixed.mass_matrix(q), M, atol=1e-12)
        np.testing.assert_allclose(mixed.inverse_dynamics(q, v, a), M @ a + nle, atol=1e-9)
        f, f_g, f_n = mixed.friction_torque(v), given.friction_torque(v), new.friction_torque(v)
        np.testing.assert_allclose(f, np.where(own, f_g, f_n))
    rows = mixed.kernel_model
    np.testing.assert_array_equal(rows[0, own], r.friction.viscous[own])
    np.testing.assert_array_equal(rows[0, ~own], friction.viscous[~own])


def test_without_own_joints_the_adopted_model_is_the_new_parameters_alone():
    """No own_joints: every row is the new parameters' (M̂ symmetric, RNEA = M̂a + ĥ)."""
    r = robot("ur5")
    estimate = EstimatedModel(r)
    estimate.own_model()
    theta, friction = _heavier(estimate)
    estimate.adopt(estimate.prepare_parameters(theta, friction))
    model = r.model.copy()
    for i in range(1, model.njoints):
        model.inertias[i] = pin.Inertia.FromDynamicParameters(theta[10 * i - 10:10 * i])
    q = np.linspace(-1.0, 1.0, r.dof)
    np.testing.assert_allclose(estimate.mass_matrix(q), pin.crba(model, model.createData(), q),
                               atol=1e-12)
    assert not estimate.own_joints.any()
