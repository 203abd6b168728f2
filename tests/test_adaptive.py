"""Adaptive controllers: the estimated model learns the plant in closed loop."""

import time

import numpy as np
import pinocchio as pin
import pytest
from scenarios import paper_reference, robot

import tsctl
from tsctl.identification import dynamic_parameters, is_consistent
from tsctl.paths import Circle
from tsctl.timing import PaperTiming

PAPER = tsctl.TrackingGains()  # (41)-(42): these are the paper's cases (Table 6)


def _mass_matrices(model, theta, configurations):
    """M(q) of ``model`` with θ (and the armature in a model_parameters θ)."""
    from tsctl.identification import model_with

    model = model_with(model, np.asarray(theta))
    data = model.createData()
    return [pin.crba(model, data, q) for q in configurations]


def _relative_mass_error(estimate, plant, theta, seed=0):
    """Max over 10 random configurations of max|M̂ − M| / max|M|."""
    rng = np.random.default_rng(seed)
    qs = rng.uniform(-np.pi, np.pi, (10, plant.dof))
    want = _mass_matrices(plant.model, dynamic_parameters(plant.model), qs)
    got = _mass_matrices(estimate.model, theta, qs)
    return max(np.abs(a - b).max() / np.abs(b).max() for a, b in zip(got, want, strict=True))


@pytest.fixture(scope="module")
def paper_plus_20():
    """time-scaling --adapt on the paper's circle, plant +20 %, estimate not told (3 s)."""
    est, plant = tsctl.estimate_and_plant(robot("citedi_2dof"), tsctl.ModelError(mass_scale=1.2))
    controller = tsctl.TimeScalingController(est, paper_reference(), gains=PAPER)
    controller.adapt()
    return est, plant, controller, tsctl.simulate(controller, plant, duration=3.0)


@pytest.mark.slow
def test_identified_mass_matrix_matches_the_plant(paper_plus_20):
    """By t = 3 s the identified M̂ is within 1 % of the plant's.

    At 10 random configurations, while the estimate it started from is 20 % off.
    """
    est, plant, controller, res = paper_plus_20
    a = res.adaptation
    latency = controller.adaptation.options.latency  # the last update started at 2.95 s
    assert a["t"][-1] == pytest.approx(2.95 + latency * 1e-3)
    assert _relative_mass_error(est, plant, dynamic_parameters(est.model)) > 0.15
    assert _relative_mass_error(est, plant, a["theta"][-1]) < 0.01


@pytest.mark.slow
def test_adaptive_run_records_and_stays_physical(paper_plus_20, tmp_path):
    """Every θ̂ the model used is physical; the margin rises; the history is saved.

    The margin starts at its floor and rises once the residuals are small; the history
    survives save and load.
    """
    _, _, controller, res = paper_plus_20
    a = res.adaptation
    p = dynamic_parameters(controller.estimate.model).size
    assert all(is_consistent(theta[:p]) for theta in a["theta"])
    rule = controller.adaptation.options.margin
    assert a["margin"][0] == rule.low and a["margin"][-1] > 0.9
    assert np.all(a["residual"][-1] < 0.01 * controller.estimate.robot.torque_limit)
    res.save(tmp_path / "run")
    back = tsctl.Result.load(tmp_path / "run.npz")
    assert set(back.adaptation) == set(a)
    np.testing.assert_array_equal(back.adaptation["theta"], a["theta"])


@pytest.mark.slow
def test_classical_adapt_tracks_better():
    """Classical --adapt tracks ten times better than classical on the plant +20 %.

    On a circle slow enough for the limits (v_0 = 4), over the last second (measured:
    0.044 and 0.0007 rad).
    """
    est, plant = tsctl.estimate_and_plant(robot("citedi_2dof"), tsctl.ModelError(mass_scale=1.2))
    results = []
    for adapt in (False, True):
        controller = tsctl.ComputedTorque(est, tsctl.Reference(Circle(speed=4.0), PaperTiming()))
        if adapt:
            controller.adapt()
        results.append(tsctl.simulate(controller, plant, duration=3.0))
    rms = [r.metrics(1.0).rms_error for r in results]
    assert not results[1].saturated.any()
    assert rms[1] < 0.1 * rms[0], rms


