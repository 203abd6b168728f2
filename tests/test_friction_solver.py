import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tsctl.simulation.friction_solver import _gauss_seidel, solve_coulomb

RTOL = 1e-12


def numpy_solve_coulomb(W, v_free, f_pos, f_neg, f_guess=None):
    """The solver as tsctl 0.1.0 wrote it in numpy: the oracle of the compiled one."""
    lo, hi = -np.asarray(f_neg, dtype=float), np.asarray(f_pos, dtype=float)
    tol_f = RTOL * (1.0 + float(np.max(hi - lo)))
    if f_guess is not None:
        status = np.where(f_guess >= hi - tol_f, 1, np.where(f_guess <= lo + tol_f, -1, 0))
    else:
        status = np.sign(v_free).astype(int)
    fixed = hi - lo <= 0.0
    tol_v = RTOL * (1.0 + float(np.max(np.abs(v_free))))
    status[fixed] = 1
    best, backups = v_free.size + 1, 3
    for _ in range(60):
        f = np.where(status > 0, hi, np.where(status < 0, lo, 0.0))
        stick = status == 0
        rows = np.flatnonzero(stick)
        if rows.size:
            W_s = W[rows]
            f[rows] = np.linalg.solve(W_s[:, rows], v_free[rows] - W_s @ f)
        v_plus = v_free - W @ f
        bad_high, bad_low = stick & (f > hi + tol_f), stick & (f < lo - tol_f)
        bad_slide = ~fixed & (((status == 1) & (v_plus < -tol_v))
                              | ((status == -1) & (v_plus > tol_v)))
        bad = bad_high | bad_low | bad_slide
        count = int(np.count_nonzero(bad))
        if count == 0:
            v_plus[stick] = 0.0
            return f, v_plus
        if count < best:
            best, backups = count, 3
        elif backups > 0:
            backups -= 1
        else:
            last = int(np.flatnonzero(bad)[-1])
            bad[:] = False
            bad[last] = True
        status = np.where(bad & bad_high, 1, np.where(bad & bad_low, -1,
                                                      np.where(bad & bad_slide, 0, status)))
    raise AssertionError("the oracle did not settle")  # not reached on these problems


def problem(seed: int, n: int, scale: float):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    W = 1e-3 * (A @ A.T + 0.05 * np.eye(n)) * rng.uniform(0.1, 10.0, size=n)[:, None] ** 0
    W = 0.5 * (W + W.T)
    v_free = rng.normal(0.0, scale, size=n)
    f_pos = rng.uniform(0.0, 2.0, size=n) * (rng.random(n) > 0.15)
    f_neg = rng.uniform(0.0, 2.0, size=n) * (f_pos > 0)
    return W, v_free, f_pos, f_neg


def assert_complementary(W, v_free, f_pos, f_neg, f, v_plus):
    tol_v = 1e-9 * (1 + np.abs(v_free).max())
    tol_f = 1e-9 * (1 + max(f_pos.max(), f_neg.max()))
    np.testing.assert_allclose(v_plus, v_free - W @ f, atol=tol_v)
    assert np.all(f <= f_pos + tol_f) and np.all(f >= -f_neg - tol_f)
    moving_fwd, moving_back = v_plus > tol_v, v_plus < -tol_v
    frictional = (f_pos + f_neg) > 0
    assert np.allclose(f[moving_fwd & frictional], f_pos[moving_fwd & frictional], atol=tol_f)
    assert np.allclose(f[moving_back & frictional], -f_neg[moving_back & frictional],
                       atol=tol_f)
    assert np.all(f[~frictional] == 0.0)


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 10**6), st.integers(1, 8), st.sampled_from([1e-4, 1e-3, 1e-2, 1.0]))
def test_solution_satisfies_the_coulomb_conditions(seed, n, scale):
    """The solver's forces are inside the friction box and oppose every sliding velocity."""
    W, v_free, f_pos, f_neg = problem(seed, n, scale)
    f, v_plus = solve_coulomb(W, v_free, f_pos, f_neg)
    assert_complementary(W, v_free, f_pos, f_neg, f, v_plus)


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 10**6), st.integers(1, 7))
def test_solution_is_unique_whatever_the_warm_start(seed, n):
    """Cold, warm and Gauss-Seidel solutions agree: the box QP has one solution."""
    W, v_free, f_pos, f_neg = problem(seed, n, 1e-3)
    rng = np.random.default_rng(seed + 1)
    cold = solve_coulomb(W, v_free, f_pos, f_neg)[0]
    warm = solve_coulomb(W, v_free, f_pos, f_neg, rng.uniform(-f_neg, f_pos))[0]
    slow = _gauss_seidel(W, v_free, -f_neg, f_pos)[0]
    np.testing.assert_allclose(warm, cold, atol=1e-9)
    np.testing.assert_allclose(slow, cold, atol=1e-7)


def test_sticking_joints_end_exactly_at_rest():
    """A joint whose free velocity is below what friction removes in one step sticks at 0."""
    W = np.diag([1e-3, 2e-3])
    f, v_plus = solve_coulomb(W, np.array([5e-4, 0.5]), np.array([1.0, 1.0]),
                              np.array([1.0, 1.0]))
    assert v_plus[0] == 0.0 and f[0] == 0.5
    assert f[1] == 1.0 and v_plus[1] == 0.5 - 2e-3


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 10**6), st.integers(1, 8), st.sampled_from([1e-4, 1e-3, 1.0]),
       st.booleans())
def test_compiled_solver_repeats_the_numpy_solver(seed, n, scale, warm):
    """The compiled solver gives the numpy solver's forces, bit for bit up to 2 joints.

    With more joints they agree to rounding: numpy and scipy (whose BLAS and LAPACK numba
    calls) link different OpenBLAS builds, whose products of a sticking subset's rows and
    whose gesv can differ in the last bits (290 of 60,000 random 3-joint problems did).
    The paper arm has two joints.
    """
    W, v_free, f_pos, f_neg = problem(seed, n, scale)
    guess = np.random.default_rng(seed + 2).uniform(-f_neg, f_pos) if warm else None
    f, v_plus = solve_coulomb(W, v_free, f_pos, f_neg, guess)
    f_ref, v_ref = numpy_solve_coulomb(W, v_free, f_pos, f_neg, guess)
    if n <= 2:
        assert np.array_equal(f, f_ref) and np.array_equal(v_plus, v_ref), (f - f_ref)
    else:
        np.testing.assert_allclose(f, f_ref, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(v_plus, v_ref, rtol=1e-10, atol=1e-12)
