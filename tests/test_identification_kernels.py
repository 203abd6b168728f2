"""The identifier's compiled arithmetic against numpy and scipy, and its bits on any CPU.

Each kernel of :mod:`tsctl.identification.kernels` is checked against an independent
numpy (LAPACK) computation of the same quantity; the physical mode's Gauss-Newton
iteration against a numpy transcription of the same iteration. The last test runs an
adaptive closed loop under several OpenBLAS kernels and numpy dispatch levels, each in
its own process, and compares the records bit for bit.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import savgol_coeffs

from tsctl.identification import kernels as K
from tsctl.identification.consistency import pseudo_inertia, pseudo_inertias
from tsctl.identification.constrained import ConstrainedMode, body_theta
from tsctl.identification.smoothing import LocalFit, savgol

RNG = np.random.default_rng(20261219)


def _spd(p: int, rows: int = 200) -> np.ndarray:
    x = RNG.normal(size=(rows, p))
    return x.T @ x + np.eye(p)


def test_cholesky_and_solves_match_lapack():
    """L Lᵀ = A to rounding, the solves match numpy's; a matrix that is not PD is refused."""
    for p in (1, 4, 26, 91):
        A = _spd(p)
        L = np.zeros((p, p))
        assert K.cholesky(A, L)
        np.testing.assert_allclose(L, np.linalg.cholesky(A), rtol=1e-12, atol=1e-12)
        b = RNG.normal(size=p)
        x = np.empty(p)
        K.cho_solve(L, b, x)
        np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-10)
        K.forward(L, b, x)
        np.testing.assert_allclose(L @ x, b, rtol=1e-12, atol=1e-12)
        K.backward(L, b, x)
        np.testing.assert_allclose(L.T @ x, b, rtol=1e-12, atol=1e-12)
    A = np.diag([1.0, -1.0, 2.0])
    assert not K.cholesky(A, np.zeros((3, 3)))
    assert not K.cholesky(np.full((2, 2), np.nan), np.zeros((2, 2)))


