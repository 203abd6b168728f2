"""The state observer on the controller's side (tsctl.estimation): physics, effect, options."""

import numpy as np
import pytest
from scenarios import paper_reference, robot

import tsctl
from tsctl.control import CONTROLLERS, EstimatedModel
from tsctl.estimation import (
    DEFAULT_BANDWIDTH,
    ObservedController,
    ObserverOptions,
    StateObserver,
    observed,
    observer_gains,
)
from tsctl.estimation.observer import transition
from tsctl.exceptions import ConfigError
from tsctl.paths import Circle
from tsctl.simulation import Sensing, Simulator, sensing_preset
from tsctl.timing import PaperTiming


@pytest.mark.parametrize("bandwidth, dt", [(20.0, 1e-3), (5.0, 1e-3), (100.0, 5e-4),
                                           (2.0, 1e-2)])
def test_gains_place_the_three_poles(bandwidth, dt):
    """The error dynamics (I − ℓH)A have the characteristic polynomial (z − p)³.

    p = exp(−2π f_o Δt); every coefficient within 1e-12 (the eigenvalues of a triple
    pole are only defined to ~1e-5 numerically, so the polynomial is compared).
    """
    A, H = transition(dt), np.array([[1.0, 0.0, 0.0]])
    gain = observer_gains(bandwidth, dt)
    p = np.exp(-2 * np.pi * bandwidth * dt)
    np.testing.assert_allclose(np.poly((np.eye(3) - np.outer(gain, H)) @ A),
                               np.poly([p, p, p]), atol=1e-12)


def test_gains_remove_a_constant_model_error():
    """A constant acceleration the model misses is learnt: the errors of q, v, d go to 0.

    The linear error recursion e⁺ = (I − ℓH)A e from e = (0, 0, 5 rad/s²), 2 s at
    1 kHz, 20 Hz: every component below 1e-9 of its start (the poles at 0.88).
    """
    dt = 1e-3
    M = (np.eye(3) - np.outer(observer_gains(20.0, dt), [1.0, 0.0, 0.0])) @ transition(dt)
    e = np.array([0.0, 0.0, 5.0])
    peak = 0.0
    for _ in range(2000):
        e = M @ e
        peak = max(peak, abs(e[1]))
    assert np.abs(e).max() < 5e-9 and peak > 1e-3, (e, peak)


def _prediction_errors(r, delay, dt):
    """Max |q̂ − q|, |v̂ − v| and |sample − q| after 3 periods of random commands."""
    rng = np.random.default_rng(1)
    q0, v0 = r.q_initial + rng.uniform(-0.3, 0.3, r.dof), rng.uniform(-1.0, 1.0, r.dof)
    sim = Simulator(r, rate=1.0 / dt, substeps=200)  # near the continuous plant
    sim.reset(q0, v0)
    obs = StateObserver(EstimatedModel(r), dt, ObserverOptions(delay=delay))
    samples = [q0.copy()] * (delay + 1)  # the chain's ring: the start before t = 0
    q_hat, v_hat = obs.update(q0, v0)
    for _ in range(3):
        u = rng.uniform(-0.5, 0.5, r.dof) * r.command_limit
        obs.sent(u)
        q, v = (x.copy() for x in sim.step(u))
        samples.append(q)
        q_hat, v_hat = obs.update(samples[-1 - delay], v0)
    return (np.abs(q_hat - q).max(), np.abs(v_hat - v).max(),
            np.abs(samples[-1 - delay] - q).max())


@pytest.mark.parametrize("delay", [0, 1, 3])
def test_prediction_is_the_plants_next_state(delay):
    """With the plant's model and the applied command, the prediction is the plant's state.

    Panda (gravity, coupling, viscous friction), a random state and random commands
    up to half the limits, the plant integrated with 200 substeps per period: the
    observer's estimate of the state now, d periods after its sample, is within
    2e-6 rad and 5e-4 rad/s (measured 1.3e-6, 2.4e-4 at 1 kHz), the error of one
    constant-acceleration step per period: at 2 kHz it is at least 3 times smaller.
    The sample itself, d periods old, is off by more than 5e-4 rad.
    """
    r = robot("panda")
    q_err, v_err, late = _prediction_errors(r, delay, 1e-3)
    assert q_err < 2e-6 and v_err < 5e-4, (q_err, v_err)
    q_fine, v_fine, _ = _prediction_errors(r, delay, 5e-4)
    assert q_fine < q_err / 3 and v_fine < v_err / 3, (q_fine, q_err, v_fine, v_err)
    if delay:
        assert late > 5e-4, late


