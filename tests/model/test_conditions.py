"""Input histories: values, exact derivatives (against finite differences), defaults and spec parsing."""

import json

import numpy as np
import pytest

from cfb_pin.errors import ConfigError
from cfb_pin.model.conditions import (
    CONDITION_NAMES,
    DEFAULT_AMPLITUDES,
    PAPER_RESPONSES,
    Condition,
    Constant,
    FunctionHistory,
    QuinticRamp,
    SampledHistory,
    Waypoints,
    condition_from_spec,
    conditions_from_specs,
    default_conditions,
    history_from_spec,
)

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


def test_default_conditions_follow_the_paper():
    conditions = default_conditions()
    assert tuple(c.name for c in conditions) == CONDITION_NAMES == tuple(PAPER_RESPONSES)
    final = {c.name: (c.u1(c.duration), c.u2(c.duration)) for c in conditions}
    assert final["single"] == pytest.approx((DEFAULT_AMPLITUDES["single"], 0.0))
    assert final["opposite"] == pytest.approx((0.5, -0.5))
    assert final["same"] == pytest.approx((1.7427, 1.7427))
    assert all(c.duration == pytest.approx(1.5) for c in conditions)
    t = np.linspace(0, 1.5, 31)
    opposite = conditions[1]
    assert np.allclose(opposite.u1(t), -opposite.u2(t))
    short = default_conditions(ramp_time=0.2, hold_time=0.1, amplitudes={"same": 0.3})
    assert short[2].duration == pytest.approx(0.3) and short[2].u1(0.2) == pytest.approx(0.3)


@pytest.mark.parametrize(
    "call, key",
    [
        (lambda: QuinticRamp(0, 1, duration=0.0), "duration"),
        (lambda: default_conditions(ramp_time=-1), "ramp_time"),
        (lambda: default_conditions(hold_time=-0.1), "hold_time"),
        (lambda: default_conditions(amplitudes={"twist": 1.0}), "amplitudes"),
        (lambda: Waypoints((0.0, 0.0), (1.0, 2.0)), "waypoints.times"),
        (lambda: Condition("x", Constant(0), Constant(0), 0.0), "duration"),
        (lambda: Condition("x", 0.0, Constant(0), 1.0), "u1"),
        (lambda: history_from_spec({"type": "spline"}), "history"),
        (lambda: history_from_spec({"type": "ramp"}), "history"),
        (lambda: condition_from_spec({"name": "x", "u1": 0.0}), "u2"),
        (lambda: conditions_from_specs([{"name": "a", "u1": 0, "u2": 0, "duration": 1}] * 2), "name"),
    ],
)
def test_invalid_inputs_name_the_parameter(call, key):
    with pytest.raises(ConfigError) as info:
        call()
    assert info.value.key == key


def test_specs_round_trip_through_json():
    for condition in default_conditions():
        spec = json.loads(json.dumps(condition.to_dict()))
        again = condition_from_spec(spec)
        t = np.linspace(0, condition.duration, 17)
        for a, b in zip(condition.inputs(t), again.inputs(t)):
            assert np.allclose(a, b)
    for history in HISTORIES[:4]:
        again = history_from_spec(json.loads(json.dumps(history.to_dict())))
        t = np.linspace(-0.1, 1.4, 29)
        assert np.allclose(history.evaluate(t), again.evaluate(t))
    assert history_from_spec(0.25)(np.array([0.0, 3.0])).tolist() == [0.25, 0.25]