def test_information_update_matches_its_definition():
    """Λ_d ← ρΛ_d + ΦᵀΦ/σ² (scaled), η ← ρη + Φᵀ(y − Φx0)/σ², over the selected rows only.

    The forgetting discounts the data's information only: the prior (the identity added
    at the solve) is never discounted.
    """
    n, p = 7, 30
    scale, x0 = RNG.uniform(0.5, 2.0, p), RNG.normal(size=p)
    info, eta = np.zeros((p, p)), np.zeros(p)
    ref_info, ref_eta = np.zeros((p, p)), np.zeros(p)
    rho = 0.9
    for _ in range(5):
        phi = RNG.normal(size=(n, p))
        phi[:, :5] = 0.0  # zero columns are skipped, not mis-added
        y, noise = RNG.normal(size=n), RNG.uniform(0.1, 1.0, n)
        rows = RNG.random(n) < 0.7
        added = K.add_rows(info, eta, phi, y, rows, scale, noise, x0, rho, np.empty(p))
        assert added == rows.sum()
        a = phi[rows] * scale / noise[rows, None]
        b = (y[rows] - phi[rows] @ x0) / noise[rows]
        ref_info, ref_eta = rho * ref_info + a.T @ a, rho * ref_eta + a.T @ b
    np.testing.assert_allclose(np.tril(info), np.tril(ref_info), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(eta, ref_eta, rtol=1e-12, atol=1e-12)
    L, z = np.zeros((p, p)), np.empty(p)
    assert K.posterior_mean(info, eta, L, z)  # Λ = I + Λ_d: the prior is not forgotten
    lam = np.eye(p) + ref_info
    np.testing.assert_allclose(z, np.linalg.solve(lam, ref_eta), rtol=1e-9)
    phi = RNG.normal(size=(n, p))
    std = np.empty(n)
    K.prediction_std(L, phi, scale, np.empty(p), std)
    a = phi * scale
    np.testing.assert_allclose(std, np.sqrt(np.einsum("ij,ji->i", a, np.linalg.solve(lam, a.T))),
                               rtol=1e-10)


def test_no_rows_leave_the_information_untouched():
    """With no selected row, forgetting does not act either (nothing was observed)."""
    info, eta = np.eye(3), np.ones(3)
    added = K.add_rows(info, eta, np.ones((2, 3)), np.ones(2), np.zeros(2, bool), np.ones(3),
                       np.ones(2), np.zeros(3), 0.5, np.empty(3))
    assert added == 0
    np.testing.assert_array_equal(info, np.eye(3))
    np.testing.assert_array_equal(eta, np.ones(3))


def test_body_thetas_match_the_numpy_reference():
    """θ(p) and dθ/dp of every body, compiled, equal body_theta's; the Jacobian by differences."""
    nb = 5
    p = RNG.normal(size=nb * 10)
    eps = RNG.uniform(1e-6, 1e-3, nb)
    theta, jac = np.empty(nb * 10), np.empty((nb, 10, 10))
    K.body_thetas(p, eps, theta, jac)
    ref_theta, ref_jac = body_theta(p.reshape(nb, 10), eps)
    np.testing.assert_allclose(theta, ref_theta.reshape(-1), rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(jac, ref_jac, rtol=1e-13, atol=1e-14)
    h = 1e-6
    for k in range(10):
        dp = np.zeros(nb * 10)
        dp[k] = h
        up, down = np.empty(nb * 10), np.empty(nb * 10)
        K.body_thetas(p + dp, eps, up, np.empty((nb, 10, 10)))
        K.body_thetas(p - dp, eps, down, np.empty((nb, 10, 10)))
        np.testing.assert_allclose((up - down)[:10] / (2 * h), jac[0, :, k], atol=1e-7)


def test_pseudo_inertia_round_trip():
    """J of θ, and θ of J, as the numpy functions of consistency.py."""
    theta = RNG.normal(size=10)
    J, back = np.empty((4, 4)), np.empty(10)
    K.pseudo_inertia(theta, J)
    np.testing.assert_allclose(J, pseudo_inertia(theta), atol=1e-15)
    K.from_pseudo_inertia(J, back)
    np.testing.assert_allclose(back, theta, atol=1e-14)


def test_jacobi_eigenvalues_match_lapack():
    """The 4×4 symmetric eigen-decomposition: eigenvalues as numpy's, V orthonormal."""
    for _ in range(5):
        A = RNG.normal(size=(4, 4))
        A = A + A.T
        w, V = np.empty(4), np.empty((4, 4))
        K.jacobi_eigh(A, w, V)
        np.testing.assert_allclose(np.sort(w), np.linalg.eigvalsh(A), atol=1e-12)
        np.testing.assert_allclose(V @ np.diag(w) @ V.T, A, atol=1e-12)
        np.testing.assert_allclose(V.T @ V, np.eye(4), atol=1e-12)


def _reference_mode(mode: ConstrainedMode, z_hat: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """The damped Gauss-Newton step of the physical mode in numpy (the kernel's oracle)."""
    k, s = mode.inertial, mode.scale
    nb = k // 10

    def z_of(p, free):
        theta, blocks = body_theta(p.reshape(nb, 10), mode.eps)
        jac = np.zeros((z_hat.size, z_hat.size))
        for b in range(nb):
            jac[10 * b:10 * b + 10, 10 * b:10 * b + 10] = blocks[b]
        jac[:k] /= s[:k, None]
        jac[k:, k:] = np.eye(free.size)
        return np.r_[(theta.reshape(-1) - mode.x0[:k]) / s[:k], free], jac

    x_hat = mode.x0 + s * z_hat
    if np.all(np.linalg.eigvalsh(pseudo_inertias(x_hat[:k]))[:, 0] > mode.eps):
        return x_hat
    p, free = mode._p.copy(), mode._free.copy()
    z, jac = z_of(p, free)
    cost = (z - z_hat) @ lam @ (z - z_hat)
    damping = 1e-6
    for _ in range(mode.iterations):
        H, g = jac.T @ lam @ jac, jac.T @ (lam @ (z - z_hat))
        while True:
            step = np.linalg.solve(H + damping * np.diag(np.diag(H) + 1e-12), -g)
            p_new, f_new = p + step[:k], free + step[k:]
            z_new, jac_new = z_of(p_new, f_new)
            new = (z_new - z_hat) @ lam @ (z_new - z_hat)
            if new <= cost or damping > 1e6:
                break
            damping *= 10.0
        if not new <= cost:
            break
        converged = cost - new <= 1e-9 * cost
        p, free, z, jac, cost = p_new, f_new, z_new, jac_new, new
        damping = max(damping / 10.0, 1e-9)
        if converged:
            break
    return mode.x0 + s * z


@pytest.mark.parametrize("iterations", [1, 5])
def test_physical_mode_matches_the_numpy_iteration(iterations):
    """An unphysical estimate: the compiled mode is the numpy iteration's, to rounding."""
    from tsctl.identification.parameters import dynamic_parameters, prior_scale
    from tsctl.robot import load_robot

    r = load_robot("panda")
    x0 = dynamic_parameters(r.model)
    x0 = np.r_[x0, np.full(3 * r.dof, 0.5)]
    scale = np.r_[prior_scale(r.model, r.torque_limit, 1.0, None), np.full(3 * r.dof, 0.2)]
    eps = 1e-6 * np.maximum(x0[:70:10], 1e-3)
    z_hat = RNG.normal(size=x0.size) * 3.0  # far from the prior: unphysical bodies
    lam = _spd(x0.size, 300) * 0.1
    mode = ConstrainedMode(x0, scale, 70, eps, iterations=iterations)
    want = _reference_mode(mode, z_hat, lam)
    got = mode.solve(z_hat, lam)
    assert not mode.physical
    np.testing.assert_allclose(got, want, rtol=1e-7, atol=1e-9)
    J = pseudo_inertias(got[:70])
    assert np.all(np.linalg.eigvalsh(J)[:, 0] >= eps * (1 - 1e-9))


def test_savgol_coefficients_match_scipy():
    """The compiled Savitzky-Golay coefficients are scipy's (use='dot'), to rounding."""
    for width, order, deriv, pos in [(101, 3, 0, 50), (101, 3, 1, 50), (101, 3, 1, 0),
                                     (101, 3, 1, 100), (11, 2, 1, 3), (41, 4, 1, 20)]:
        got = savgol(width, order, deriv, pos, 1e-3)
        want = savgol_coeffs(width, order, deriv=deriv, delta=1e-3, pos=pos, use="dot")
        np.testing.assert_allclose(got, want, rtol=1e-8, atol=1e-10 * np.abs(want).max())


def test_fit_noise_is_the_residual_of_the_least_squares_fit():
    """σ̂_q of a window is ‖w − Hw‖/√(W − o − 1), H the polynomial fit's hat matrix."""
    fit = LocalFit(2, 50, 3, 1e-3)
    t = np.arange(101) * 1e-3
    window = np.c_[np.sin(3 * t), t ** 3] + RNG.normal(0, 1e-4, (101, 2))
    q, v, _, noise = fit.sample(window)
    V = np.vander(t - t[50], 4)
    hat = V @ np.linalg.lstsq(V, window, rcond=None)[0]
    np.testing.assert_allclose(noise, np.sqrt(((window - hat) ** 2).sum(0) / 97), rtol=1e-8)
    np.testing.assert_allclose(q, hat[50], rtol=1e-10)
    np.testing.assert_allclose(v[0], 3 * np.cos(3 * t[50]), rtol=1e-3)


CASE = """
import hashlib, numpy as np, tsctl
from tsctl.paths import Circle
from tsctl.timing import PaperTiming
r = tsctl.load_robot("panda")
est, plant = tsctl.estimate_and_plant(r, tsctl.ModelError(payload_mass=3.0))
ref = tsctl.Reference(Circle(center=r.q_initial, radius=0.4, speed=12.0, joints=(0, 2)),
                      PaperTiming())
c = tsctl.LookaheadController(est, ref, gains=tsctl.TrackingGains(400.0, 40.0))
c.adapt()
res = tsctl.simulate(c, plant, duration=1.5)
h = hashlib.sha256()
for key in ("t", "theta", "margin", "residual", "std"):
    h.update(np.ascontiguousarray(res.adaptation[key]).tobytes())
h.update(res.q.tobytes())
print(h.hexdigest(), res.adaptation["theta"].shape[0])
"""


@pytest.mark.slow
def test_adaptive_run_is_the_same_under_every_blas_kernel_and_simd_level():
    """An adaptive Panda run gives the same bits under OpenBLAS's Haswell, SkylakeX and
    Sandybridge kernels and with numpy's AVX-512 dispatch off: the identifier's arithmetic
    does not depend on the BLAS build or the CPU's vector extensions.
    """
    root = Path(__file__).resolve().parents[1]
    variants = {"default": {}, "haswell": {"OPENBLAS_CORETYPE": "Haswell"},
                "skylakex": {"OPENBLAS_CORETYPE": "SkylakeX"},
                "sandybridge": {"OPENBLAS_CORETYPE": "Sandybridge"},
                "no-avx512": {"NPY_DISABLE_CPU_FEATURES": "AVX512F AVX512CD AVX512_SKX "
                                                          "AVX512_CLX AVX512_CNL AVX512_ICL "
                                                          "AVX512_SPR X86_V4"}}
    digests = {}
    for label, extra in variants.items():
        env = {**os.environ, **extra}
        out = subprocess.run([sys.executable, "-c", CASE], capture_output=True, text=True,
                             cwd=root, env=env, timeout=600)
        assert out.returncode == 0, (label, out.stderr[-2000:])
        digests[label] = out.stdout.split()
    first = digests["default"]
    assert int(first[1]) > 20  # the run did adapt
    assert all(d == first for d in digests.values()), digests