def _slow_circle(controller="classical", sensing="realistic", observer=None, mass=1.0):
    r = robot("citedi_2dof")
    est, plant = tsctl.estimate_and_plant(r, tsctl.ModelError(mass_scale=mass))
    c = CONTROLLERS[controller](est, tsctl.Reference(Circle(speed=3.0), PaperTiming()))
    if observer is not None:
        c = observed(c, observer)
    chain = sensing_preset("realistic", plant) if sensing == "realistic" else sensing
    return tsctl.simulate(c, plant, duration=6.0, sensing=chain)


@pytest.mark.parametrize("sensing, delay, factor", [
    ("realistic", 1, 0.4),   # measured 0.0057 -> 0.0013 rad
    (Sensing(delay=2), 2, 0.2),  # exact q two periods late: 0.0063 -> 0.0003 rad
])
def test_observer_reduces_the_error_of_a_delayed_chain(sensing, delay, factor):
    """The exact model behind a delayed chain: the observer cuts the tracking error.

    Paper arm, slow circle (v0 = 3, nothing saturates), classical controller, RMS over
    the last 3 s; with the observer it is at most ``factor`` times that without and
    within 3 mrad.
    """
    plain = _slow_circle(sensing=sensing).metrics(3.0).rms_error
    res = _slow_circle(sensing=sensing, observer=ObserverOptions(delay=delay))
    rms = res.metrics(3.0).rms_error
    assert not res.saturated.any()
    assert rms <= factor * plain and rms <= 3e-3, (rms, plain)


def test_observer_with_the_wrong_delay_does_worse():
    """The delay is the hardware's: predicting across 3 periods of a 1-period chain hurts."""
    right = _slow_circle(observer=ObserverOptions(delay=1)).metrics(3.0).rms_error
    wrong = _slow_circle(observer=ObserverOptions(delay=4)).metrics(3.0).rms_error
    assert wrong > 2 * right, (wrong, right)


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
@pytest.mark.parametrize("adapt", [False, True])
def test_every_controller_runs_behind_the_observer(name, adapt):
    """Every controller, with or without --adapt, runs behind the observer, unchanged else.

    Through the realistic chain: the result keeps the controller's name and adaptation
    record, the identifier of an adaptive one is fed the chain's measured q (the
    observer's estimate goes to the control law only), and a run is a pure function
    of its inputs (two runs equal).
    """
    r = robot("citedi_2dof")
    est, plant = tsctl.estimate_and_plant(r, tsctl.ModelError(mass_scale=1.2))
    inner = CONTROLLERS[name](est, paper_reference())
    if adapt:
        inner.adapt()
    c = observed(inner, ObserverOptions(delay=1))
    chain = sensing_preset("realistic", plant)
    first = tsctl.simulate(c, plant, duration=1.0, sensing=chain)
    fed = []
    if adapt:
        observe = inner.adaptation.observe
        inner.adaptation.observe = lambda t, q, v, u: (fed.append(q.copy()),
                                                       observe(t, q, v, u))
    second = tsctl.simulate(c, plant, duration=1.0, sensing=chain)
    assert first.controller == inner.name
    assert np.isfinite(first.q).all()
    np.testing.assert_array_equal(first.u, second.u)
    assert bool(first.adaptation) == adapt
    assert c.adaptation is inner.adaptation and c.estimate is inner.estimate
    assert c.velocity_limit is inner.velocity_limit
    if adapt:
        np.testing.assert_array_equal(np.array(fed), second.q_measured)


