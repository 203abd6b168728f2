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
from tsctl.identification import mode_kernels as MK
from tsctl.identification.consistency import pseudo_inertia, pseudo_inertias
from tsctl.identification.constrained import ConstrainedMode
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


def test_the_column_factorisation_matches_the_row_one():
    """The column-by-column factor is the row-by-row one to rounding; non-PD is refused.

    Sizes around its four-column passes (1-9) and the Panda's 98 parameters; only A's
    lower triangle is read.
    """
    for p in (*range(1, 10), 26, 98):
        A = _spd(p)
        garbage = np.tril(A) + np.triu(RNG.normal(size=(p, p)), 1)  # the upper half unread
        L, L_rows, U = np.full((p, p), np.nan), np.zeros((p, p)), np.empty((p, p))
        assert K.cholesky_columns(garbage, L, U)
        assert K.cholesky(A, L_rows)
        np.testing.assert_allclose(L, L_rows, rtol=1e-12, atol=1e-12)
        assert np.all(np.triu(L, 1) == 0.0)
    assert not K.cholesky_columns(np.diag([1.0, -1.0, 2.0]), np.zeros((3, 3)),
                                  np.empty((3, 3)))
    assert not K.cholesky_columns(np.full((2, 2), np.nan), np.zeros((2, 2)), np.empty((2, 2)))


def test_symmetric_product_and_quadratic_form_read_the_lower_triangle():
    """Λd and dᵀΛd from Λ's lower triangle match numpy's on the full matrix."""
    for p in (1, 3, 4, 5, 98):
        A = _spd(p)
        garbage = np.tril(A) + np.triu(RNG.normal(size=(p, p)), 1)
        d, out = RNG.normal(size=p), np.empty(p)
        K.symmetric_product(garbage, d, out)
        np.testing.assert_allclose(out, A @ d, rtol=1e-12, atol=1e-12)
        assert K.quadratic_form(garbage, d, np.empty(p)) == pytest.approx(d @ A @ d, rel=1e-12)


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


def test_pseudo_inertia_round_trip():
    """J of θ, and θ of J, as the numpy functions of consistency.py."""
    theta = RNG.normal(size=10)
    J, back = np.empty((4, 4)), np.empty(10)
    MK.pseudo_inertia(theta, J)
    np.testing.assert_allclose(J, pseudo_inertia(theta), atol=1e-15)
    MK.from_pseudo_inertia(J, back)
    np.testing.assert_allclose(back, theta, atol=1e-14)


def test_jacobi_eigenvalues_match_lapack():
    """The 4×4 symmetric eigen-decomposition: eigenvalues as numpy's, V orthonormal."""
    for _ in range(5):
        A = RNG.normal(size=(4, 4))
        A = A + A.T
        w, V = np.empty(4), np.empty((4, 4))
        MK.jacobi_eigh(A, w, V)
        np.testing.assert_allclose(np.sort(w), np.linalg.eigvalsh(A), atol=1e-12)
        np.testing.assert_allclose(V @ np.diag(w) @ V.T, A, atol=1e-12)
        np.testing.assert_allclose(V.T @ V, np.eye(4), atol=1e-12)


def _objective(z, z_hat, lam):
    d = z - z_hat
    return 0.5 * d @ lam @ d


def _min_eigenvalues(x, nb):
    return np.linalg.eigvalsh(pseudo_inertias(x[:10 * nb]))[:, 0]


