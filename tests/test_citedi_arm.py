"""The CITEDI 2-DOF URDF reproduces the paper's voltage-space model (30)-(33)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pinocchio as pin
import pytest
from scenarios import load_script

from tsctl._tomllib import tomllib  # the standard library one on Python >= 3.11

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "fit_citedi_arm.py"
URDF = ROOT / "tsctl" / "robot" / "shipped" / "citedi_2dof.urdf"
SIDECAR = ROOT / "tsctl" / "robot" / "shipped" / "citedi_2dof.tsctl.toml"


@pytest.fixture(scope="module")
def script() -> ModuleType:
    """Import the fit script as a module."""
    return load_script("fit_citedi_arm")


@pytest.fixture(scope="module")
def model() -> pin.Model:
    """Load the URDF as a Pinocchio model."""
    return pin.buildModelFromUrdf(str(URDF))


@pytest.fixture(scope="module")
def gains() -> np.ndarray:
    """Read ``(k1, k2)`` [N·m/V] from the sidecar."""
    with open(SIDECAR, "rb") as stream:
        joints = tomllib.load(stream)["joints"]
    return np.array([joints["joint1"]["command_gain"], joints["joint2"]["command_gain"]])


def voltage_model(model: pin.Model, k: np.ndarray, q: np.ndarray,
                  v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return ``K^-1 M(q)`` and ``K^-1 C(q, v) v`` of the URDF."""
    data = model.createData()
    mass = pin.crba(model, data, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    return mass / k[:, None], pin.nonLinearEffects(model, data, q, v) / k


def paper_model(th: np.ndarray, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return ``Mbar(q)`` (30) and ``Cbar(q, v) v`` (31) for theta1..theta6."""
    c, s = np.cos(q[1]), np.sin(q[1])
    mbar = np.array([[th[0] + 2 * th[1] * c, th[2] + th[1] * c], [th[3] + th[4] * c, th[5]]])
    cbar = np.array([[-th[1] * s * v[1], -th[1] * s * (v[0] + v[1])], [th[4] * s * v[0], 0.0]])
    return mbar, cbar @ v


def samples(n: int = 8) -> list[tuple[np.ndarray, np.ndarray]]:
    """Seeded random ``(q, qdot)`` pairs [rad, rad/s]."""
    rng = np.random.default_rng(20240527)
    return [(rng.uniform(-np.pi, np.pi, 2), rng.uniform(-10.0, 10.0, 2)) for _ in range(n)]


def test_urdf_structure(model: pin.Model, gains: np.ndarray) -> None:
    """The URDF has joints joint1, joint2, a tool frame and effort limits k_i * 2 V."""
    assert model.nq == model.nv == 2
    assert [model.names[i] for i in range(1, model.njoints)] == ["joint1", "joint2"]
    assert model.existFrame("tool")
    np.testing.assert_allclose(model.effortLimit, 2.0 * gains, rtol=1e-9)


def test_gravity_is_zero(model: pin.Model) -> None:
    """The arm is horizontal: g(q) = 0 at any q."""
    data = model.createData()
    for q, _ in samples():
        np.testing.assert_allclose(pin.computeGeneralizedGravity(model, data, q), 0.0, atol=1e-12)


def test_reproduces_fitted_theta(script: ModuleType, model: pin.Model, gains: np.ndarray) -> None:
    """K^-1 M and K^-1 C qdot of the URDF reproduce the fitted theta1..theta6 (30)-(31)."""
    _, fitted, _ = script.fit_inertial()
    for q, v in samples():
        mbar, cv = voltage_model(model, gains, q, v)
        mbar_ref, cv_ref = paper_model(fitted, q, v)
        np.testing.assert_allclose(mbar, mbar_ref, rtol=1e-9, atol=0)
        np.testing.assert_allclose(cv, cv_ref, rtol=1e-9, atol=1e-9 * np.abs(cv_ref).max())


def test_matches_table_within_residual(script: ModuleType, model: pin.Model,
                                       gains: np.ndarray) -> None:
    """theta1..theta6 read off the URDF differ from Table 1 by the reported residuals."""
    _, _, residual = script.fit_inertial()
    m0, _ = voltage_model(model, gains, np.zeros(2), np.zeros(2))
    m90, _ = voltage_model(model, gains, np.array([0.0, np.pi / 2]), np.zeros(2))
    urdf_theta = np.array([m90[0, 0], m0[0, 1] - m90[0, 1], m90[0, 1], m90[1, 0],
                           m0[1, 0] - m90[1, 0], m90[1, 1]])
    table = script.THETA_TABLE[:6]
    deviation = np.abs(urdf_theta / table - 1.0)
    assert np.all(deviation <= np.abs(residual) + 1e-9)
    assert np.sqrt(np.mean(deviation**2)) < 0.05


def test_sidecar_friction_is_scaled_table(script: ModuleType, gains: np.ndarray) -> None:
    """The sidecar friction is k_i times theta7..theta12 and the limit is 2 V (40)."""
    with open(SIDECAR, "rb") as stream:
        joints = tomllib.load(stream)["joints"]
    th = script.THETA_TABLE
    for i, name in enumerate(("joint1", "joint2")):
        entry = joints[name]
        assert entry["command_limit"] == pytest.approx(2.0)
        np.testing.assert_allclose(
            [entry["viscous"], entry["coulomb_positive"], entry["coulomb_negative"]],
            gains[i] * np.array([th[6 + i], th[8 + 2 * i], th[9 + 2 * i]]), rtol=1e-9)


def test_generated_files_are_current() -> None:
    """``fit_citedi_arm.py --check`` finds the committed URDF, sidecar and docs current."""
    result = subprocess.run([sys.executable, str(SCRIPT), "--check"], capture_output=True,
                            text=True, check=False)
    assert result.returncode == 0, result.stderr