def test_adaptive_runs_are_pure_and_leave_the_robot_alone():
    """Two runs of one adaptive controller agree; the robot keeps its parameters.

    Reset restores the prior, and the robot the estimate came from, here also the plant,
    is never changed.
    """
    r = robot("citedi_2dof")
    before = dynamic_parameters(r.model)
    controller = tsctl.TimeScalingController(r, paper_reference(), gains=PAPER)
    controller.adapt()
    first = tsctl.simulate(controller, duration=0.5)
    second = tsctl.simulate(controller, duration=0.5)
    np.testing.assert_array_equal(first.q, second.q)
    np.testing.assert_array_equal(first.adaptation["theta"], second.adaptation["theta"])
    np.testing.assert_array_equal(dynamic_parameters(r.model), before)
    assert controller.estimate.model is not r.model


def test_scenario_key_and_flag():
    """``[run] adapt = true`` and ``--adapt`` build adaptive controllers.

    A non-boolean value is a one-line ConfigError naming the key.
    """
    from tsctl.cli import build_parser
    from tsctl.scenario import Scenario, from_dict
    from tsctl.scenario.controllers import make_controller
    from tsctl.scenario.options import OPTIONS, apply_overrides, parse_value

    base = Scenario.paper()
    assert "adapt" not in base.to_dict()["run"]
    data = base.to_dict()
    data["run"]["adapt"] = True
    scenario = from_dict(data)
    assert scenario.adapt and from_dict(scenario.to_dict()).adapt
    r = robot("citedi_2dof")
    assert make_controller("time-scaling", r, paper_reference(), scenario).adaptation
    assert make_controller("time-scaling", r, paper_reference(), base).adaptation is None
    data["run"]["adapt"] = "yes"
    with pytest.raises(tsctl.exceptions.ConfigError, match="run.adapt"):
        from_dict(data)
    args = build_parser().parse_args(["run", "--adapt"])
    option = next(o for o in OPTIONS if o.flag == "--adapt")
    assert apply_overrides(base, {option.key: parse_value(option, getattr(args, option.key))
                                  }).adapt


@pytest.mark.slow
def test_identification_figure(paper_plus_20, tmp_path):
    """plot_identification writes a PNG for an adaptive run."""
    pytest.importorskip("matplotlib")
    from tsctl.plots import plot_identification

    est, plant, _, res = paper_plus_20
    path = plot_identification({"time-scaling": res}, est, plant, tmp_path / "id.png")
    assert path.stat().st_size > 10_000


def _lookahead_adapt(est, plant, reference, duration=10.0, **kwargs):
    from tsctl.control import CONTROLLERS

    kwargs.setdefault("gains", PAPER)
    controller = CONTROLLERS["lookahead"](est, reference, **kwargs)
    controller.adapt()
    return tsctl.simulate(controller, plant, duration=duration)


def _spectral_mass_error(estimate, plant, theta, seed=0):
    """Max over 10 random configurations of ‖M̂ − M‖₂ / ‖M‖₂."""
    rng = np.random.default_rng(seed)
    qs = rng.uniform(-np.pi, np.pi, (10, plant.dof))
    want = _mass_matrices(plant.model, dynamic_parameters(plant.model), qs)
    got = _mass_matrices(estimate.model, theta, qs)
    return max(np.linalg.norm(a - b, 2) / np.linalg.norm(b, 2)
               for a, b in zip(got, want, strict=True))


@pytest.fixture(scope="module")
def lookahead_plus_20():
    """Lookahead --adapt on the paper's circle, plant +20 %, estimate not told (10 s)."""
    est, plant = tsctl.estimate_and_plant(robot("citedi_2dof"), tsctl.ModelError(mass_scale=1.2))
    return est, plant, _lookahead_adapt(est, plant, paper_reference())