def test_the_observer_reads_the_model_in_use():
    """With --adapt the observer predicts with the identified model, not the starting one."""
    r = robot("citedi_2dof")
    est, plant = tsctl.estimate_and_plant(r, tsctl.ModelError(mass_scale=1.2))
    inner = CONTROLLERS["lookahead"](est, paper_reference())
    inner.adapt()
    c = observed(inner, ObserverOptions(delay=1))
    tsctl.simulate(c, plant, duration=2.0, sensing=sensing_preset("realistic", plant))
    q, v, u = np.array([0.3, -0.2]), np.array([1.0, 0.5]), np.array([0.5, -0.2])
    got = c.observer.acceleration(q, v, u)
    in_use = StateObserver(inner.estimate, c.dt).acceleration(q, v, u)
    want = StateObserver(EstimatedModel(plant), c.dt).acceleration(q, v, u)
    start = StateObserver(EstimatedModel(est), c.dt).acceleration(q, v, u)
    np.testing.assert_allclose(got, in_use, rtol=1e-12, atol=1e-12)
    # the model in use is the identified one (noisy sensing: about 2.5% off the plant)
    assert np.abs(got - want).max() < 0.2 * np.abs(start - want).max()


@pytest.mark.parametrize("kwargs, text", [
    ({"bandwidth": 0.0}, "observer bandwidth must be a finite number > 0 Hz"),
    ({"bandwidth": -5.0}, "observer bandwidth must be a finite number > 0 Hz"),
    ({"bandwidth": float("nan")}, "observer bandwidth must be a finite number > 0 Hz"),
    ({"bandwidth": "20"}, "observer bandwidth must be a finite number > 0 Hz"),
    ({"delay": -1}, "observer delay must be a whole number of periods >= 0"),
    ({"delay": 1.5}, "observer delay must be a whole number of periods >= 0"),
    ({"delay": True}, "observer delay must be a whole number of periods >= 0"),
])
def test_bad_options_are_one_line_errors(kwargs, text):
    """A bad bandwidth or delay is a one-line ConfigError that says what is allowed."""
    with pytest.raises(ConfigError, match=text) as info:
        ObserverOptions(**kwargs)
    assert "\n" not in str(info.value)


def test_bandwidth_above_nyquist_and_bad_wrapping_are_refused():
    """The bandwidth must be below rate / 2; only a tsctl controller, and only once."""
    r = robot("citedi_2dof")
    c = CONTROLLERS["classical"](r, paper_reference(), rate=200.0)
    with pytest.raises(ConfigError, match="not below the Nyquist rate 100 Hz"):
        observed(c, ObserverOptions(bandwidth=120.0))
    with pytest.raises(ConfigError, match="needs a tsctl controller"):
        observed("classical")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="already has a state observer"):
        observed(observed(c))


def test_scenario_keys_and_flags():
    """``[run] observer = true`` (``--observer``) wraps every controller of a scenario.

    The delay defaults to the sensing chain's (one period for ``realistic``), the
    bandwidth and delay keys round-trip through TOML, and each bad value is a
    one-line ConfigError naming the key or the flag.
    """
    from tsctl.cli import build_parser
    from tsctl.scenario import Scenario, from_dict
    from tsctl.scenario.controllers import make_controller
    from tsctl.scenario.options import OPTIONS, apply_overrides, parse_value

    base = Scenario.paper()
    assert "observer" not in base.to_dict()["run"]
    r = robot("citedi_2dof")
    assert not isinstance(make_controller("classical", r, paper_reference(), base),
                          ObservedController)
    data = base.to_dict()
    data["run"]["observer"] = True
    data["sensing"] = {"preset": "realistic"}
    scenario = from_dict(data)
    c = make_controller("lookahead", r, paper_reference(), scenario)
    assert isinstance(c, ObservedController) and c.options == ObserverOptions(delay=1)
    data["run"].update(observer_bandwidth=10.0, observer_delay=2)
    scenario = from_dict(data)
    assert from_dict(scenario.to_dict()) == scenario
    assert make_controller("classical", r, paper_reference(), scenario).options == \
        ObserverOptions(bandwidth=10.0, delay=2)
    for key, value, text in [
        ("observer", "yes", "run.observer must be true or false"),
        ("observer_bandwidth", 600.0, "run.observer_bandwidth: observer bandwidth 600 Hz is "
         "not below the Nyquist rate 500 Hz"),
        ("observer_bandwidth", -1.0, "run.observer_bandwidth must be > 0"),
        ("observer_delay", 1.5, "run.observer_delay must be an integer"),
    ]:
        bad = {**data, "run": {**data["run"], key: value}}
        with pytest.raises(ConfigError, match=text):
            from_dict(bad)
    off = {**data, "run": {**data["run"], "observer": False}}
    with pytest.raises(ConfigError, match="sets the state observer, which is off: add "
                       "run.observer = true"):
        from_dict(off)
    args = build_parser().parse_args(["run", "--observer", "--observer-bandwidth", "15"])
    flags = {o.flag: o for o in OPTIONS}
    overrides = {flags[f].key: parse_value(flags[f], getattr(args, flags[f].key))
                 for f in ("--observer", "--observer-bandwidth")}
    assert apply_overrides(base, overrides).observer_bandwidth == 15.0
    with pytest.raises(ConfigError, match="--observer-bandwidth sets the state observer, "
                       "which is off: add --observer"):
        apply_overrides(base, {flags["--observer-bandwidth"].key: 15.0})


