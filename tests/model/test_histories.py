"""Input histories: values and exact derivatives (against finite differences), ramps, waypoints, splines."""

import numpy as np
import pytest

from cfb_pin.model.histories import FunctionHistory, QuinticRamp, SampledHistory, Waypoints

HISTORIES = [
    QuinticRamp(0.1, 0.9, 0.7, 0.2),
    QuinticRamp(0.0, -1.3, 1.0),
    Waypoints((0.0, 0.4, 1.0, 1.3), (0.0, 0.5, -0.2, 0.1)),
    SampledHistory((0.0, 0.3, 0.55, 0.9, 1.2), (0.0, 0.2, 0.1, 0.6, 0.4)),
    FunctionHistory(np.sin, np.cos, lambda t: -np.sin(t), label="sine"),
]


def central_difference(f, t, h=1e-6):
    return (f(t + h) - f(t - h)) / (2 * h)


@pytest.mark.parametrize("history", HISTORIES, ids=lambda h: type(h).__name__)
def test_rates_are_the_derivatives_of_the_values(history):
    t = np.linspace(0.013, 1.187, 97)  # avoids the knots, where finite differences straddle two pieces
    value, rate, accel = history.evaluate(t)
    assert np.allclose(rate, central_difference(lambda s: history.evaluate(s)[0], t), atol=1e-7)
    assert np.allclose(accel, central_difference(lambda s: history.evaluate(s)[1], t), atol=1e-6)
    assert np.array_equal(history(t), value)


def test_quintic_ramp_is_rest_to_rest_and_holds():
    ramp = QuinticRamp(0.2, 0.9, duration=0.8, start_time=0.1)
    value, rate, accel = ramp.evaluate(np.array([0.0, 0.1, 0.9, 1.5]))
    assert np.allclose(value, [0.2, 0.2, 0.9, 0.9])
    assert np.allclose(rate, 0.0) and np.allclose(accel, 0.0)
    # Midpoint: half way, peak rate 15/8 * span / T, zero acceleration.
    v, r, a = ramp.evaluate(0.5)
    assert v == pytest.approx(0.55)
    assert r == pytest.approx(15 / 8 * 0.7 / 0.8)
    assert a == pytest.approx(0.0, abs=1e-12)
    t = np.linspace(0.1, 0.9, 401)
    assert np.all(np.diff(ramp(t)) > 0)  # monotonic


def test_waypoints_pass_through_their_points_at_rest():
    history = Waypoints((0.0, 0.5, 1.5), (0.0, 1.0, -0.5))
    value, rate, accel = history.evaluate(np.array([0.0, 0.5, 1.5, 2.0]))
    assert np.allclose(value, [0.0, 1.0, -0.5, -0.5])
    assert np.allclose(rate, 0.0) and np.allclose(accel, 0.0, atol=1e-12)


def test_sampled_history_interpolates_and_is_natural():
    t = (0.0, 0.25, 0.5, 0.75, 1.0)
    linear = SampledHistory(t, tuple(2 * x - 1 for x in t))
    probe = np.linspace(0, 1, 23)
    value, rate, accel = linear.evaluate(probe)
    assert np.allclose(value, 2 * probe - 1) and np.allclose(rate, 2.0) and np.allclose(accel, 0.0)
    curved = SampledHistory(t, (0.0, 0.3, -0.1, 0.4, 0.2))
    assert np.allclose(curved(np.array(t)), [0.0, 0.3, -0.1, 0.4, 0.2])
    assert np.allclose(curved.evaluate(np.array([0.0, 1.0]))[2], 0.0)  # natural end conditions
    assert np.allclose(curved.evaluate(np.array([-1.0, 2.0]))[0], [0.0, 0.2])  # holds outside
