"""Pinocchio model of a URDF with ``<loop_joint>`` closures: reader, constrained kinematics and mass properties.

Reader. :func:`load_model` builds the Pinocchio tree with Pinocchio's own URDF parser (which ignores
``<loop_joint>`` and ``<spring>``), then reads those elements itself:

* ``<loop_joint name type><axis xyz/><link1 link xyz rpy/><link2 link xyz rpy/></loop_joint>`` becomes a
  :class:`pinocchio.RigidConstraintModel` between the two frames (link frame times the xyz/rpy offset),
  reference frame ``LOCAL_WORLD_ALIGNED``. Types ``revolute``, ``continuous`` and ``spherical`` become
  ``CONTACT_3D`` (the two points coincide; for the planar mechanisms here, whose joint axes are all
  parallel to the loop axis, this is exactly the revolute closure) and ``fixed`` becomes ``CONTACT_6D``
  (weld). The constraint's ``name`` is the loop joint's name.
* ``<spring name type="linear" link1 link2 stiffness rest_length/>`` (N/m, m) becomes a :class:`Spring`
  between the frames of the two links.

Every point loop must close a four-bar: the tree path between its two links holds exactly three revolute
joints with axes parallel to the loop axis, two on one side (input joint at the ground, then the coupler
joint) and one on the other (the rocker joint). These become :class:`FourBar` records; the four-bar's flexion
(coupler rotation relative to the ground link) is the sum of its input and coupler joint coordinates.

Names in the files of :mod:`cfb_pin.description.urdf` (prefix ``""`` for the branch, ``branch_1_`` / ``branch_2_``
in the actuator): joints ``{p}hinge_O``, ``{p}hinge_P``, ``{p}hinge_E``; loop joint ``{p}hinge_Q``; frames (links)
``{p}ground``, ``{p}l2``, ``{p}l1``, ``{p}l3``, ``{p}spring_E``, ``{p}spring_P`` (P is carried by l2); actuator joints
``carrier_1``, ``carrier_2``, ``output``, ``{p}oldham_x``, ``{p}oldham_y``, weld loops ``{p}oldham_weld``.

Pinocchio puts the root link's inertia on the universe joint, which ``computeTotalMass``, ``centerOfMass`` and
``ccrba`` skip; :func:`mass_properties` adds it back, so the branch's ground link (l4 bar) counts.

Everything here is SI (m, kg, rad).
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import CfbPinError, UrdfError

__all__ = [
    "POINT_LOOP_TYPES",
    "WELD_LOOP_TYPES",
    "LoopJoint",
    "FourBar",
    "Spring",
    "LoopModel",
    "ClosureError",
    "ClosureSolution",
    "MassProperties",
    "load_model",
    "constraint_residual",
    "constraint_jacobian",
    "null_space",
    "degrees_of_freedom",
    "solve_closure",
    "solve_branch",
    "sweep_branch",
    "flexion",
    "frame_position",
    "mass_properties",
]

#: Loop-joint types read as a point-coincidence (CONTACT_3D) closure.
POINT_LOOP_TYPES = ("revolute", "continuous", "spherical")
#: Loop-joint types read as a weld (CONTACT_6D) closure.
WELD_LOOP_TYPES = ("fixed",)
_REVOLUTE_SHORTNAMES = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")
_AXIS_TOLERANCE = 1e-9


@dataclass(frozen=True)
class LoopJoint:
    """One ``<loop_joint>`` as read.

    Attributes:
        name: Its name (also the constraint model's name).
        type: Loop type as written (``revolute``, ``continuous``, ``spherical`` or ``fixed``).
        link1, link2: Link names.
        joint1, joint2: Pinocchio joint indices carrying the two frames.
        placement1, placement2: Frame placements relative to those joints (pin.SE3).
        axis: Loop axis in the link1 frame (unit 3-vector; z when not given).
    """

    name: str
    type: str
    link1: str
    link2: str
    joint1: int
    joint2: int
    placement1: pin.SE3
    placement2: pin.SE3
    axis: np.ndarray


@dataclass(frozen=True)
class FourBar:
    """A four-bar closed by a point loop joint.

    Attributes:
        loop: Name of the loop joint that closes it.
        input_joint: Joint hinging the input link (l2) to the ground link.
        coupler_joint: Joint hinging the coupler (l1) to the input link.
        rocker_joint: Joint hinging the rocker (l3) to the ground link.
        ground_link, input_link, coupler_link, rocker_link: URDF link names.
    """

    loop: str
    input_joint: str
    coupler_joint: str
    rocker_joint: str
    ground_link: str
    input_link: str
    coupler_link: str
    rocker_link: str


@dataclass(frozen=True)
class Spring:
    """A linear spring between two frames.

    Attributes:
        name: Its name.
        frame1, frame2: Pinocchio frame names (the two link names).
        stiffness: N/m.
        rest_length: m.
    """

    name: str
    frame1: str
    frame2: str
    stiffness: float
    rest_length: float


@dataclass(frozen=True)
class LoopModel:
    """A Pinocchio tree plus its loop-closure constraints.

    Attributes:
        model: The kinematic tree (pin.Model).
        constraint_models: One pin.RigidConstraintModel per loop joint, in file order.
        loop_joints: What was read from each ``<loop_joint>``, same order.
        four_bars: The four-bars closed by point loops, in file order.
        springs: The ``<spring>`` elements.
        name: The ``<robot name>``.
    """

    model: pin.Model
    constraint_models: tuple
    loop_joints: tuple
    four_bars: tuple
    springs: tuple
    name: str

    @property
    def loop_names(self) -> tuple[str, ...]:
        """Names of the loop joints, in constraint order."""
        return tuple(loop.name for loop in self.loop_joints)

    def constraint_vector(self) -> pin.StdVec_RigidConstraintModel:
        """A fresh ``pin.StdVec_RigidConstraintModel`` of copies of the constraints (for constraintDynamics)."""
        vector = pin.StdVec_RigidConstraintModel()
        for cmodel in self.constraint_models:
            vector.append(pin.RigidConstraintModel(cmodel))
        return vector

    def joint_id(self, name: str) -> int:
        """Pinocchio index of a joint, with a clear error for unknown names."""
        if not self.model.existJointName(name):
            raise UrdfError(
                f"No joint '{name}' in model '{self.name}'; joints: {', '.join(self.model.names[1:])}",
                element=f"joint {name}",
            )
        return self.model.getJointId(name)

    def q_index(self, name: str) -> int:
        """Index of a one-coordinate joint in q (and in v)."""
        joint = self.model.joints[self.joint_id(name)]
        if joint.nq != 1 or joint.nv != 1:
            raise UrdfError(
                f"Joint '{name}' has {joint.nq} coordinates; only 1-DoF joints can be fixed by name",
                element=f"joint {name}",
            )
        return joint.idx_q

    def frame_id(self, name: str) -> int:
        """Pinocchio index of a frame, with a clear error for unknown names."""
        if not self.model.existFrame(name):
            raise UrdfError(f"No frame '{name}' in model '{self.name}'", element=f"frame {name}")
        return self.model.getFrameId(name)

    def four_bar(self, loop: str | int = 0) -> FourBar:
        """A four-bar by index or by the name of its loop joint."""
        if isinstance(loop, int):
            return self.four_bars[loop]
        for bar in self.four_bars:
            if bar.loop == loop:
                return bar
        raise UrdfError(
            f"No four-bar closed by loop '{loop}'; four-bars: {[b.loop for b in self.four_bars]}",
            element=f"loop_joint {loop}",
        )


class ClosureError(CfbPinError, RuntimeError):
    """Newton's method did not close the loops (far seed, dead point or unreachable fixed coordinates)."""


# ------------------------------------------------------------------------------------------------- reader


def _read_source(source) -> tuple[str, str]:
    """(xml text, label for messages) from URDF text or a path."""
    if isinstance(source, (str, os.PathLike)) and not (isinstance(source, str) and source.lstrip().startswith("<")):
        path = Path(source)
        if not path.is_file():
            raise UrdfError(f"URDF file '{path}' does not exist", element="file")
        try:
            return path.read_text(encoding="utf-8"), str(path)
        except (OSError, UnicodeDecodeError) as exc:
            raise UrdfError(f"Cannot read URDF file '{path}': {exc}", element="file") from exc
    if isinstance(source, str):
        return source, "<urdf text>"
    raise UrdfError(f"load_model takes URDF text or a path, got {type(source).__name__}", element="source")


def _floats(text: str | None, count: int, what: str) -> np.ndarray:
    if text is None:
        return np.zeros(count)
    try:
        values = np.array([float(v) for v in text.split()])
    except ValueError as exc:
        raise UrdfError(f"{what} must be {count} numbers, got '{text}'", element=what) from exc
    if values.shape != (count,) or not np.all(np.isfinite(values)):
        raise UrdfError(f"{what} must be {count} finite numbers, got '{text}'", element=what)
    return values


def _number(element, attribute: str, what: str, minimum: float | None = None) -> float:
    text = element.get(attribute)
    if text is None:
        raise UrdfError(f"{what} has no '{attribute}' attribute", element=what)
    try:
        value = float(text)
    except ValueError as exc:
        raise UrdfError(f"{what}: '{attribute}' must be a number, got '{text}'", element=what) from exc
    if not math.isfinite(value) or (minimum is not None and value < minimum):
        raise UrdfError(f"{what}: '{attribute}' must be a finite number >= {minimum}, got '{text}'", element=what)
    return value


def _check_inertials(robot) -> set[str]:
    """Names of links with a complete ``<inertial>``; raise for incomplete ones."""
    with_inertia = set()
    for link in robot.findall("link"):
        name = link.get("name")
        inertial = link.find("inertial")
        if inertial is None:
            continue
        what = f"link {name} <inertial>"
        mass = inertial.find("mass")
        inertia = inertial.find("inertia")
        if mass is None or inertia is None:
            raise UrdfError(f"{what} needs both <mass> and <inertia> (missing inertia)", element=f"link {name}")
        _number(mass, "value", f"{what} <mass>", minimum=0.0)
        for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
            _number(inertia, key, f"{what} <inertia>")
        with_inertia.add(name)
    return with_inertia


def _link_frame(model: pin.Model, link: str, loop: str, which: str) -> pin.Frame:
    if not model.existFrame(link, pin.FrameType.BODY):
        links = sorted(f.name for f in model.frames if f.type == pin.FrameType.BODY)
        raise UrdfError(
            f"loop_joint '{loop}': {which} names unknown link '{link}'; links: {', '.join(links)}",
            element=f"loop_joint {loop}",
        )
    return model.frames[model.getFrameId(link, pin.FrameType.BODY)]


def _read_loop(element, model: pin.Model, index: int) -> LoopJoint:
    name = element.get("name")
    if not name:
        raise UrdfError(f"loop_joint #{index + 1} has no name", element=f"loop_joint #{index + 1}")
    kind = element.get("type")
    allowed = POINT_LOOP_TYPES + WELD_LOOP_TYPES
    if kind not in allowed:
        raise UrdfError(
            f"loop_joint '{name}' has unsupported type '{kind}'; supported: {', '.join(allowed)}",
            element=f"loop_joint {name}",
        )
    ends = []
    for which in ("link1", "link2"):
        end = element.find(which)
        if end is None or not end.get("link"):
            raise UrdfError(f"loop_joint '{name}' needs a <{which} link=...> element", element=f"loop_joint {name}")
        frame = _link_frame(model, end.get("link"), name, which)
        offset = pin.SE3(
            pin.rpy.rpyToMatrix(*_floats(end.get("rpy"), 3, f"loop_joint {name} {which} rpy")),
            _floats(end.get("xyz"), 3, f"loop_joint {name} {which} xyz"),
        )
        ends.append((end.get("link"), frame.parentJoint, frame.placement * offset))
    if ends[0][1] == ends[1][1]:
        raise UrdfError(
            f"loop_joint '{name}' joins links '{ends[0][0]}' and '{ends[1][0]}' of the same rigid body; "
            f"it closes no loop",
            element=f"loop_joint {name}",
        )
    axis_element = element.find("axis")
    axis = _floats(None if axis_element is None else axis_element.get("xyz"), 3, f"loop_joint {name} axis")
    if axis_element is None:
        axis = np.array([0.0, 0.0, 1.0])
    if np.linalg.norm(axis) < 1e-12:
        raise UrdfError(f"loop_joint '{name}' axis must be non-zero", element=f"loop_joint {name}")
    return LoopJoint(
        name=name,
        type=kind,
        link1=ends[0][0],
        link2=ends[1][0],
        joint1=ends[0][1],
        joint2=ends[1][1],
        placement1=ends[0][2],
        placement2=ends[1][2],
        axis=axis / np.linalg.norm(axis),
    )


def _world_axes(model: pin.Model) -> dict[int, np.ndarray]:
    """World rotation axis of every revolute joint at the neutral configuration."""
    data = model.createData()
    q = pin.neutral(model)
    pin.computeJointJacobians(model, data, q)
    axes = {}
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.shortname() in _REVOLUTE_SHORTNAMES:
            axes[j] = pin.getJointJacobian(model, data, j, pin.ReferenceFrame.WORLD)[3:, joint.idx_v].copy()
    return axes


def _four_bar(
    loop: LoopJoint, model: pin.Model, axes, joint_links: Mapping[str, tuple[str, str]], with_inertia: set[str]
) -> FourBar:
    """Check that a point loop closes a four-bar; identify its input, coupler and rocker joints."""
    supports = [list(model.supports[loop.joint1]), list(model.supports[loop.joint2])]
    common = set(supports[0]) & set(supports[1])
    sides = [[j for j in s if j not in common] for s in supports]
    names = [[model.names[j] for j in side] for side in sides]
    problem = None
    if sorted(len(s) for s in sides) != [1, 2]:
        problem = (
            f"its cycle has {len(sides[0])} + {len(sides[1])} joints ({names[0]} / {names[1]}); "
            f"a four-bar has 2 on the coupler side and 1 on the rocker side"
        )
    elif any(j not in axes for side in sides for j in side):
        problem = f"the joints {names[0] + names[1]} on its cycle are not all revolute"
    else:
        data = model.createData()
        pin.forwardKinematics(model, data, pin.neutral(model))
        loop_axis = (data.oMi[loop.joint1] * loop.placement1).rotation @ loop.axis
        if any(np.linalg.norm(np.cross(axes[j], loop_axis)) > _AXIS_TOLERANCE for side in sides for j in side):
            problem = "its joint axes are not parallel to the loop axis (not a planar four-bar)"
    if problem:
        raise UrdfError(
            f"loop_joint '{loop.name}' does not close a four-bar branch: {problem}", element=f"loop_joint {loop.name}"
        )
    coupler_side, rocker_side = (sides[0], sides[1]) if len(sides[0]) == 2 else (sides[1], sides[0])
    input_joint, coupler_joint, rocker_joint = (
        model.names[coupler_side[0]],
        model.names[coupler_side[1]],
        model.names[rocker_side[0]],
    )
    bar = FourBar(
        loop=loop.name,
        input_joint=input_joint,
        coupler_joint=coupler_joint,
        rocker_joint=rocker_joint,
        ground_link=joint_links[input_joint][0],
        input_link=joint_links[input_joint][1],
        coupler_link=joint_links[coupler_joint][1],
        rocker_link=joint_links[rocker_joint][1],
    )
    for link in (bar.ground_link, bar.input_link, bar.coupler_link, bar.rocker_link):
        if link not in with_inertia:
            raise UrdfError(
                f"link '{link}' of the four-bar closed by '{loop.name}' has no <inertial> (missing inertia)",
                element=f"link {link}",
            )
    return bar


def _read_spring(element, model: pin.Model) -> Spring:
    name = element.get("name") or "<unnamed>"
    what = f"spring {name}"
    if element.get("type", "linear") != "linear":
        raise UrdfError(f"{what} has unsupported type '{element.get('type')}'; supported: linear", element=what)
    frames = []
    for key in ("link1", "link2"):
        link = element.get(key)
        if not link or not model.existFrame(link, pin.FrameType.BODY):
            raise UrdfError(f"{what}: {key} names unknown link '{link}'", element=what)
        frames.append(link)
    return Spring(
        name=name,
        frame1=frames[0],
        frame2=frames[1],
        stiffness=_number(element, "stiffness", what, minimum=0.0),
        rest_length=_number(element, "rest_length", what, minimum=0.0),
    )


def load_model(source, *, require_four_bar: bool = True) -> LoopModel:
    """Read a URDF with loop joints into a Pinocchio model and its closure constraints.

    Args:
        source: URDF text (starting with ``<``) or a path to a URDF file.
        require_four_bar: Refuse files that close no four-bar (no point loop joint).

    Raises:
        UrdfError: Unreadable or malformed XML, a Pinocchio parse failure, a loop joint naming an unknown link,
            an unsupported loop type, a link with a missing/incomplete inertia, a moving body without mass,
            or a loop that is not a four-bar branch. The error's ``element`` names the culprit.
    """
    text, label = _read_source(source)
    try:
        robot = ET.fromstring(text.encode("utf-8"))
    except ET.ParseError as exc:
        raise UrdfError(f"{label} is not well-formed XML: {exc}", element="xml") from exc
    if robot.tag != "robot":
        raise UrdfError(f"{label}: the root element must be <robot>, got <{robot.tag}>", element=robot.tag)
    with_inertia = _check_inertials(robot)
    try:
        model = pin.buildModelFromXML(text)
    except (RuntimeError, ValueError) as exc:
        raise UrdfError(f"Pinocchio cannot parse {label}: {exc}", element="urdf") from exc
    joint_links = {
        j.get("name"): (j.find("parent").get("link"), j.find("child").get("link"))
        for j in robot.findall("joint")
        if j.find("parent") is not None and j.find("child") is not None
    }
    for j in range(1, model.njoints):
        if model.inertias[j].mass <= 0:
            child = joint_links.get(model.names[j], ("?", "?"))[1]
            raise UrdfError(
                f"joint '{model.names[j]}' moves link '{child}', which has no mass (missing inertia)",
                element=f"link {child}",
            )
    loops, seen = [], set()
    for index, element in enumerate(robot.findall("loop_joint")):
        loop = _read_loop(element, model, index)
        if loop.name in seen:
            raise UrdfError(f"duplicate loop_joint name '{loop.name}'", element=f"loop_joint {loop.name}")
        seen.add(loop.name)
        loops.append(loop)
    axes = _world_axes(model)
    four_bars = tuple(
        _four_bar(loop, model, axes, joint_links, with_inertia) for loop in loops if loop.type in POINT_LOOP_TYPES
    )
    if require_four_bar and not four_bars:
        raise UrdfError(f"{label} has no <loop_joint> closing a four-bar: not a four-bar branch", element="loop_joint")
    constraints = []
    for loop in loops:
        kind = pin.ContactType.CONTACT_3D if loop.type in POINT_LOOP_TYPES else pin.ContactType.CONTACT_6D
        cmodel = pin.RigidConstraintModel(
            kind,
            model,
            loop.joint1,
            loop.placement1,
            loop.joint2,
            loop.placement2,
            pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
        )
        cmodel.name = loop.name
        constraints.append(cmodel)
    springs = tuple(_read_spring(element, model) for element in robot.findall("spring"))
    return LoopModel(
        model=model,
        constraint_models=tuple(constraints),
        loop_joints=tuple(loops),
        four_bars=four_bars,
        springs=springs,
        name=robot.get("name", ""),
    )


# --------------------------------------------------------------------------------- constrained kinematics


def _constraint_datas(loop_model: LoopModel):
    return [c.createData() for c in loop_model.constraint_models]


def _residual_and_jacobian(loop_model: LoopModel, data: pin.Data, cdatas, q: np.ndarray, with_jacobian: bool):
    """Stacked loop residuals (m; rad for weld rotations) and, optionally, the stacked constraint Jacobian.

    Point loops: p1 - p2 in world axes (3 rows). Welds: p1 - p2 and log3(R1 R2^T) (6 rows). With the
    LOCAL_WORLD_ALIGNED reference frame, Pinocchio's constraint Jacobian is the derivative of these
    residuals: everywhere for point loops, and at closed configurations for welds (elsewhere it differs by
    terms of the order of the gap, which keeps Newton's convergence quadratic).
    """
    model = loop_model.model
    if with_jacobian:
        pin.computeJointJacobians(model, data, q)
    else:
        pin.forwardKinematics(model, data, q)
    residuals, jacobians = [], []
    for cmodel, cdata in zip(loop_model.constraint_models, cdatas):
        cmodel.calc(model, data, cdata)
        gap = cdata.oMc1.translation - cdata.oMc2.translation
        if cmodel.type == pin.ContactType.CONTACT_6D:
            gap = np.concatenate([gap, pin.log3(cdata.oMc1.rotation @ cdata.oMc2.rotation.T)])
        residuals.append(gap)
        if with_jacobian:
            jacobians.append(pin.getConstraintJacobian(model, data, cmodel, cdata).copy())
    residual = np.concatenate(residuals) if residuals else np.zeros(0)
    jacobian = np.vstack(jacobians) if jacobians else np.zeros((0, model.nv))
    return residual, jacobian


def constraint_residual(loop_model: LoopModel, q) -> np.ndarray:
    """Stacked closure residuals at q: 3 rows (m) per point loop, 6 rows (m, rad) per weld, in loop order."""
    q = _configuration(loop_model, q)
    return _residual_and_jacobian(loop_model, loop_model.model.createData(), _constraint_datas(loop_model), q, False)[0]


def constraint_jacobian(loop_model: LoopModel, q) -> np.ndarray:
    """Stacked Pinocchio constraint Jacobians (``getConstraintJacobian``) at q, shape (rows, nv)."""
    q = _configuration(loop_model, q)
    return _residual_and_jacobian(loop_model, loop_model.model.createData(), _constraint_datas(loop_model), q, True)[1]


def _rank_and_null_space(jacobian: np.ndarray, nv: int, tolerance: float):
    if jacobian.shape[0] == 0:
        return 0, np.eye(nv)
    _, singular, vt = np.linalg.svd(jacobian)
    scale = max(1.0, float(singular[0])) if singular.size else 1.0
    rank = int(np.sum(singular > tolerance * scale))
    return rank, vt[rank:].T.copy()


def null_space(loop_model: LoopModel, q, tolerance: float = 1e-9) -> np.ndarray:
    """Orthonormal basis (nv, nv - rank) of the velocities that keep the loops closed at q.

    Args:
        tolerance: Singular values below ``tolerance * max(1, largest)`` count as zero.
    """
    jacobian = constraint_jacobian(loop_model, q)
    return _rank_and_null_space(jacobian, loop_model.model.nv, tolerance)[1]


def degrees_of_freedom(loop_model: LoopModel, q, tolerance: float = 1e-9) -> int:
    """nv - rank(constraint Jacobian) at q: the mobility left after the closures."""
    jacobian = constraint_jacobian(loop_model, q)
    return loop_model.model.nv - _rank_and_null_space(jacobian, loop_model.model.nv, tolerance)[0]


@dataclass(frozen=True)
class ClosureSolution:
    """Result of :func:`solve_closure`.

    Attributes:
        q: Configuration, (nq,) rad / m.
        residual: Max |closure residual| at q, m (rad for weld rotations).
        fixed_residual: Max |error| of the fixed coordinates / flexions at q, rad or m.
        iterations: Newton iterations taken.
        converged: Both residuals <= the tolerance.
        history: Max of both residuals before each iteration and at the end (m, rad).
    """

    q: np.ndarray
    residual: float
    fixed_residual: float
    iterations: int
    converged: bool
    history: tuple


def _configuration(loop_model: LoopModel, q) -> np.ndarray:
    model = loop_model.model
    if q is None:
        return pin.neutral(model)
    q = np.asarray(q, dtype=float).ravel()
    if q.shape != (model.nq,) or not np.all(np.isfinite(q)):
        raise ValueError(f"q must be {model.nq} finite numbers for model '{loop_model.name}', got shape {q.shape}")
    return q.copy()


def _selection_rows(loop_model: LoopModel, fixed: Mapping[str, float] | None, flexions: Mapping | None):
    """Rows (nv,) and targets of the extra equations: fixed joint coordinates and four-bar flexions."""
    nv = loop_model.model.nv
    rows, targets = [], []
    for name, value in (fixed or {}).items():
        row = np.zeros(nv)
        loop_model.q_index(name)  # checks that the joint exists and has one coordinate
        row[loop_model.model.joints[loop_model.joint_id(name)].idx_v] = 1.0
        rows.append(row)
        targets.append(float(value))
    for loop, value in (flexions or {}).items():
        bar = loop_model.four_bar(loop)
        row = np.zeros(nv)
        for name in (bar.input_joint, bar.coupler_joint):
            row[loop_model.model.joints[loop_model.joint_id(name)].idx_v] = 1.0
        rows.append(row)
        targets.append(float(value))
    return (np.array(rows).reshape(-1, nv), np.array(targets))


def solve_closure(
    loop_model: LoopModel,
    q0=None,
    *,
    fixed: Mapping[str, float] | None = None,
    flexions: Mapping | None = None,
    tolerance: float = 1e-13,
    max_iterations: int = 50,
    raise_on_failure: bool = True,
) -> ClosureSolution:
    """Close the loops by Newton's method on the constraint residual, holding some coordinates fixed.

    Each iteration runs Pinocchio's forward kinematics, the constraint residuals and
    ``getConstraintJacobian``, stacks the rows of the fixed coordinates below the Jacobian, and takes the
    least-squares (minimum-norm) step, halved until the residual decreases.

    Args:
        loop_model: From :func:`load_model`.
        q0: Seed configuration (default: the neutral configuration, the installed pose of cfb_pin files).
        fixed: ``{joint name: value}`` of one-coordinate joints to hold (rad or m), e.g. the actuator's
            ``carrier_1``, ``carrier_2`` and ``output``.
        flexions: ``{loop name or four-bar index: flexion}`` of four-bars to hold, rad (coupler rotation
            relative to the ground link, the sum of the input and coupler joint coordinates).
        tolerance: Convergence threshold on the closure residual (m) and on the fixed coordinates.
        max_iterations: Newton iteration cap.
        raise_on_failure: Raise :class:`ClosureError` instead of returning an unconverged solution.
    """
    model = loop_model.model
    q = _configuration(loop_model, q0)
    rows, targets = _selection_rows(loop_model, fixed, flexions)
    data = model.createData()
    cdatas = _constraint_datas(loop_model)

    def evaluate(config, with_jacobian):
        loop_residual, jacobian = _residual_and_jacobian(loop_model, data, cdatas, config, with_jacobian)
        fixed_residual = rows @ config - targets if rows.size else np.zeros(0)
        return loop_residual, fixed_residual, jacobian

    def size(loop_residual, fixed_residual):
        return float(max(np.max(np.abs(loop_residual), initial=0.0), np.max(np.abs(fixed_residual), initial=0.0)))

    loop_residual, fixed_residual, jacobian = evaluate(q, True)
    history = [size(loop_residual, fixed_residual)]
    iterations = 0
    while size(loop_residual, fixed_residual) > tolerance and iterations < max_iterations:
        iterations += 1
        stacked = np.vstack([jacobian, rows])
        step = np.linalg.lstsq(stacked, -np.concatenate([loop_residual, fixed_residual]), rcond=None)[0]
        current = size(loop_residual, fixed_residual)
        scale = 1.0
        for _ in range(30):
            trial = pin.integrate(model, q, scale * step)
            trial_loop, trial_fixed, _ = evaluate(trial, False)
            if size(trial_loop, trial_fixed) < current or scale < 1e-6:
                break
            scale *= 0.5
        if size(trial_loop, trial_fixed) >= current:
            break  # no progress possible (machine precision reached, or a singular configuration)
        q = trial
        loop_residual, fixed_residual, jacobian = evaluate(q, True)
        history.append(size(loop_residual, fixed_residual))
    loop_size = float(np.max(np.abs(loop_residual), initial=0.0))
    fixed_size = float(np.max(np.abs(fixed_residual), initial=0.0))
    converged = loop_size <= tolerance and fixed_size <= tolerance
    if not converged and raise_on_failure:
        raise ClosureError(
            f"Newton did not close the loops of '{loop_model.name}' after {iterations} iterations: "
            f"closure residual {loop_size:.3e} m, fixed-coordinate error {fixed_size:.3e} "
            f"(tolerance {tolerance:g}); try a seed nearer the solution"
        )
    return ClosureSolution(
        q=q,
        residual=loop_size,
        fixed_residual=fixed_size,
        iterations=iterations,
        converged=converged,
        history=tuple(history),
    )


def flexion(loop_model: LoopModel, q, loop: str | int = 0) -> float:
    """Flexion of a four-bar at q: input joint + coupler joint coordinates, rad."""
    bar = loop_model.four_bar(loop)
    q = _configuration(loop_model, q)
    return float(q[loop_model.q_index(bar.input_joint)] + q[loop_model.q_index(bar.coupler_joint)])


def solve_branch(
    loop_model: LoopModel, flexion_angle: float, q0=None, loop: str | int = 0, **options
) -> ClosureSolution:
    """Close a four-bar at a given flexion (rad), seeded from ``q0`` (default neutral = installed pose)."""
    return solve_closure(loop_model, q0, flexions={loop: flexion_angle}, **options)


def sweep_branch(
    loop_model: LoopModel, flexion_angles: Sequence[float], q0=None, loop: str | int = 0, **options
) -> list[ClosureSolution]:
    """Solve a four-bar along a sequence of flexions (rad), each seeded by the previous solution."""
    solutions, seed = [], q0
    for angle in flexion_angles:
        solution = solve_branch(loop_model, angle, seed, loop, **options)
        solutions.append(solution)
        seed = solution.q
    return solutions


def frame_position(loop_model: LoopModel, q, frame: str) -> np.ndarray:
    """World position of a frame at q, m (3,)."""
    model = loop_model.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, _configuration(loop_model, q))
    return data.oMf[loop_model.frame_id(frame)].translation.copy()


