import numpy as np
import pytest
from scenarios import timing_laws

from tsctl.exceptions import PathError
from tsctl.timing import PaperTiming, RestToRest


@pytest.mark.parametrize("name", sorted(timing_laws()))
def test_derivatives_match_finite_differences(name):
    """ṡ and s̈ of every timing law match central differences away from its kinks."""
    law = timing_laws()[name]
    h = 1e-6
    t_end = law.t_end if np.isfinite(law.t_end) else 5.0
    kinks = [0.0, t_end] + ([law.ramp_time] if hasattr(law, "ramp_time") else [])
    for t in np.linspace(0.01, t_end - 0.01, 41):
        if min(abs(t - k) for k in kinks) < 1e-4:
            continue
        s, ds, dds = law.evaluate(t)
        sp, dsp, _ = law.evaluate(t + h)
        sm, dsm, _ = law.evaluate(t - h)
        assert abs((sp - sm) / (2 * h) - ds) < 1e-6, f"{name} ṡ at t={t}"
        assert abs((dsp - dsm) / (2 * h) - dds) < 1e-5, f"{name} s̈ at t={t}"


def test_paper_timing_is_equation_39():
    """PaperTiming() is s = t²/2 + 1 for t < 1 and (t - 0.5) + 1 after."""
    law = PaperTiming()
    for t in (0.0, 0.3, 0.99):
        assert law.evaluate(t) == pytest.approx((0.5 * t * t + 1.0, t, 1.0))
    for t in (1.0, 2.5, 9.0):
        assert law.evaluate(t) == pytest.approx(((t - 0.5) + 1.0, 1.0, 0.0))
    assert law.s_start == 1.0


def test_rest_to_rest_starts_and_ends_at_rest():
    """The quintic law has zero velocity and acceleration at both ends and holds s_f."""
    law = RestToRest(1.0, 3.0, 2.0)
    assert law.evaluate(0.0) == (1.0, 0.0, 0.0)
    s, ds, dds = law.evaluate(2.0 - 1e-9)
    assert s == pytest.approx(3.0) and abs(ds) < 1e-6 and abs(dds) < 1e-6
    assert law.evaluate(5.0) == (3.0, 0.0, 0.0)
    ts = np.linspace(0, 2, 201)
    assert np.all(np.diff(law.sample(ts)[:, 0]) >= 0)


@pytest.mark.parametrize("make", [
    lambda: PaperTiming(ramp_time=0.0),
    lambda: PaperTiming(speed=-1.0),
    lambda: RestToRest(1.0, 1.0, 1.0),
    lambda: RestToRest(1.0, 2.0, float("nan")),
])
def test_bad_timing_laws_are_refused(make):
    """Invalid timing-law parameters raise PathError."""
    with pytest.raises(PathError):
        make()
