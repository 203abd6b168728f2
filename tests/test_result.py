import json
import math

import numpy as np
import pytest
from scenarios import hand_made_result, paper_reference, robot

import tsctl
from tsctl.exceptions import TsctlError


@pytest.fixture(scope="module")
def result():
    r = robot("citedi_2dof")
    plant = tsctl.make_plant(r, tsctl.ModelError(mass_scale=1.2))
    return tsctl.simulate(tsctl.TimeScalingController(r, paper_reference()), plant,
                          duration=2.0)


def test_records_every_step(result):
    """Every control step is recorded, with the documented shapes."""
    n_steps = 2000
    assert result.t.shape == (n_steps,) and result.q.shape == (n_steps, 2)
    for name in ("u", "u_applied", "q_ref", "v_ref", "saturated", "e"):
        assert getattr(result, name).shape == (n_steps, 2), name
    np.testing.assert_allclose(result.e, result.q_ref - result.q)
    np.testing.assert_allclose(result.u_applied, np.clip(result.u, -2.0, 2.0))
    np.testing.assert_allclose(result.sigma, result.c * tsctl.timing.PaperTiming().sample(
        result.t)[:, 0], rtol=1e-12)


def test_metrics_by_hand(result):
    """Metrics equal their definitions computed from the arrays."""
    m = result.metrics(last=1.0)
    w = result.t >= result.t[-1] - 1.0 + 0.5e-3
    err = np.linalg.norm(result.q_ref - result.q, axis=1)[w]
    assert m.rms_error == pytest.approx(np.sqrt(np.mean(err**2)))
    assert m.max_error == pytest.approx(err.max())
    saturated = np.abs(result.u) > 2.0 * (1 + 1e-9)  # the documented 1e-9 relative tolerance
    assert m.saturation_fraction == pytest.approx(tuple(saturated.mean(axis=0)))
    assert m.c_final == result.c[-1]
    assert m.crossed_steps == int(result.crossed.sum())
    assert m.window[1] - m.window[0] == pytest.approx(1.0 - 1e-3)
    assert m.final_error == np.linalg.norm(result.q_ref[-1] - result.q[result.t.size - 1])


def test_save_and_load_round_trip(result, tmp_path):
    """save() writes .npz and .metrics.json; load() gives back the same arrays."""
    npz, js = result.save(tmp_path / "ts.npz")
    back = tsctl.Result.load(npz)
    for name in ("t", "q", "u", "c", "crossed", "saturated"):
        np.testing.assert_array_equal(getattr(back, name), getattr(result, name))
    assert back.joint_names == result.joint_names and back.controller == "time-scaling"
    assert json.loads(js.read_text())["c_final"] == pytest.approx(result.c[-1])


def test_save_never_clobbers(result, tmp_path):
    """An existing result file is not overwritten unless asked."""
    result.save(tmp_path / "a.npz")
    with pytest.raises(TsctlError, match="exists"):
        result.save(tmp_path / "a.npz")
    result.save(tmp_path / "a.npz", overwrite=True)


def test_load_rejects_other_files(tmp_path):
    """Loading a file that is not a tsctl result raises TsctlError."""
    bad = tmp_path / "x.npz"
    np.savez(bad, a=np.zeros(3))
    with pytest.raises(TsctlError, match="not a tsctl result"):
        tsctl.Result.load(bad)


@pytest.mark.parametrize("finite", [True, False], ids=["finite", "periodic"])
def test_every_metric_equals_its_definition(finite):
    """Each field of Metrics, on arrays chosen by hand, is what its definition says.

    Over the last 0.5 s (steps 5-9): RMS and max of |e|; saturation per joint and with
    every joint at once (step 4 only: 1 of 10); the peak |u|; crossings and conflicts;
    c and sigma at the end; the mean path speed over the window; the steps moving back;
    the finish (sigma >= s_f first at step 7, t = 0.7 s) against the nominal 0.4 s; the
    optimum against the run: T*/finish on a finite path, the window's mean speed over
    the optimum's on a periodic one; speeds and positions against their limits.
    """
    m = hand_made_result(finite).metrics(last=0.5)
    expected = {
        "window": (0.5, 0.9),
        "rms_error": math.sqrt((4 * 0.25 + 1.0) / 5),
        "max_error": 1.0,
        "saturation_fraction": (0.2, 0.2),
        "both_saturated_fraction": 0.1,
        "max_abs_u": (3.0, 1.5),
        "crossed_fraction": 0.2,
        "crossed_steps": 2,
        "c_final": 0.7,
        "sigma_final": 2.5,
        "mean_sigma_dot": 1.6,
        "backward_fraction": 0.1,
        "finished": finite,
        "finish_time": 0.7 if finite else None,
        "nominal_time": 0.4 if finite else None,
        "time_ratio": 0.7 / 0.4 if finite else None,
        "progress": 1.5 / 2.0,
        "conflict_steps": 1,
        "rate_limited_steps": 2,  # steps with any joint's command change clipped
        "optimum_ratio": 0.35 / 0.7 if finite else 1.6 / 4.0,
        "max_velocity_ratio": 0.5,
        "velocity_ratio": (0.5, None),
        "position_excess": (0.1, 0.0),
        "final_error": 1.0,  # |e| at the last step
    }
    from dataclasses import fields

    assert {f.name for f in fields(m)} == set(expected), "a metric without its definition here"
    for name, value in expected.items():
        got = getattr(m, name)
        if isinstance(value, tuple):
            assert len(got) == len(value), name
            for g, v in zip(got, value, strict=True):
                assert g == v if v is None else g == pytest.approx(v, abs=1e-12), (name, got)
        elif isinstance(value, float):
            assert got == pytest.approx(value, abs=1e-12), (name, got, value)
        else:
            assert got == value, (name, got, value)