@pytest.mark.slow
def test_lookahead_adapt_on_the_paper_circle(lookahead_plus_20):
    """Lookahead --adapt on the paper's circle, plant +20 %, meets the targets.

    No saturated step after 2 s, RMS error of the last 3 s ≤ 0.005 rad, mean path speed
    ≥ 0.95 of the true optimum (measured: 0 steps, 0.0020 rad, 0.981).
    """
    _, _, res = lookahead_plus_20
    m = res.metrics(3.0)
    assert not res.saturated[res.t >= 2.0].any()
    assert m.rms_error <= 0.005, m.rms_error
    assert m.optimum_ratio >= 0.95, m.optimum_ratio


@pytest.mark.slow
def test_lookahead_adapt_identifies_the_mass_matrix(lookahead_plus_20):
    """By t = 3 s the model in use has ‖M̂ − M‖ ≤ 1 % of ‖M‖.

    At 10 random configurations (measured 0.13 %); the estimate it started from is 20 %
    off.
    """
    est, plant, res = lookahead_plus_20
    a = res.adaptation
    k = np.flatnonzero(a["t"] <= 3.0 + 1e-9)[-1]
    assert _spectral_mass_error(est, plant, dynamic_parameters(est.model)) > 0.15
    assert _spectral_mass_error(est, plant, a["theta"][k]) <= 0.01


@pytest.mark.slow
@pytest.mark.parametrize("scale", [0.7, 1.5])
def test_lookahead_adapt_optimistic_and_pessimistic(scale):
    """Plant masses ×0.7 (a pessimistic estimate) and ×1.5 (optimistic) meet the targets.

    No saturated step after 3 s and RMS ≤ 0.01 rad over the last 3 s (measured: 0 and
    0.0034 rad, 0 and 0.0015 rad).
    """
    est, plant = tsctl.estimate_and_plant(robot("citedi_2dof"),
                                          tsctl.ModelError(mass_scale=scale))
    res = _lookahead_adapt(est, plant, paper_reference())
    assert not res.saturated[res.t >= 3.0].any(), scale
    assert res.metrics(3.0).rms_error <= 0.01, (scale, res.metrics(3.0).rms_error)


@pytest.mark.slow
def test_lookahead_adapt_panda_payload():
    """Panda with an unknown 3 kg payload at the tool meets the targets.

    Torque-limited circle in joints 1 and 3, with Panda's limits (speeds, as a scenario
    keeps them, and its 1000 N·m/s torque rate): no saturated or rate-clipped step after
    3 s, RMS ≤ 0.01 rad, optimum_ratio ≥ 0.9 (measured: 0, 0.0006 rad, 0.928). Without
    the speed limits the arm runs at 1.8x them, where the torque the path's curvature
    needs changes faster than the rate limit allows: 8.5 % of the steps clip
    (docs/method.md, torque-rate limits).
    """
    r = robot("panda")
    est, plant = tsctl.estimate_and_plant(r, tsctl.ModelError(payload_mass=3.0))
    reference = tsctl.Reference(Circle(center=r.q_initial, radius=0.4, speed=12.0,
                                       joints=(0, 2)), PaperTiming())
    res = _lookahead_adapt(est, plant, reference, gains=tsctl.TrackingGains(kp=400.0, kv=40.0),
                           velocity_limit=True)
    assert res.rate_limited is not None
    m = res.metrics(3.0)
    assert not res.saturated[res.t >= 3.0].any()
    assert m.rms_error <= 0.01, m.rms_error
    assert m.optimum_ratio >= 0.9, m.optimum_ratio


@pytest.fixture(scope="module")
def lookahead_realistic():
    """Lookahead --adapt, paper's circle, plant +20 %, realistic sensing chain (10 s).

    The run of the chain as it is, then four with a white noise of 1 µrad (seeds 1-4) on
    the encoders, a thousandth of their quantum: the adaptive closed loop is chaotic
    through this chain (tiny differences change the sequence of models), so its error is
    a distribution. And the fixed estimate through the same chain, for comparison.
    """
    from tsctl.control import CONTROLLERS
    from tsctl.simulation import sensing_preset

    est, plant = tsctl.estimate_and_plant(robot("citedi_2dof"), tsctl.ModelError(mass_scale=1.2))
    runs = []
    for seed in range(5):
        controller = CONTROLLERS["lookahead"](est, paper_reference(), gains=PAPER)
        controller.adapt()
        chain = sensing_preset("realistic", plant, noise=1e-6 if seed else 0.0, seed=seed)
        runs.append(tsctl.simulate(controller, plant, duration=10.0, sensing=chain))
    fixed = tsctl.simulate(CONTROLLERS["lookahead"](est, paper_reference(), gains=PAPER), plant,
                           duration=10.0, sensing=sensing_preset("realistic", plant))
    return est, plant, runs, fixed


