"""Second engine: the actuator's MJCF simulated in MuJoCo under the same input conditions.

The model is :mod:`cfb_pin.description.mjcf`'s.

MuJoCo is optional (``pip install 'cfb_pin[mujoco]'``) and imported only when a simulation runs.

Carrier prescription (kinematic, not a servo): each carrier dof gets a large armature
(:data:`CARRIER_ARMATURE`, kg m^2) and the generalized force armature * u''(t), so during a step it
accelerates as prescribed whatever the branch pushes back with (the reaction changes its acceleration by
reaction / armature, ~1e-5 rad/s^2); after every step its qpos and qvel are overwritten with u(t), u'(t)
exactly. No position servo or stiffness gain is involved. The loops are MuJoCo's soft equality
constraints (connect and weld, ``solref`` / ``solimp`` of :class:`cfb_pin.description.mjcf.MjcfOptions`), so their gaps
are small but not zero; they are reported. The load history of a condition acts on the output dof.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass

import numpy as np

from ..description.mjcf import MjcfOptions, actuator_mjcf
from ..description.parts import ACTUATOR_BRANCH_PREFIXES, CARRIER_JOINTS, OUTPUT_JOINT, ActuatorLayout
from ..errors import ConfigError, OptionalDependencyError
from ..model.conditions import Condition
from ..model.design import Design
from ..units import nmm_to_nm

__all__ = [
    "CARRIER_ARMATURE",
    "MujocoResponse",
    "import_mujoco",
    "mujoco_available",
    "simulate_condition_mujoco",
    "compare_responses",
]

#: Armature added to each carrier dof so that the branch reaction barely perturbs its prescribed motion, kg m^2.
CARRIER_ARMATURE = 1e3


def import_mujoco():
    """The ``mujoco`` module, or :class:`OptionalDependencyError` naming the extra that installs it."""
    try:
        import mujoco
    except ImportError as exc:
        raise OptionalDependencyError("mujoco", "mujoco") from exc
    return mujoco


def mujoco_available() -> bool:
    """True when MuJoCo can be imported."""
    try:
        import_mujoco()
    except OptionalDependencyError:
        return False
    return True


@dataclass(frozen=True)
class MujocoResponse:
    """MuJoCo trajectory of one condition.

    Attributes:
        name: Condition name.
        time: Recorded times, s.
        u1, u2: Carrier angles, rad.
        q: Output angle, rad.
        loop_gap: Largest gap of the connect/weld site pairs, m.
        loop_angle_gap: Largest weld rotation residual, rad.
        timestep: MuJoCo step, s.
        integrator: MuJoCo integrator.
        wall_time: Wall-clock time of the run, s.
    """

    name: str
    time: np.ndarray
    u1: np.ndarray
    u2: np.ndarray
    q: np.ndarray
    loop_gap: np.ndarray
    loop_angle_gap: np.ndarray
    timestep: float
    integrator: str
    wall_time: float

    @property
    def simulated_per_wall_second(self) -> float:
        """Simulated seconds per wall-clock second."""
        return float(self.time[-1] - self.time[0]) / self.wall_time if self.wall_time > 0 else math.inf

    def summary(self) -> dict:
        """Scalar results (JSON-ready)."""
        return {
            "name": self.name,
            "final_q": float(self.q[-1]),
            "max_loop_gap_m": float(np.max(self.loop_gap)),
            "max_loop_angle_gap_rad": float(np.max(self.loop_angle_gap)),
            "timestep_s": self.timestep,
            "integrator": self.integrator,
            "wall_time_s": self.wall_time,
            "simulated_seconds_per_wall_second": self.simulated_per_wall_second,
        }


def _angle_between(R1: np.ndarray, R2: np.ndarray) -> float:
    """Rotation angle of R1^T R2, rad."""
    cos = (np.trace(R1.T @ R2) - 1.0) / 2.0
    return float(math.acos(max(-1.0, min(1.0, cos))))


def simulate_condition_mujoco(
    design: Design,
    condition: Condition,
    *,
    layout: ActuatorLayout | None = None,
    options: MjcfOptions | None = None,
    record_interval: float = 1e-3,
    initial_positions: dict | None = None,
) -> MujocoResponse:
    """Simulate ``condition`` on the MJCF of ``design`` in MuJoCo (carriers prescribed kinematically).

    Args:
        design: Branch design.
        condition: Carrier histories (rad), load (N mm) and duration (s).
        layout: Actuator layout (as for the URDF; sets the output damping).
        options: MJCF options (time step, constraint softness, integrator).
        record_interval: Time between recorded samples, s (rounded to whole steps).
        initial_positions: Optional ``{joint name: value}`` initial configuration (rad / m), e.g. from the
            Pinocchio model's closed initial state; default: the installed pose with the carriers at u(0).

    Raises:
        OptionalDependencyError: MuJoCo is not installed.
        ConfigError: The model has no carrier/output joint of the expected names.
    """
    mujoco = import_mujoco()
    options = MjcfOptions() if options is None else options
    if options.carrier_servo_gain is not None:
        raise ConfigError(
            "simulate_condition_mujoco prescribes the carriers kinematically; pass MjcfOptions "
            "without carrier_servo_gain",
            key="options.carrier_servo_gain",
            value=options.carrier_servo_gain,
        )
    model = mujoco.MjModel.from_xml_string(actuator_mjcf(design, layout=layout, options=options))
    data = mujoco.MjData(model)

    def joint(name):
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            raise ConfigError(f"the MJCF has no joint '{name}'", key="joint", value=name)
        return int(model.jnt_qposadr[jid]), int(model.jnt_dofadr[jid])

    carriers = [joint(n) for n in CARRIER_JOINTS]
    out_q, out_v = joint(OUTPUT_JOINT)
    cq = np.array([c[0] for c in carriers])
    cv = np.array([c[1] for c in carriers])
    model.dof_armature[cv] = CARRIER_ARMATURE

    def site(name):
        sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
        if sid < 0:
            raise ConfigError(f"the MJCF has no site '{name}'", key="site", value=name)
        return sid

    points = [(site(f"{p}hinge_Q_1"), site(f"{p}hinge_Q_2")) for p in ACTUATOR_BRANCH_PREFIXES]
    welds = [(site(f"{p}oldham_weld_1"), site(f"{p}oldham_weld_2")) for p in ACTUATOR_BRANCH_PREFIXES]

    def inputs(t):
        (u1, du1, ddu1), (u2, du2, ddu2) = condition.inputs(t)
        return np.array([u1, u2], dtype=float), np.array([du1, du2], dtype=float), np.array([ddu1, ddu2], dtype=float)

    h = float(model.opt.timestep)
    steps = max(1, int(math.ceil(condition.duration / h - 1e-9)))
    every = max(1, int(round(record_interval / h)))
    for name, value in (initial_positions or {}).items():
        data.qpos[joint(name)[0]] = value
    u, du, _ = inputs(0.0)
    data.qpos[cq], data.qvel[cv] = u, du
    mujoco.mj_forward(model, data)
    records = {k: [] for k in ("time", "u1", "u2", "q", "gap", "angle")}

    def record(t):
        gap = max(float(np.linalg.norm(data.site_xpos[a] - data.site_xpos[b])) for a, b in points + welds)
        angle = max(_angle_between(data.site_xmat[a].reshape(3, 3), data.site_xmat[b].reshape(3, 3)) for a, b in welds)
        records["time"].append(t)
        records["u1"].append(float(data.qpos[cq[0]]))
        records["u2"].append(float(data.qpos[cq[1]]))
        records["q"].append(float(data.qpos[out_q]))
        records["gap"].append(gap)
        records["angle"].append(angle)

    record(0.0)
    start = _time.perf_counter()
    for step in range(1, steps + 1):
        t = (step - 1) * h
        _, _, ddu = inputs(t)
        data.qfrc_applied[:] = 0.0
        data.qfrc_applied[cv] = CARRIER_ARMATURE * ddu
        data.qfrc_applied[out_v] = nmm_to_nm(float(condition.load(t)))
        mujoco.mj_step(model, data)
        u, du, _ = inputs(step * h)
        data.qpos[cq], data.qvel[cv] = u, du
        if step % every == 0 or step == steps:
            mujoco.mj_kinematics(model, data)
            record(step * h)
    wall = _time.perf_counter() - start
    return MujocoResponse(
        name=condition.name,
        time=np.array(records["time"]),
        u1=np.array(records["u1"]),
        u2=np.array(records["u2"]),
        q=np.array(records["q"]),
        loop_gap=np.array(records["gap"]),
        loop_angle_gap=np.array(records["angle"]),
        timestep=h,
        integrator=options.integrator,
        wall_time=wall,
    )


def compare_responses(time, q, response: MujocoResponse) -> dict:
    """Difference between another engine's q(t) and MuJoCo's (interpolated onto ``time``), rad.

    Returns:
        ``{"max_abs_difference": ..., "rmse_difference": ..., "final_difference": ...}``.
    """
    time, q = np.asarray(time, dtype=float), np.asarray(q, dtype=float)
    inside = (time >= response.time[0]) & (time <= response.time[-1])
    difference = q[inside] - np.interp(time[inside], response.time, response.q)
    return {
        "max_abs_difference": float(np.max(np.abs(difference))),
        "rmse_difference": float(np.sqrt(np.mean(difference**2))),
        "final_difference": float(q[-1] - response.q[-1]),
    }
