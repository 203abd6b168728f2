"""The measurement chain and command path (tsctl.simulation.sensing) in the loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

import tsctl
from tsctl.exceptions import ConfigError
from tsctl.paths import Circle
from tsctl.simulation import Sensing, sensing_preset
from tsctl.simulation.sensing import Drive, Measurement, count_size
from tsctl.timing import PaperTiming

RATE = 1000.0  # [Hz]


@pytest.fixture(scope="module")
def arm() -> tsctl.Robot:
    return tsctl.load_robot("citedi_2dof")


def ramp(arm: tsctl.Robot, sensing: Sensing, speed: np.ndarray, steps: int
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Feed q(t) = q0 + speed t to a Measurement; return t, q_m and v_hat per step."""
    q0 = np.array([0.3, -0.2])
    meas = Measurement(sensing, arm, RATE, steps, q0, np.zeros(2))
    t = np.arange(steps) / RATE
    out = [meas(q0 + speed * x) for x in t]
    return t, np.array([o[0] for o in out]), np.array([o[1] for o in out])


def test_sensing_off_is_bit_identical(arm: tsctl.Robot) -> None:
    """An empty chain leaves every recorded array of a run exactly as without one."""
    ref = tsctl.Reference(Circle(), PaperTiming())
    plant = tsctl.make_plant(arm, tsctl.ModelError(mass_scale=1.2))
    a = tsctl.simulate(tsctl.TimeScalingController(arm, ref), plant, duration=1.0)
    b = tsctl.simulate(tsctl.TimeScalingController(arm, ref), plant, duration=1.0,
                       sensing=Sensing())
    for name in ("q", "v", "u", "u_applied", "c", "c_ddot"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.q_measured is None and b.q_measured is None


def test_measured_position_is_a_whole_number_of_counts(arm: tsctl.Robot) -> None:
    """With an encoder (and noise before the count), q_m is a multiple of 2π/N."""
    sensing = Sensing(encoder_counts=2000, noise=1e-3, seed=3)
    _, q_m, _ = ramp(arm, sensing, np.array([0.7, -1.3]), 300)
    counts = q_m / (2 * math.pi / 2000)
    assert np.max(np.abs(counts - np.rint(counts))) < 1e-9
    assert np.array_equal(count_size(sensing, arm), np.full(2, 2 * math.pi / 2000))


@pytest.mark.parametrize("order", [1, 2])
def test_filtered_difference_follows_its_stated_lag(arm: tsctl.Robot, order: int) -> None:
    """On a ramp the estimate is w (1 - (1-α)^k) per stage and within 1 % after settling."""
    sensing = Sensing(cutoff=40.0, filter_order=order)
    w = np.array([0.7, -1.3])
    t, _, v_hat = ramp(arm, sensing, w, 400)
    alpha = 1.0 - math.exp(-2 * math.pi * 40.0 / RATE)
    k = np.arange(t.size)
    g = 1.0 - (1.0 - alpha) ** k  # first stage; the first sample has no difference yet
    if order == 2:  # second stage: y_k = y_{k-1} + α (g_k - y_{k-1})
        y, out = 0.0, []
        for x in g:
            y += alpha * (x - y)
            out.append(y)
        g = np.array(out)
    assert np.allclose(v_hat, g[:, None] * w, rtol=0, atol=1e-9)
    settled = t >= sensing.settling_time()
    assert np.all(np.abs(v_hat[settled] - w) <= 0.01 * np.abs(w))


def test_quantised_speed_estimate_converges_on_average(arm: tsctl.Robot) -> None:
    """With 2000 counts/rev the filtered estimate averages to the true speed after settling."""
    sensing = Sensing(encoder_counts=2000, cutoff=50.0)
    w = np.array([2.0, -0.9])
    t, _, v_hat = ramp(arm, sensing, w, 1500)
    settled = t >= sensing.settling_time()
    assert np.allclose(v_hat[settled].mean(axis=0), w, rtol=0.01)


def test_observer_converges_to_a_constant_speed(arm: tsctl.Robot) -> None:
    """The alpha-beta observer's velocity settles to the ramp's speed within its lag."""
    sensing = Sensing(velocity="observer", cutoff=30.0)
    w = np.array([0.5, 1.5])
    t, _, v_hat = ramp(arm, sensing, w, 600)
    settled = t >= sensing.settling_time()
    assert np.all(np.abs(v_hat[settled] - w) <= 0.01 * np.abs(w))


def test_delay_returns_the_sample_of_d_periods_ago(arm: tsctl.Robot) -> None:
    """With delay d, q_m[k] = q[k - d] (the first sample until then)."""
    w = np.array([1.0, 2.0])
    _, q_now, _ = ramp(arm, Sensing(delay=0, cutoff=100.0), w, 50)
    _, q_late, _ = ramp(arm, Sensing(delay=3, cutoff=100.0), w, 50)
    assert np.array_equal(q_late[3:], q_now[:-3])
    assert np.array_equal(q_late[:3], np.tile(q_now[0], (3, 1)))


def test_noise_is_seeded(arm: tsctl.Robot) -> None:
    """Same seed, same noise; its spread is the stated standard deviation."""
    a = ramp(arm, Sensing(noise=2e-3, seed=7), np.zeros(2), 4000)[1]
    b = ramp(arm, Sensing(noise=2e-3, seed=7), np.zeros(2), 4000)[1]
    c = ramp(arm, Sensing(noise=2e-3, seed=8), np.zeros(2), 4000)[1]
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.std(a - np.array([0.3, -0.2]), axis=0) == pytest.approx([2e-3, 2e-3], rel=0.05)


def test_dac_and_lag(arm: tsctl.Robot) -> None:
    """D/A output is a whole number of LSBs within u_max; the lag's mean is exact."""
    dac = Drive(Sensing(dac_bits=8, dac_range=10.0), arm, RATE)
    out = dac(np.array([0.123456, 7.0]))
    lsb = 20.0 / 256
    assert out[0] == pytest.approx(lsb * round(0.123456 / lsb))
    assert out[1] == 2.0  # clipped to u_max, inside the D/A range
    tau, dt = 5e-3, 1.0 / RATE
    lag = Drive(Sensing(lag=tau), arm, RATE)
    first = lag(np.array([1.0, -1.0]))
    mean = 1.0 - tau / dt * (1.0 - math.exp(-dt / tau))  # (1/dt) ∫ (1 - e^{-t/τ}) dt
    assert first == pytest.approx([mean, -mean])
    for _ in range(200):
        last = lag(np.array([1.0, -1.0]))
    assert last == pytest.approx([1.0, -1.0], abs=1e-12)


@pytest.mark.parametrize("kwargs, text", [
    ({"encoder_counts": 0}, "encoder counts"),
    ({"encoder_counts": -500}, "encoder counts"),
    ({"delay": 1.5}, "whole number of periods"),
    ({"cutoff": -3.0}, "cut-off"),
    ({"filter_order": 3}, "filter order"),
    ({"velocity": "observer"}, "bandwidth"),
    ({"dac_bits": 0}, "D/A bits"),
    ({"lag": 0.0}, "actuator lag"),
])
def test_bad_sensing_is_a_one_line_error(kwargs: dict, text: str) -> None:
    with pytest.raises(ConfigError, match=text) as info:
        Sensing(**kwargs)
    assert "\n" not in str(info.value)


def test_cutoff_above_nyquist_is_a_one_line_error(arm: tsctl.Robot) -> None:
    ref = tsctl.Reference(Circle(), PaperTiming())
    with pytest.raises(ConfigError, match="Nyquist") as info:
        tsctl.simulate(tsctl.ComputedTorque(arm, ref), duration=0.01,
                       sensing=Sensing(cutoff=600.0))
    assert "\n" not in str(info.value)


def test_realistic_preset_needs_encoder_counts() -> None:
    """The preset reads the sidecar's counts; a robot without them gets a one-line error."""
    arm = tsctl.load_robot("citedi_2dof")
    preset = sensing_preset("realistic", arm)
    assert preset is not None and preset.encoder_counts == (2000.0, 2000.0)
    assert preset.delay == 1 and preset.dac_bits == 14 and preset.dac_range == 10.0
    with pytest.raises(ConfigError, match="encoder counts"):
        sensing_preset("realistic", arm.replace(encoder_counts=None))


def test_measured_signals_are_saved(arm: tsctl.Robot, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """q_measured and v_measured survive save/load; errors use the true q."""
    ref = tsctl.Reference(Circle(), PaperTiming())
    res = tsctl.simulate(tsctl.ComputedTorque(arm, ref), duration=0.2,
                         sensing=Sensing(encoder_counts=500, cutoff=50.0, delay=1))
    npz, _ = res.save(tmp_path / "run")
    back = tsctl.Result.load(npz)
    assert np.array_equal(back.q_measured, res.q_measured)
    assert np.array_equal(back.e, res.q_ref - res.q)
    assert not np.array_equal(res.q_measured, res.q)


@pytest.mark.slow
def test_paper_experiment_with_the_realistic_chain(arm: tsctl.Robot) -> None:
    """The realistic chain keeps the paper's result on the +20 % plant.

    Time-scaling still cuts the classical RMS error (last 3 s) at least 4x, and c(10 s)
    stays within 0.05 of the run without the chain.
    """
    ref = tsctl.Reference(Circle(), PaperTiming())
    plant = tsctl.make_plant(arm, tsctl.ModelError(mass_scale=1.2))
    chains = {"ideal": None, "realistic": sensing_preset("realistic", arm)}
    runs = {(name, key): tsctl.simulate(cls(arm, ref, gains=tsctl.TrackingGains()), plant,
                                        duration=10.0, sensing=chain)
            for name, cls in (("classical", tsctl.ComputedTorque),
                              ("time-scaling", tsctl.TimeScalingController))
            for key, chain in chains.items()}
    rms = {key: r.metrics(3.0).rms_error for key, r in runs.items()}
    assert rms["classical", "realistic"] >= 4.0 * rms["time-scaling", "realistic"], rms
    c_ideal = runs["time-scaling", "ideal"].c[-1]
    c_real = runs["time-scaling", "realistic"].c[-1]
    assert abs(c_real - c_ideal) <= 0.05


@pytest.mark.parametrize("args, text", [
    (["--encoder-counts", "0"], "--encoder-counts must be > 0"),
    (["--encoder-counts", "-500"], "--encoder-counts must be > 0"),
    (["--velocity-cutoff", "600"], "Nyquist"),
    (["--delay", "1.5"], "whole number of periods"),
    (["--sensing", "realistic", "--robot", "panda"], "encoder counts"),
])
def test_bad_sensing_options_are_one_line_usage_errors(args, text, tmp_path, capsys
                                                       ) -> None:  # type: ignore[no-untyped-def]
    from tsctl.cli import main

    code = main(["run", *args, "--duration", "0.1", "--no-figures",
                 "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and text in err and "\n" not in err and "Traceback" not in err
    assert not (tmp_path / "r").exists()


def test_cli_runs_the_realistic_chain(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """``tsctl run --sensing realistic`` records what the controller saw, a whole count."""
    from tsctl.cli import main

    out = tmp_path / "r"
    assert main(["run", "--sensing", "realistic", "--duration", "0.3", "--no-figures",
                 "--out", str(out), "-q"]) == 0
    res = tsctl.Result.load(out / "time-scaling.npz")
    counts = res.q_measured / (2 * math.pi / 2000)
    assert np.max(np.abs(counts - np.rint(counts))) < 1e-9
    assert 'preset = "realistic"' in (out / "scenario.toml").read_text()
    assert res.info["sensing"]["delay"] == 1