@pytest.mark.slow
def test_lookahead_adapt_through_the_realistic_chain(lookahead_realistic):
    """The paper's case through the realistic sensing chain: the model is learnt.

    Quantised encoders (2000 counts/rev), one period of delay, a 50 Hz filtered
    velocity, a 14-bit D/A: the identifier fits the measured q itself (centred local
    polynomial, commands aligned with the delay) and discounts the quantisation noise,
    so the model is trusted and right in every run: ‖M̂ − M‖ ≤ 1 % by t = 3 s (measured
    0.2 %) and no saturated step after 3 s; over the five runs the median margin at the
    end is high (measured 0.94; 0.81 at the lowest, where the residual the chain leaves
    exceeds the trust bound for a while) and the median error is below a sixth of the
    fixed estimate's (measured 0.014 against 0.116 rad; the RMS target of 0.01 rad is met
    with the state observer, the next test).
    """
    est, plant, runs, fixed = lookahead_realistic
    for res in runs:
        a = res.adaptation
        k = np.flatnonzero(a["t"] <= 3.0 + 1e-9)[-1]
        assert _spectral_mass_error(est, plant, a["theta"][k]) <= 0.01
        assert not res.saturated[res.t >= 3.0].any()
    assert np.median([res.adaptation["margin"][-1] for res in runs]) > 0.9
    errors = [res.metrics(3.0).rms_error for res in runs]
    assert np.median(errors) <= fixed.metrics(3.0).rms_error / 6, errors


@pytest.fixture(scope="module")
def lookahead_realistic_observed():
    """The same run with the state observer (--observer): delay compensation on the model."""
    from tsctl.control import CONTROLLERS
    from tsctl.estimation import ObserverOptions, observed
    from tsctl.simulation import sensing_preset

    est, plant = tsctl.estimate_and_plant(robot("citedi_2dof"), tsctl.ModelError(mass_scale=1.2))
    controller = CONTROLLERS["lookahead"](est, paper_reference(), gains=PAPER)
    controller.adapt()
    controller = observed(controller, ObserverOptions(delay=1))
    return tsctl.simulate(controller, plant, duration=10.0,
                          sensing=sensing_preset("realistic", plant))


@pytest.mark.slow
def test_lookahead_adapt_realistic_chain_rms_target(lookahead_realistic_observed):
    """The issue's target with sensing, met by the state observer (``--observer``).

    Quantised encoders, one period of delay, a 50 Hz filtered velocity, a 14-bit D/A;
    the controller reads them through the model-based observer predicting across the
    delay (:mod:`tsctl.estimation`): no saturated step after 3 s and RMS over the last
    3 s ≤ 0.01 rad (measured 0 and 0.0044 rad; without the observer 0.0106, the
    previous test).
    """
    res = lookahead_realistic_observed
    assert not res.saturated[res.t >= 3.0].any()
    assert res.metrics(3.0).rms_error <= 0.01, res.metrics(3.0).rms_error


def test_the_identifier_does_not_use_the_velocity_estimate():
    """The identifier's samples depend on the measured q and the commands only.

    Feeding it garbage velocities changes nothing; its smoothed q̇ of a quantised ramp
    is the ramp's speed within the quantisation's reach.
    """
    from tsctl.identification import Identifier

    r = robot("citedi_2dof")
    rng = np.random.default_rng(0)
    t = np.arange(400) * 1e-3
    q = np.c_[np.sin(3 * t), 0.5 + 2.0 * t]
    q = np.round(q / (2 * np.pi / 2000)) * (2 * np.pi / 2000)  # 2000 counts/rev
    u = rng.normal(size=(t.size, 2))
    outs = []
    for v in (np.zeros(2), None):
        ident = Identifier(r, 1e-3)
        for k in range(t.size):
            ident.observe(q[k], rng.normal(size=2) * 100 if v is None else v, u[k])
        outs.append((ident.estimator.info.copy(), ident.estimator.eta.copy()))
    np.testing.assert_array_equal(outs[0][0], outs[1][0])
    np.testing.assert_array_equal(outs[0][1], outs[1][1])
    _, v_fit, _, sigma = ident.fit.sample(q[-ident.fit.size:])
    assert abs(v_fit[1] - 2.0) < 0.01
    assert 0.5 < sigma[1] / (2 * np.pi / 2000 / np.sqrt(12)) < 1.5