# ------------------------------------------------------------------------------------------ mass properties


@dataclass(frozen=True)
class MassProperties:
    """Mass properties of the whole model at one configuration, SI.

    Attributes:
        mass: Total mass including the root link, kg.
        centre_of_mass: World position of the centre of mass, m (3,).
        equivalent_inertia: Moment of inertia about the axis through ``reference`` along ``axis``, kg m^2
            (I_eq of MODEL.md s. 6 for the default output axis z through the origin).
        centroidal_inertia: 6x6 spatial inertia about the centre of mass, world axes (from ``ccrba``, with
            the root link's inertia folded in), kg and kg m^2.
        centroidal_momentum_matrix: ``data.Ag`` from ``ccrba`` (6, nv): maps v to the centroidal momentum
            of the moving bodies.
    """

    mass: float
    centre_of_mass: np.ndarray
    equivalent_inertia: float
    centroidal_inertia: np.ndarray
    centroidal_momentum_matrix: np.ndarray


def mass_properties(loop_model: LoopModel, q, reference=(0.0, 0.0, 0.0), axis=(0.0, 0.0, 1.0)) -> MassProperties:
    """Mass, centre of mass, I_eq about an axis and centroidal inertia at q, computed by Pinocchio's ``ccrba``.

    Args:
        q: Configuration (normally closed by :func:`solve_closure`).
        reference: A point of the axis of I_eq, m (default the origin, the output axis / pivot O).
        axis: Direction of that axis (default z).
    """
    model = loop_model.model
    q = _configuration(loop_model, q)
    data = model.createData()
    pin.ccrba(model, data, q, np.zeros(model.nv))
    moving_mass = float(data.Ig.mass)  # ccrba leaves data.mass[0] unset
    root = model.inertias[0]
    if moving_mass > 0:
        total = pin.Inertia(moving_mass, data.com[0].copy(), data.Ig.inertia.copy()) + root
    else:
        total = pin.Inertia(root)
    centre = total.lever.copy()
    rotational = total.inertia.copy()
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    arm = np.cross(centre - np.asarray(reference, dtype=float), axis)
    equivalent = float(axis @ rotational @ axis + total.mass * arm @ arm)
    centroidal = pin.Inertia(total.mass, np.zeros(3), rotational).matrix()
    return MassProperties(
        mass=float(total.mass),
        centre_of_mass=centre,
        equivalent_inertia=equivalent,
        centroidal_inertia=centroidal,
        centroidal_momentum_matrix=data.Ag.copy(),
    )
