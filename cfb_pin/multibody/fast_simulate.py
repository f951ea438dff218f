"""Driver of the compiled dynamics (SI): the input table, the chunks, the reference step where a chunk fails.

:func:`simulate_compiled` is what :func:`cfb_pin.multibody.integrate.simulate` runs with
``SimulationSettings.method="compiled"`` (:mod:`cfb_pin.multibody.compiled` holds the compiled step). It
returns the same :class:`~cfb_pin.multibody.integrate.SimulationResult` as the reference path, or None where
no compiled step is available (the caller then runs the reference).
"""

from __future__ import annotations

import time

import numpy as np

from .compiled import CHUNK_STEPS, CompiledDynamics, compiled_dynamics

__all__ = ["simulate_compiled"]


def _evaluate(history, times: np.ndarray) -> np.ndarray:
    """(3, n): value, rate and second derivative of a history at ``times`` (vectorised where it can be)."""
    try:
        values = np.array([np.broadcast_to(np.asarray(x, dtype=float), times.shape) for x in history.evaluate(times)])
        if values.shape == (3, times.size):
            return values
    except (TypeError, ValueError):
        pass
    return np.array([np.asarray(history.evaluate(t), dtype=float).reshape(3) for t in times]).T


def _input_table(dynamics: CompiledDynamics, inputs, h: float, steps: int) -> np.ndarray:
    """Per step k = 1..steps: prescribed accelerations at t_k - h/2 and t_k, applied forces there, u(t_k), u'(t_k)."""
    k = np.arange(1, steps + 1)
    half, end = (k - 1) * h + 0.5 * h, k * h  # the reference's floats: t + 0.5 h and step * h
    nv, n_held = dynamics.nv, len(dynamics.held)
    table = np.zeros((steps, dynamics.input_size))
    cuts = np.cumsum([0, n_held, n_held, nv, nv, n_held, n_held])
    for column, history in enumerate(inputs.prescribed.values()):
        at_half, at_end = _evaluate(history, half), _evaluate(history, end)
        table[:, cuts[0] + column] = at_half[2]
        table[:, cuts[1] + column] = at_end[2]
        table[:, cuts[4] + column] = at_end[0]
        table[:, cuts[5] + column] = at_end[1]
    for name, history in inputs.applied.items():
        index = inputs.applied_index[name]
        table[:, cuts[2] + index] += _evaluate(history, half)[0]
        table[:, cuts[3] + index] += _evaluate(history, end)[0]
    return table


def _integrate(system, dynamics: CompiledDynamics, state, table, settings, reference) -> tuple:
    """(states, outputs) after each step; a step the compiled projection leaves open is redone by the reference."""
    derivative, project, rk4_step = reference
    steps, nv = table.shape[0], dynamics.nv
    states, outputs = np.empty((steps, 3 * nv)), np.empty((steps, dynamics.output_size))
    control = np.array([settings.time_step, settings.position_tolerance])
    size_column, h, done = nv + len(dynamics.held), settings.time_step, 0
    while done < steps:
        count = min(CHUNK_STEPS, steps - done)
        block = table[done : done + CHUNK_STEPS]
        if count < CHUNK_STEPS:
            block = np.vstack([block, np.repeat(block[-1:], CHUNK_STEPS - count, axis=0)])
        xs, outs = dynamics.run(state, block, control)
        good = np.isfinite(xs[:count]).all(axis=1) & (outs[:count, size_column] <= settings.position_tolerance)
        good &= np.isfinite(outs[:count]).all(axis=1)
        accepted = count if good.all() else int(np.argmin(good))
        states[done : done + accepted], outputs[done : done + accepted] = xs[:accepted], outs[:accepted]
        state = xs[accepted - 1] if accepted else state
        done += accepted
        if accepted < count:  # the reference redoes this step (and raises what it raises)
            q, v = rk4_step(
                system, derivative, done * h, (done + 1) * h, h, state[:nv], state[nv : 2 * nv], state[2 * nv :]
            )
            q, v = project((done + 1) * h, q, v)
            acc = derivative((done + 1) * h, q, v)
            state = np.concatenate([q, v, acc.a])
            states[done] = state
            gaps = system.loop_gaps(q)
            outputs[done] = np.concatenate([acc.constraint_force, acc.prescribed_force, [0.0], gaps])
            done += 1
    return states, outputs


def simulate_compiled(system, q0, v0, steps: int, inputs, settings):
    """The compiled path of :func:`cfb_pin.multibody.integrate.simulate`, or None where it is not available.

    The initial projection and accelerations are the reference's; then :func:`_integrate`.
    """
    from .integrate import SimulationResult, _reference_functions, _rk4_step

    dynamics = compiled_dynamics(system, inputs.joints)
    if dynamics is None:
        return None
    derivative, project = _reference_functions(system, inputs, settings)
    h, nv = settings.time_step, dynamics.nv
    start = time.perf_counter()
    q, v = project(0.0, np.asarray(q0, dtype=float), np.asarray(v0, dtype=float))
    first = derivative(0.0, q, v)
    table = _input_table(dynamics, inputs, h, steps)
    states, outputs = _integrate(
        system, dynamics, np.concatenate([q, v, first.a]), table, settings, (derivative, project, _rk4_step)
    )
    k = np.arange(1, steps + 1)
    rows = np.flatnonzero((k % settings.record_every == 0) | (k == steps))
    gap, angle = system.loop_gaps(q)
    n_held = len(dynamics.held)
    result = SimulationResult(
        time=np.concatenate([[0.0], k[rows] * h]),
        q=np.vstack([q, states[rows, :nv]]),
        v=np.vstack([v, states[rows, nv : 2 * nv]]),
        loop_gap=np.concatenate([[gap], outputs[rows, nv + n_held + 1]]),
        loop_angle_gap=np.concatenate([[angle], outputs[rows, nv + n_held + 2]]),
        constraint_force=np.vstack([first.constraint_force, outputs[rows, :nv]]),
        prescribed_force=np.vstack([first.prescribed_force.reshape(1, n_held), outputs[rows, nv : nv + n_held]]),
        prescribed_joints=inputs.joints,
        time_step=h,
        steps=steps,
        wall_time=time.perf_counter() - start,
        method="compiled",
    )
    return result