def test_lookahead_adapt_starts_at_the_low_margin():
    """A look-ahead controller with --adapt plans at μ_min from the first step on.

    Before any evidence its viable set uses the margin the records give (0.7), not the
    0.95 it was built with: it is refreshed when the adaptation resets, before the loop.
    """
    from tsctl.control import CONTROLLERS

    controller = CONTROLLERS["lookahead"](robot("citedi_2dof"), paper_reference())
    controller.adapt()
    low = controller.adaptation.options.margin.low
    controller.reset()
    assert controller.viable.margin == low and controller.margin == low
    res = tsctl.simulate(controller, duration=0.1)
    assert controller.viable.margin == low and controller.margin == low
    assert res.adaptation["margin"][0] == low


def _adaptive_lookahead(est):
    from tsctl.control import CONTROLLERS

    controller = CONTROLLERS["lookahead"](est, paper_reference())
    controller.adapt()
    return controller


def test_models_land_whole_at_their_landing_step():
    """A model update changes the estimate and the viable set together, `latency` steps on.

    Replaying a run step by step: the estimate's parameters and the viable set change
    only at the steps where an update lands, k + latency for an update started after
    step k (every 50 steps), and always both together once a model is trusted.
    """
    est, plant = tsctl.estimate_and_plant(robot("citedi_2dof"), tsctl.ModelError(mass_scale=1.2))
    res = tsctl.simulate(_adaptive_lookahead(est), plant, duration=1.0)
    controller = _adaptive_lookahead(est)
    controller.reset()
    a = controller.adaptation
    changed_model, changed_set = [], []
    for k, t in enumerate(res.t):
        theta, x_max = dynamic_parameters(controller.estimate.model), controller.viable.x_max
        controller.step(t, res.q[k], res.v[k])
        controller.read_back(t, res.q[k], res.v[k], res.u_applied[k])
        now = dynamic_parameters(controller.estimate.model)
        changed_model.append(not np.array_equal(theta, now))
        changed_set.append(controller.viable.x_max is not x_max)
    landings = [k for k in range(len(res.t)) if (k + 1 - a.options.latency) % a.every == 0
                and k + 1 > a.every]
    assert set(np.flatnonzero(changed_model)) <= set(landings)
    assert set(np.flatnonzero(changed_set)) <= set(landings)
    first = changed_model.index(True)
    assert changed_model[first:] == changed_set[first:]
    np.testing.assert_array_equal(controller.adaptation.record()["theta"], res.adaptation["theta"])


def test_threaded_updates_give_the_simulated_models():
    """The model updates on a worker thread give the model sequence of the simulation.

    A run's measurements and applied commands are replayed into a fresh controller whose
    updates run on the worker (waiting at a landing step if the worker is late), which
    takes the samples between updates as they come due: the landed models and margins
    are those of the simulated run, bit for bit, the worker's idle catch-ups took
    samples, and no regression work ran on the loop's thread.
    """
    import threading

    import tsctl.identification.identifier as identifier

    est, plant = tsctl.estimate_and_plant(robot("citedi_2dof"), tsctl.ModelError(mass_scale=1.2))
    res = tsctl.simulate(_adaptive_lookahead(est), plant, duration=1.0)
    controller = _adaptive_lookahead(est)
    controller.reset()
    loop = threading.get_ident()
    threads = set()
    original = identifier.Identifier.catch_up

    def catch_up(self, count=None):
        threads.add(threading.get_ident())
        return original(self, count)

    identifier.Identifier.catch_up = catch_up
    a = controller.adaptation
    idle_taken = []
    own = a.catch_up
    a.catch_up = lambda: idle_taken.append(own()) or idle_taken[-1]
    try:
        with a.threaded(block_late=True, sample_interval=1e-4):
            for k, t in enumerate(res.t):
                controller.step(t, res.q[k], res.v[k])
                controller.read_back(t, res.q[k], res.v[k], res.u_applied[k])
                if k % 10 == 0:
                    time.sleep(5e-4)  # the worker's idle catch-ups run between updates
    finally:
        identifier.Identifier.catch_up = original
    assert threads and loop not in threads
    assert sum(idle_taken) > 0
    got, want = controller.adaptation.record(), res.adaptation
    for key in ("t", "theta", "margin", "residual"):
        np.testing.assert_array_equal(got[key], want[key], err_msg=key)


