"""Constrained dynamics and statics of a Pinocchio model with loop closures, springs and prescribed joints.

The engine is generic: it takes a ``pin.Model``, Pinocchio ``RigidConstraintModel`` loop closures
(``CONTACT_3D`` point coincidence, ``CONTACT_6D`` weld), linear springs between frames, per-dof
viscous damping, and, per run, joints whose motion is prescribed (rheonomic constraints). Pinocchio
computes every kinematic and dynamic quantity: mass matrix (CRBA), bias forces (RNEA), frame
placements, Jacobians and classical accelerations. All quantities are SI (m, kg, s, N, N m, rad).

Formulation. With the loop residual c(q) = 0 (world-frame point gaps and, for welds, the rotation
log3(R1 R2^T)), its Jacobian J (rows that are structurally zero, e.g. the out-of-plane rows of a planar
mechanism, are dropped) and the prescribed joints' selection rows S q = u(t), the accelerations solve
the KKT system

    [ M   J^T ] [ a  ]   [ tau - h     ]        tau = springs + damping + applied,
    [ J   0   ] [ -lam ] = [ -gamma + b ]        gamma = J-dot v (loops), b = (0, u''(t)).

Time integration is fixed-step classical RK4 on (q, v); after every step q is projected back onto
c(q) = 0, S q = u(t) by Gauss-Newton (minimum-norm corrections) and v onto J v = 0, S v = u'(t), so
loop gaps stay at the projection tolerance and the prescribed joints follow u(t) exactly.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import ConfigError

__all__ = [
    "DEFAULT_TIME_STEP",
    "STRUCTURAL_ZERO",
    "LinearSpring",
    "SimulationSettings",
    "Accelerations",
    "SimulationResult",
    "StaticsResult",
    "ConstrainedSystem",
    "simulate",
]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: Default RK4 step, s. For the Table II actuator (lowest mode ~9 Hz) halving it changes q(t) by ~1e-11 rad
#: (measured: 2e-10 rad between 1e-3 s and 5e-4 s), far below the 1e-8 rad convergence requirement.
DEFAULT_TIME_STEP = 5e-4
#: Rows of a loop-closure Jacobian with every entry below this (at two generic configurations) are dropped.
STRUCTURAL_ZERO = 1e-12


@dataclass(frozen=True)
class LinearSpring:
    """A linear spring between the origins of two frames.

    Attributes:
        name: Label.
        frame_a: Name of the frame at one end (e.g. the ground pivot E).
        frame_b: Name of the frame at the other end (e.g. the pin P).
        stiffness: N/m (>= 0).
        rest_length: Free length, m (>= 0).
    """

    name: str
    frame_a: str
    frame_b: str
    stiffness: float
    rest_length: float

    def __post_init__(self):
        for key in ("stiffness", "rest_length"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise ConfigError(
                    f"spring '{self.name}': {key} must be a finite number >= 0, got {value!r}", key=key, value=value
                )
            object.__setattr__(self, key, float(value))


@dataclass(frozen=True)
class SimulationSettings:
    """Fixed-step integration and projection settings.

    Attributes:
        time_step: RK4 step, s (> 0).
        record_interval: Time between recorded samples, s; rounded to a whole number of steps (>= 1).
        position_tolerance: Gauss-Newton stops when the closure residual is below this, m (and rad).
        max_projection_iterations: Cap on Gauss-Newton iterations per projection.
    """

    time_step: float = DEFAULT_TIME_STEP
    record_interval: float = 1e-3
    position_tolerance: float = 1e-13
    max_projection_iterations: int = 20

    def __post_init__(self):
        for key in ("time_step", "record_interval", "position_tolerance"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise ConfigError(f"simulation {key} must be a finite number > 0, got {value!r}", key=key, value=value)
            object.__setattr__(self, key, float(value))
        if not isinstance(self.max_projection_iterations, int) or self.max_projection_iterations < 1:
            raise ConfigError(
                f"max_projection_iterations must be an integer >= 1, got {self.max_projection_iterations!r}",
                key="max_projection_iterations",
                value=self.max_projection_iterations,
            )

    @property
    def record_every(self) -> int:
        """Steps between recorded samples."""
        return max(1, int(round(self.record_interval / self.time_step)))


@dataclass(frozen=True)
class Accelerations:
    """Solution of the constrained dynamics at one state.

    Attributes:
        a: Generalized accelerations (nv,), rad/s^2 or m/s^2.
        constraint_force: Generalized constraint force J^T lam of the loops (nv,), N m or N.
        prescribed_force: Generalized force the prescribed joints' drives apply, one per prescribed
            joint (N m for revolute joints).
        multipliers: Loop multipliers lam (active rows), N or N m.
    """

    a: np.ndarray
    constraint_force: np.ndarray
    prescribed_force: np.ndarray
    multipliers: np.ndarray


@dataclass(frozen=True)
class SimulationResult:
    """Recorded trajectory of a constrained simulation.

    Attributes:
        time: Recorded times, s (n,).
        q: Configurations (n, nq).
        v: Velocities (n, nv).
        loop_gap: Largest point gap of any loop closure at each recorded time, m (n,).
        loop_angle_gap: Largest rotation residual of any weld at each recorded time, rad (n,).
        constraint_force: Generalized loop constraint force J^T lam at each recorded time (n, nv).
        prescribed_force: Drive force of each prescribed joint (n, n_prescribed), N m.
        prescribed_joints: Names of the prescribed joints, in the column order of ``prescribed_force``.
        time_step: Integration step, s.
        steps: Number of RK4 steps taken.
        wall_time: Wall-clock time of the integration, s.
    """

    time: np.ndarray
    q: np.ndarray
    v: np.ndarray
    loop_gap: np.ndarray
    loop_angle_gap: np.ndarray
    constraint_force: np.ndarray
    prescribed_force: np.ndarray
    prescribed_joints: tuple[str, ...]
    time_step: float
    steps: int
    wall_time: float

    @property
    def simulated_per_wall_second(self) -> float:
        """Simulated seconds per wall-clock second."""
        return float(self.time[-1] - self.time[0]) / self.wall_time if self.wall_time > 0 else math.inf


@dataclass(frozen=True)
class StaticsResult:
    """Constraint-consistent statics at one configuration (see :meth:`ConstrainedSystem.holding_force`).

    Attributes:
        holding_force: Generalized force on the held coordinate that balances the springs, N m (rad coordinate).
        multipliers: Loop multipliers of the statics, N or N m.
        residual: Norm of the unbalanced generalized force left by the least-squares solve, N m.
        null_space_force: The same holding force from the null-space route N^T dU / N^T ds (1-dof null space).
    """

    holding_force: float
    multipliers: np.ndarray
    residual: float
    null_space_force: float


class ConstrainedSystem:
    """A Pinocchio model with loop closures, springs and damping, ready for dynamics and statics.

    Args:
        model: The kinematic tree (copied; gravity is set from ``gravity``).
        constraint_models: Loop closures, ``CONTACT_3D`` or ``CONTACT_6D`` RigidConstraintModels on ``model``.
        springs: Linear springs between frames of ``model``.
        damping: Viscous damping per velocity coordinate, (nv,) or one value for all, N m s/rad or N s/m;
            default ``model.damping`` (read from the URDF's ``<dynamics damping>``).
        gravity: Gravity vector, m/s^2 (default zero: the actuator lies in a horizontal plane).

    Raises:
        ConfigError: Unknown frame names, wrong damping size, or an unsupported constraint type.
    """

    def __init__(
        self,
        model: pin.Model,
        constraint_models: Sequence,
        springs: Sequence[LinearSpring] = (),
        damping=None,
        gravity=(0.0, 0.0, 0.0),
    ):
        self.model = pin.Model(model)
        self.model.gravity = pin.Motion(np.asarray(gravity, dtype=float), np.zeros(3))
        self.springs = tuple(springs)
        self.constraint_models = tuple(pin.RigidConstraintModel(c) for c in constraint_models)
        nv = self.model.nv
        damping = np.array(self.model.damping if damping is None else damping, dtype=float)
        if damping.ndim == 0:
            damping = np.full(nv, float(damping))
        damping = damping.reshape(-1)
        if damping.shape != (nv,) or not np.all(np.isfinite(damping)) or np.any(damping < 0):
            raise ConfigError(
                f"damping must be {nv} finite values >= 0 (one per velocity coordinate), got {damping!r}",
                key="damping",
                value=damping,
            )
        self.damping = damping
        self._loops = []  # (kind, frame id 1, frame id 2, name)
        for index, cmodel in enumerate(self.constraint_models):
            if cmodel.type == pin.ContactType.CONTACT_3D:
                kind = "point"
            elif cmodel.type == pin.ContactType.CONTACT_6D:
                kind = "weld"
            else:
                raise ConfigError(
                    f"constraint '{cmodel.name}': only CONTACT_3D and CONTACT_6D loop closures are "
                    f"supported, got {cmodel.type}",
                    key="constraint_models",
                    value=cmodel.type,
                )
            name = cmodel.name or f"loop_{index}"
            frames = []
            for side, joint, placement in (
                (1, cmodel.joint1_id, cmodel.joint1_placement),
                (2, cmodel.joint2_id, cmodel.joint2_placement),
            ):
                frames.append(
                    self.model.addFrame(
                        pin.Frame(f"__cfb_loop_{index}_{side}", joint, placement, pin.FrameType.OP_FRAME)
                    )
                )
            self._loops.append((kind, frames[0], frames[1], name))
        self._spring_frames = []
        for spring in self.springs:
            ids = []
            for frame in (spring.frame_a, spring.frame_b):
                if not self.model.existFrame(frame):
                    raise ConfigError(
                        f"spring '{spring.name}': no frame named '{frame}' in the model", key="springs", value=frame
                    )
                ids.append(self.model.getFrameId(frame))
            self._spring_frames.append(tuple(ids))
        self.data = self.model.createData()
        self._selections = {}
        self._lower = np.tril_indices(self.model.nv, -1)
        self._rows = self._active_rows()
        self.n_loop_rows = int(sum(len(r) for r in self._rows))

    # ------------------------------------------------------------------ kinematics of the loops
    @property
    def loop_names(self) -> tuple[str, ...]:
        """Names of the loop closures, in order."""
        return tuple(loop[3] for loop in self._loops)

    @property
    def active_rows(self) -> tuple[np.ndarray, ...]:
        """Per loop, the residual rows kept (0-2: x, y, z gap; 3-5: weld rotation), world axes."""
        return tuple(self._rows)

    def _active_rows(self):
        """Per loop, the residual rows whose Jacobian is not structurally zero (checked at two generic q)."""
        rng = np.random.default_rng(12345)
        neutral = pin.neutral(self.model)
        sizes = [3 if kind == "point" else 6 for kind, *_ in self._loops]
        peak = np.zeros(sum(sizes))
        self._active = np.arange(sum(sizes))
        for q in (neutral, pin.integrate(self.model, neutral, rng.uniform(-0.5, 0.5, self.model.nv))):
            self._update_kinematics(q)
            peak = np.maximum(peak, np.max(np.abs(self._loop_jacobian()), axis=1, initial=0.0))
        self._active = np.flatnonzero(peak > STRUCTURAL_ZERO)
        offsets = np.cumsum([0] + sizes)
        return [
            self._active[(self._active >= lo) & (self._active < hi)] - lo for lo, hi in zip(offsets[:-1], offsets[1:])
        ]

    def _update_kinematics(self, q):
        pin.computeJointJacobians(self.model, self.data, q)  # forward kinematics + joint Jacobians
        pin.updateFramePlacements(self.model, self.data)

    def _loop_jacobian(self) -> np.ndarray:
        """Active rows of the loop Jacobian (kinematics current), (n_loop_rows, nv)."""
        model, data = self.model, self.data
        blocks = []
        for kind, f1, f2, _ in self._loops:
            J = pin.getFrameJacobian(model, data, f1, _LWA) - pin.getFrameJacobian(model, data, f2, _LWA)
            blocks.append(J[:3] if kind == "point" else J)
        return np.concatenate(blocks)[self._active] if blocks else np.zeros((0, model.nv))

    def _loop_residual(self, all_rows: bool = False) -> np.ndarray:
        """Loop residuals (kinematics current): point gaps p1 - p2 (m) and weld rotations log3(R1 R2^T) (rad)."""
        blocks = []
        for kind, f1, f2, _ in self._loops:
            M1, M2 = self.data.oMf[f1], self.data.oMf[f2]
            gap = M1.translation - M2.translation
            blocks.append(gap if kind == "point" else np.concatenate([gap, pin.log3(M1.rotation @ M2.rotation.T)]))
        if not blocks:
            return np.zeros(0)
        stacked = np.concatenate(blocks)
        return stacked if all_rows else stacked[self._active]

    def _loop_drift(self) -> np.ndarray:
        """J-dot v of the active rows (needs kinematics with v and zero acceleration)."""
        model, data = self.model, self.data
        blocks = []
        for kind, f1, f2, _ in self._loops:
            a1 = pin.getFrameClassicalAcceleration(model, data, f1, _LWA)
            a2 = pin.getFrameClassicalAcceleration(model, data, f2, _LWA)
            linear = a1.linear - a2.linear
            blocks.append(linear if kind == "point" else np.concatenate([linear, a1.angular - a2.angular]))
        return np.concatenate(blocks)[self._active] if blocks else np.zeros(0)

    def loop_jacobian(self, q) -> np.ndarray:
        """Jacobian of the active loop-closure rows at ``q`` (n_loop_rows, nv)."""
        self._update_kinematics(q)
        return self._loop_jacobian()

    def loop_residual(self, q) -> np.ndarray:
        """Active loop-closure residual rows at ``q`` (m for point rows, rad for weld rotation rows)."""
        self._update_kinematics(q)
        return self._loop_residual()

    def loop_gaps(self, q) -> tuple[float, float]:
        """(largest point gap of any loop in m, largest weld rotation residual in rad), all rows (not only active)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        residual = self._loop_residual(all_rows=True)
        gap, angle, start = 0.0, 0.0, 0
        for kind, *_ in self._loops:
            gap = max(gap, float(np.linalg.norm(residual[start : start + 3])))
            if kind == "weld":
                angle = max(angle, float(np.linalg.norm(residual[start + 3 : start + 6])))
            start += 3 if kind == "point" else 6
        return gap, angle

    # ------------------------------------------------------------------ springs and energy
    def spring_lengths(self, q) -> np.ndarray:
        """Current length of each spring, m."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return np.array(
            [
                np.linalg.norm(self.data.oMf[b].translation - self.data.oMf[a].translation)
                for a, b in self._spring_frames
            ]
        )

    def _spring_generalized_force(self):
        """Sum over springs of J_a^T f_a + J_b^T f_b (kinematics already updated), N m."""
        force = np.zeros(self.model.nv)
        for spring, (a, b) in zip(self.springs, self._spring_frames):
            pa, pb = self.data.oMf[a].translation, self.data.oMf[b].translation
            delta = pb - pa
            length = math.sqrt(float(delta @ delta))
            if length == 0 or spring.stiffness == 0:
                continue
            tension = spring.stiffness * (length - spring.rest_length)
            f_b = (-tension / length) * delta  # force on b, towards a when stretched; -f_b acts on a
            Jab = (
                pin.getFrameJacobian(self.model, self.data, b, _LWA)[:3]
                - pin.getFrameJacobian(self.model, self.data, a, _LWA)[:3]
            )
            force += f_b @ Jab
        return force

    def spring_generalized_force(self, q) -> np.ndarray:
        """Generalized force of all springs at ``q`` (nv,), N m (revolute) or N (prismatic)."""
        self._update_kinematics(q)
        return self._spring_generalized_force()

    def spring_energy(self, q) -> float:
        """Elastic energy of all springs, J."""
        lengths = self.spring_lengths(q)
        return float(sum(0.5 * s.stiffness * (l - s.rest_length) ** 2 for s, l in zip(self.springs, lengths)))

    def kinetic_energy(self, q, v) -> float:
        """Kinetic energy 1/2 v^T M v, J."""
        return float(pin.computeKineticEnergy(self.model, self.data, q, v))

    def gravity_energy(self, q) -> float:
        """Gravitational potential energy, J (zero with the default zero gravity)."""
        return float(pin.computePotentialEnergy(self.model, self.data, q))

    def total_energy(self, q, v) -> float:
        """Kinetic + spring + gravitational energy, J."""
        return self.kinetic_energy(q, v) + self.spring_energy(q) + self.gravity_energy(q)

    # ------------------------------------------------------------------ prescribed joints
    def velocity_index(self, joint: str) -> int:
        """Index in v of a one-dof joint."""
        if not self.model.existJointName(joint):
            raise ConfigError(
                f"no joint named '{joint}' in the model; joints: {', '.join(self.model.names[1:])}",
                key="joint",
                value=joint,
            )
        jid = self.model.getJointId(joint)
        if self.model.nvs[jid] != 1:
            raise ConfigError(
                f"joint '{joint}' has {self.model.nvs[jid]} velocity coordinates; only one-dof joints "
                f"can be prescribed or loaded",
                key="joint",
                value=joint,
            )
        return int(self.model.idx_vs[jid])

    def config_index(self, joint: str) -> int:
        """Index in q of a one-dof joint."""
        self.velocity_index(joint)
        return int(self.model.idx_qs[self.model.getJointId(joint)])

    def _selection(self, joints: Sequence[str]) -> np.ndarray:
        key = tuple(joints)
        if key not in self._selections:
            S = np.zeros((len(key), self.model.nv))
            for row, joint in enumerate(key):
                S[row, self.velocity_index(joint)] = 1.0
            self._selections[key] = S
        return self._selections[key]

    # ------------------------------------------------------------------ dynamics
    def accelerations(
        self, q, v, prescribed_accelerations=None, prescribed_joints: Sequence[str] = (), applied=None
    ) -> Accelerations:
        """Constrained accelerations at (q, v).

        Args:
            q: Configuration (nq,).
            v: Velocity (nv,); it should satisfy the velocity constraints.
            prescribed_accelerations: Accelerations of ``prescribed_joints``, rad/s^2.
            prescribed_joints: Names of joints whose motion is imposed.
            applied: Extra generalized force (nv,), N m (e.g. a load torque on the output).
        """
        model, data = self.model, self.data
        nv = model.nv
        # One pass: M (upper triangle), h = C v + g, joint Jacobians, and the body accelerations at a = 0
        # (what the classical accelerations of the loop frames need for J-dot v).
        pin.computeAllTerms(model, data, q, v)
        pin.updateFramePlacements(model, data)
        tau = self._spring_generalized_force() - self.damping * v
        if applied is not None:
            tau = tau + applied
        S = self._selection(prescribed_joints)
        J = self._loop_jacobian()
        n_loop, m = J.shape[0], J.shape[0] + S.shape[0]
        kkt = np.zeros((nv + m, nv + m))
        kkt[:nv, :nv] = data.M
        kkt[self._lower] = kkt[:nv, :nv].T[self._lower]  # mirror the upper triangle of M
        kkt[nv : nv + n_loop, :nv] = J
        kkt[nv + n_loop :, :nv] = S
        kkt[:nv, nv:] = kkt[nv:, :nv].T
        rhs = np.empty(nv + m)
        rhs[:nv] = tau - data.nle
        rhs[nv : nv + n_loop] = -self._loop_drift()
        rhs[nv + n_loop :] = 0.0 if prescribed_accelerations is None else prescribed_accelerations
        solution = np.linalg.solve(kkt, rhs)
        lam = -solution[nv:]
        return Accelerations(
            a=solution[:nv], constraint_force=lam[:n_loop] @ J, prescribed_force=lam[n_loop:], multipliers=lam[:n_loop]
        )

    # ------------------------------------------------------------------ projection / closure
    def project_configuration(
        self,
        q,
        fixed: Mapping[str, float] | None = None,
        extra: Sequence[Callable] = (),
        tolerance: float = 1e-13,
        max_iterations: int = 30,
    ) -> np.ndarray:
        """Nearest configuration (Gauss-Newton, minimum-norm steps) with closed loops and fixed joints.

        On return the system's kinematics (placements, Jacobians) are those of the returned configuration.

        Args:
            q: Starting configuration (nq,).
            fixed: Joint name -> value (rad or m) to impose exactly.
            extra: More constraints, each a callable ``f(system) -> (residual (k,), jacobian (k, nv))``
                evaluated after this system's kinematics were updated at the current iterate.
            tolerance: Stop when every residual is below this (m / rad).
            max_iterations: Iteration cap.

        Raises:
            ConfigError: No convergence (the loops cannot close there).
        """
        fixed = dict(fixed or {})
        joints = tuple(fixed)
        targets = np.array([fixed[j] for j in joints], dtype=float)
        S = self._selection(joints)
        qi = np.array([self.config_index(j) for j in joints], dtype=int)
        q = np.array(q, dtype=float)
        q[qi] = targets
        residual_norm = np.inf
        for _ in range(max_iterations):
            self._update_kinematics(q)
            r = [self._loop_residual(), q[qi] - targets]
            J = [self._loop_jacobian(), S]
            for f in extra:
                re, je = f(self)
                r.append(np.atleast_1d(re))
                J.append(np.atleast_2d(je))
            r = np.concatenate(r)
            residual_norm = float(np.max(np.abs(r), initial=0.0))
            if residual_norm < tolerance:
                return q
            J = np.vstack(J)
            q = pin.integrate(self.model, q, -_minimum_norm_solve(J, r))
        raise ConfigError(
            f"closure projection did not converge in {max_iterations} iterations (residual "
            f"{residual_norm:.3g}); the loops cannot close at this configuration",
            key="max_iterations",
            value=max_iterations,
        )

    def project_velocity(
        self,
        q,
        v,
        prescribed_velocities=None,
        prescribed_joints: Sequence[str] = (),
        *,
        kinematics_current: bool = False,
    ) -> np.ndarray:
        """Minimum-norm change of v that satisfies J v = 0 and S v = prescribed velocities.

        Args:
            kinematics_current: The system's kinematics are already those of ``q`` (skip the update).
        """
        if not kinematics_current:
            self._update_kinematics(q)
        J = self._loop_jacobian()
        S = self._selection(prescribed_joints)
        A = np.vstack([J, S])
        target = np.zeros(A.shape[0])
        if prescribed_velocities is not None:
            target[J.shape[0] :] = prescribed_velocities
        return v - _minimum_norm_solve(A, A @ v - target)

    def null_space(self, q, prescribed_joints: Sequence[str] = ()) -> np.ndarray:
        """Orthonormal basis (nv, k) of the velocities allowed by the loops and fixed prescribed joints."""
        A = np.vstack([self.loop_jacobian(q), self._selection(prescribed_joints)])
        return _null_space(A, self.model.nv)

    # ------------------------------------------------------------------ statics
    def holding_force(self, q, direction, held: Sequence[str] = ()) -> StaticsResult:
        """Generalized force on a held coordinate s that keeps the springs in equilibrium at ``q``.

        Solves dU/dq = J^T lam + tau ds/dq in least squares (Lagrange-multiplier statics), where
        dU/dq = -(generalized spring force) from the spring forces on their frames and ds/dq is
        ``direction``. Also returns the null-space route tau = N^T dU / N^T ds.

        Args:
            q: A closed configuration (nq,).
            direction: ds/dq, the gradient of the held coordinate (nv,).
            held: Joints also held fixed (their selection rows join J; their multipliers are the torques
                that hold them, at the end of ``multipliers``).
        """
        self._update_kinematics(q)
        gradient = -self._spring_generalized_force()
        J = np.vstack([self._loop_jacobian(), self._selection(held)])
        direction = np.asarray(direction, dtype=float).reshape(-1)
        A = np.column_stack([J.T, direction])
        solution = np.linalg.lstsq(A, gradient, rcond=None)[0]
        residual = float(np.linalg.norm(A @ solution - gradient))
        N = _null_space(J, self.model.nv)
        if N.shape[1] == 1 and abs(float(N[:, 0] @ direction)) > 0:
            null_force = float(N[:, 0] @ gradient) / float(N[:, 0] @ direction)
        else:
            null_force = math.nan
        return StaticsResult(
            holding_force=float(solution[-1]), multipliers=solution[:-1], residual=residual, null_space_force=null_force
        )


def _minimum_norm_solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x = A^T (A A^T)^-1 b, the minimum-norm solution of A x = b for A of full row rank (else least squares)."""
    if A.shape[0] == 0:
        return np.zeros(A.shape[1])
    try:
        return A.T @ np.linalg.solve(A @ A.T, b)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(A, b, rcond=None)[0]


def _null_space(A: np.ndarray, n: int) -> np.ndarray:
    if A.shape[0] == 0:
        return np.eye(n)
    _, s, vt = np.linalg.svd(A)
    rank = int(np.sum(s > 1e-10 * max(1.0, float(s[0]))))
    return vt[rank:].T


def _evaluate_prescribed(prescribed, t):
    if not prescribed:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    values = [np.asarray(h.evaluate(t), dtype=float).reshape(3) for h in prescribed.values()]
    stacked = np.array(values)
    return stacked[:, 0], stacked[:, 1], stacked[:, 2]


def simulate(
    system: ConstrainedSystem,
    q0,
    v0,
    duration: float,
    *,
    prescribed: Mapping | None = None,
    applied: Mapping | None = None,
    settings: SimulationSettings | None = None,
) -> SimulationResult:
    """Integrate the constrained dynamics with fixed-step RK4 and projection after each step.

    Args:
        system: The constrained system.
        q0: Initial configuration (nq,); projected onto the constraints at t = 0.
        v0: Initial velocity (nv,); projected likewise.
        duration: Simulated time, s (> 0).
        prescribed: Joint name -> history (an object with ``evaluate(t) -> (value, rate, acceleration)``),
            imposed exactly (rheonomic constraints).
        applied: Joint name -> history of an applied generalized force on that joint (N m; only the value
            is used).
        settings: Step, recording interval and projection tolerance.

    Returns:
        The recorded trajectory (every ``settings.record_every`` steps, first and last state included).
    """
    settings = SimulationSettings() if settings is None else settings
    if (
        isinstance(duration, bool)
        or not isinstance(duration, (int, float))
        or not math.isfinite(duration)
        or duration <= 0
    ):
        raise ConfigError(f"duration must be a finite number > 0 s, got {duration!r}", key="duration", value=duration)
    prescribed = dict(prescribed or {})
    applied = dict(applied or {})
    joints = tuple(prescribed)
    applied_index = {name: system.velocity_index(name) for name in applied}
    model = system.model
    nv = model.nv
    h = settings.time_step
    steps = max(1, int(math.ceil(duration / h - 1e-9)))
    every = settings.record_every

    cache: dict = {}

    def inputs(t):
        """(prescribed positions, velocities, accelerations, applied force) at t, evaluated once per time."""
        if t not in cache:
            if len(cache) > 3:
                cache.clear()
            tau = None
            if applied:
                tau = np.zeros(nv)
                for name, history in applied.items():
                    tau[applied_index[name]] += float(np.asarray(history.evaluate(t)[0]))
            cache[t] = _evaluate_prescribed(prescribed, t) + (tau,)
        return cache[t]

    def derivative(t, q, v):
        _, _, acc, tau = inputs(t)
        return system.accelerations(q, v, acc, joints, tau)

    def project(t, q, v):
        pos, vel, _, _ = inputs(t)
        q = system.project_configuration(
            q,
            dict(zip(joints, pos)),
            tolerance=settings.position_tolerance,
            max_iterations=settings.max_projection_iterations,
        )
        return q, system.project_velocity(q, v, vel, joints, kinematics_current=True)

    records = {k: [] for k in ("time", "q", "v", "gap", "angle", "cforce", "pforce")}

    def record(t, q, v, acc: Accelerations):
        gap, angle = system.loop_gaps(q)
        records["time"].append(t)
        records["q"].append(q.copy())
        records["v"].append(v.copy())
        records["gap"].append(gap)
        records["angle"].append(angle)
        records["cforce"].append(acc.constraint_force.copy())
        records["pforce"].append(acc.prescribed_force.copy())

    start = _time.perf_counter()
    q, v = project(0.0, np.asarray(q0, dtype=float), np.asarray(v0, dtype=float))
    t = 0.0
    k1 = derivative(t, q, v)
    record(t, q, v, k1)
    for step in range(1, steps + 1):
        # Classical RK4 on (q, v); stage configurations via pin.integrate (exact for revolute/prismatic).
        t_half, t_next = t + 0.5 * h, step * h
        a1 = k1.a
        q2 = pin.integrate(model, q, 0.5 * h * v)
        v2 = v + 0.5 * h * a1
        a2 = derivative(t_half, q2, v2).a
        q3 = pin.integrate(model, q, 0.5 * h * v2)
        v3 = v + 0.5 * h * a2
        a3 = derivative(t_half, q3, v3).a
        q4 = pin.integrate(model, q, h * v3)
        v4 = v + h * a3
        a4 = derivative(t_next, q4, v4).a
        q = pin.integrate(model, q, h / 6.0 * (v + 2 * v2 + 2 * v3 + v4))
        v = v + h / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
        t = t_next
        q, v = project(t, q, v)
        k1 = derivative(t, q, v)
        if step % every == 0 or step == steps:
            record(t, q, v, k1)
    wall = _time.perf_counter() - start
    return SimulationResult(
        time=np.array(records["time"]),
        q=np.array(records["q"]),
        v=np.array(records["v"]),
        loop_gap=np.array(records["gap"]),
        loop_angle_gap=np.array(records["angle"]),
        constraint_force=np.array(records["cforce"]),
        prescribed_force=np.array(records["pforce"]).reshape(len(records["time"]), len(joints)),
        prescribed_joints=joints,
        time_step=h,
        steps=steps,
        wall_time=wall,
    )