def _problem(seed: int):
    """An unphysical estimate of the 2-DOF arm's parameters, and its information."""
    from tsctl.identification.parameters import dynamic_parameters, prior_scale
    from tsctl.robot import load_robot

    rng = np.random.default_rng(seed)
    r = load_robot("citedi_2dof")
    x0 = np.r_[dynamic_parameters(r.model), np.full(6, 0.05)]
    scale = np.r_[prior_scale(r.model, r.torque_limit, 1.0, None), np.full(6, 0.02)]
    eps = 1e-6 * np.maximum(x0[:20:10], 1e-3)
    rows = rng.normal(size=(40, x0.size)) * rng.uniform(0.0, 3.0, x0.size)  # some barely seen
    lam = np.eye(x0.size) + rows.T @ rows
    z_hat = rng.normal(size=x0.size) * 2.0
    return x0, scale, eps, z_hat, lam


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_physical_mode_is_the_constrained_optimum(seed):
    """The compiled barrier method finds the physical mode, as a general optimiser does.

    Its answer is feasible and no worse than scipy's constrained optimiser (SLSQP on the
    pseudo-inertias' smallest eigenvalues) on the same problem, up to the barrier's gap.
    """
    from scipy.optimize import minimize

    x0, scale, eps, z_hat, lam = _problem(seed)
    mode = ConstrainedMode(x0, scale, 20, eps, iterations=200)
    assert not MK.is_physical(x0 + scale * z_hat, eps)  # an unphysical estimate
    x = mode.solve(z_hat, lam)
    z = (x - x0) / scale
    assert not mode.physical and mode.steps > 0
    assert np.all(_min_eigenvalues(x, 2) > eps)
    constraints = [{"type": "ineq", "fun": lambda z, b=b: _min_eigenvalues(
        x0 + scale * z, 2)[b] - eps[b]} for b in range(2)]
    ref = minimize(_objective, np.zeros(x0.size), args=(z_hat, lam), method="SLSQP",
                   jac=lambda z, *_: lam @ (z - z_hat), constraints=constraints,
                   options={"maxiter": 500, "ftol": 1e-12})
    assert np.all(_min_eigenvalues(x0 + scale * ref.x, 2) > eps * (1 - 1e-6)) or not ref.success
    gap = 4 * 2 * mode.weight  # the log barrier's duality gap
    assert _objective(z, z_hat, lam) <= _objective(ref.x, z_hat, lam) + gap + 1e-9


def test_physical_mode_keeps_a_physical_estimate():
    """A physical estimate is its own mode (no step taken)."""
    x0, scale, eps, z_hat, lam = _problem(0)
    inside = ConstrainedMode(x0, scale, 20, eps, iterations=200).solve(z_hat, lam)
    z_hat = (inside - x0) / scale  # strictly physical: the barrier keeps its solutions inside
    mode = ConstrainedMode(x0, scale, 20, eps)
    np.testing.assert_array_equal(mode.solve(z_hat, lam), x0 + scale * z_hat)
    assert mode.physical and mode.steps == 0


def test_physical_mode_goes_on_across_updates():
    """Warm-started with few steps per update, the mode reaches the optimum over updates."""
    x0, scale, eps, z_hat, lam = _problem(1)
    once = ConstrainedMode(x0, scale, 20, eps, iterations=500).solve(z_hat, lam)
    mode = ConstrainedMode(x0, scale, 20, eps, iterations=3)
    for _ in range(100):
        x = mode.solve(z_hat, lam)
    np.testing.assert_allclose(x, once, rtol=1e-6, atol=1e-9)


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
    """An adaptive Panda run gives the same bits under every BLAS kernel and SIMD level.

    Under OpenBLAS's Haswell, SkylakeX and Sandybridge kernels, with numpy's AVX-512
    dispatch off, and with tsctl's compiled kernels built for a baseline x86-64 CPU
    (numba's ``generic``: no AVX, so other vector widths): the identifier's arithmetic
    does not depend on the BLAS build or the CPU's vector extensions.
    """
    root = Path(__file__).resolve().parents[1]
    variants = {"default": {}, "haswell": {"OPENBLAS_CORETYPE": "Haswell"},
                "skylakex": {"OPENBLAS_CORETYPE": "SkylakeX"},
                "sandybridge": {"OPENBLAS_CORETYPE": "Sandybridge"},
                "no-avx512": {"NPY_DISABLE_CPU_FEATURES": "AVX512F AVX512CD AVX512_SKX "
                                                          "AVX512_CLX AVX512_CNL AVX512_ICL "
                                                          "AVX512_SPR X86_V4"},
                # tsctl's own kernels compiled for a baseline x86-64 (SSE2, no AVX)
                "generic-cpu": {"NUMBA_CPU_NAME": "generic"}}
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