def test_the_idle_catch_up_stops_at_the_next_update():
    """The worker's catch-up between updates never takes a sample the next update lacks.

    With pushes well past the count at which the next update starts, it takes the
    samples due up to that count and no further; after that update it may go on to the
    one after.
    """
    est, _ = tsctl.estimate_and_plant(robot("citedi_2dof"), tsctl.ModelError(mass_scale=1.2))
    controller = _adaptive_lookahead(est)
    controller.reset()
    a, ident = controller.adaptation, controller.adaptation.identifier
    rng = np.random.default_rng(3)
    start = -(-(ident.span + 2 * ident.decimation) // a.every) * a.every  # an update's count
    for k in range(start + 3 * a.every):
        ident.push(0.3 * np.sin(0.01 * k + np.arange(2)), rng.uniform(-1, 1, 2))
    a.compute(start - a.every, start - a.every)  # the update before it
    assert a.catch_up() > 0
    assert ident._next - ident.decimation <= start < ident._next
    assert a.catch_up() == 0
    a.compute(start, start)  # the update at that count
    assert a.catch_up() > 0
    assert ident._next - ident.decimation <= start + a.every < ident._next


def test_own_joints_go_by_each_joints_recent_evidence():
    """A joint keeps the estimate's rows where those explain its recent rows better.

    Where the identified parameters explain a joint better, or as well, the joint takes
    them; a joint without recent rows keeps its last choice.
    """
    from tsctl.identification.adaptive import own_joints

    residual = np.array([0.1, 0.5, 0.2, 0.3, 0.0])
    prior = np.array([2.0, 0.1, 0.2, 0.0, 0.0])
    recent = np.array([True, True, True, False, False])
    last = np.array([True, False, True, True, False])
    np.testing.assert_array_equal(own_joints(residual, prior, recent, last),
                                  [False, True, False, True, False])


@pytest.mark.slow
def test_an_identified_model_does_not_spin_a_light_wrist_the_path_holds():
    """A UR10 with an unknown 9 kg payload on its wrist axis tracks its circle, no spin.

    The identified model put gravity, Coriolis and viscous torques on wrist 3 (6e-4 kg·m²)
    that the plant does not have and its feedback cannot hold: the run diverged at 1.2 s
    (wrist 3 past 50 rad/s). With the estimate's rows kept where they explain the joint
    better, wrist 3 stays within its speed limit and the arm tracks within 0.01 rad.
    """
    from tsctl.scenario import from_dict, run_scenario

    scenario = from_dict({
        "robot": {"spec": "ur10"}, "path": {"kind": "circle"},
        "run": {"controllers": ["lookahead"], "duration": 4.0, "adapt": True},
        "model_error": {"mass_scale": 1.135159, "payload_mass": 9.054805,
                        "friction_scale": 0.501340}})
    result = run_scenario(scenario, figures=False)["lookahead"]
    late = result.t >= 2.0
    wrist = result.joint_names.index("wrist_3_joint")
    speed = np.abs(result.v[:len(result.t)][late, wrist]) / result.velocity_limit[wrist]
    assert speed.max() < 1.0
    error = result.q_ref[late] - result.q[:len(result.t)][late]
    assert np.sqrt(np.mean(np.sum(error ** 2, axis=1))) < 0.01