def test_cli_run_with_the_observer(tmp_path, capsys):
    """``tsctl run --sensing realistic --observer`` runs and says so in its summary."""
    from tsctl.cli import main

    code = main(["run", "--controller", "classical", "--duration", "0.5", "--sensing",
                 "realistic", "--observer", "--no-figures", "--out", str(tmp_path / "o")])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "state observer (--observer)" in out
    assert "observer = true" in (tmp_path / "o" / "scenario.toml").read_text()
    code = main(["run", "--observer-delay", "1", "--no-figures", "--out", str(tmp_path / "x")])
    _, err = capsys.readouterr()
    assert code == 2 and err.strip().count("\n") == 0, err
    assert "--observer-delay sets the state observer, which is off: add --observer" in err


class _CountingStep(tsctl.control.Controller):
    """A controller written with step() alone that counts its steps in its diagnostics."""

    name = "counting"

    def step(self, t, q, v):  # type: ignore[no-untyped-def]
        d = self.diagnostics
        d.sigma += 1.0  # the last step's value, as outside simulate
        d.q_ref, d.v_ref = q.copy(), v.copy()
        return np.zeros(self.dof)


def test_a_step_only_controller_behind_the_observer_keeps_its_diagnostics():
    r = robot("citedi_2dof")
    res = tsctl.simulate(observed(_CountingStep(r, paper_reference())), r, duration=0.004)
    np.testing.assert_array_equal(res.sigma, [1.0, 2.0, 3.0, 4.0])


@pytest.mark.parametrize("adapt", [False, True])
def test_the_observer_predicts_with_the_command_read_back(adapt):
    """With or without --adapt, the observer's last command is the D/A's output, not u."""
    r = robot("citedi_2dof")
    c = observed(tsctl.TimeScalingController(r, paper_reference()), ObserverOptions(delay=1))
    if adapt:
        c.adapt()
    sensing = Sensing(encoder_counts=2000, delay=1, dac_bits=6)
    res = tsctl.simulate(c, r, duration=0.3, sensing=sensing)
    np.testing.assert_array_equal(c.observer.commands[-1], res.u_applied[-1])
    assert not np.allclose(res.u_applied[-1], np.clip(res.u[-1], -r.command_limit,
                                                      r.command_limit), rtol=0, atol=1e-6)


def test_the_resolved_scenario_records_the_observer_in_use():
    """scenario.toml of a run holds the bandwidth and the delay used, not only the switch."""
    from tsctl.scenario import apply_overrides, resolve
    from tsctl.scenario.spec import Scenario

    r = robot("citedi_2dof")
    on = apply_overrides(Scenario.paper(), {"run.observer": True, "sensing.preset": "realistic"})
    resolved = resolve(on, r)
    assert (resolved.observer_bandwidth, resolved.observer_delay) == (DEFAULT_BANDWIDTH, 1)
    off = resolve(Scenario.paper(), r)
    assert (off.observer_bandwidth, off.observer_delay) == (None, None)
