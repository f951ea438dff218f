"""URDF text, in SI units with ``<loop_joint>`` closures, of one CFB-CTE branch and of the antagonistic actuator.

Branch (file ``cfb_cte.urdf``, prefix ``""``; inside the actuator the prefix is ``branch_1_`` / ``branch_2_``).
The zero configuration is the installed pose (flexion 0); every branch frame has z out of the plane.

======================  =======================================================================
Links                   ``{p}ground`` (l4 bar O-E), ``{p}l2`` (l2 bar O-P *plus the gear*, frame at O, x to P),
                        ``{p}l1`` (coupler, frame at P, x to Q), ``{p}l3`` (frame at E, x to Q),
                        massless ``{p}spring_E`` (at E, on the ground link) and ``{p}spring_P``
                        (at P, on the l2 link's tip: the spring frame at P is carried by l2).
Joints                  ``{p}hinge_O`` (ground -> l2), ``{p}hinge_P`` (l2 -> l1), ``{p}hinge_E``
                        (ground -> l3), all revolute about z; fixed ``{p}spring_E_mount`` and
                        ``{p}spring_P_mount``.
Loop joint              ``{p}hinge_Q`` (type ``revolute``): link1 ``{p}l1`` at (l1, 0, 0), link2 ``{p}l3`` at
                        (l3, 0, 0); both frames coincide at installation.
Spring                  ``<spring name="{p}spring" link1="{p}spring_E" link2="{p}spring_P" stiffness (N/m)
                        rest_length (m)/>`` (a cfb_pin element that URDF parsers ignore).
======================  =======================================================================

The branch flexion is ``q[{p}hinge_O] + q[{p}hinge_P]`` (coupler rotation relative to the ground link).

Actuator (file ``vsa.urdf``): root ``base`` (massless housing); revolute ``output`` (base -> ``output``, a disc),
``carrier_1`` / ``carrier_2`` (base -> massless ``carrier_i``), all about the world z axis through the origin,
which is the pivot O of both branches. Branch i hangs from ``carrier_i`` by the fixed joint
``branch_i_mount`` at z = z_i (branch 1 at +``branch_plane_offset``, branch 2 at -``branch_plane_offset``);
branch 1 is mounted turned by pi about the x axis, i.e. mirrored about the x axis, so that its flexion
is d1 = u1 - q while branch 2's is d2 = q - u2. Each coupler is joined to the output by an Oldham
coupling: ``output`` -> prismatic ``branch_i_oldham_x`` -> ``branch_i_oldham_disc`` -> prismatic
``branch_i_oldham_y`` -> ``branch_i_oldham_hub``, closed by the weld loop joint ``branch_i_oldham_weld``
(type ``fixed``) between ``branch_i_l1`` and ``branch_i_oldham_hub`` (frames coincide at zero). The
prismatic joints slide along the coupler's x and y axes at installation. Tree coordinates: 13 (3 + 2 x 5);
after the closures 3 degrees of freedom remain (u1, u2, q).

Inertias follow MODEL.md section 6: every bar is a box (length l_i pin to pin, width b in the plane,
thickness t along z), the gear an annulus (r_o = alpha_o l4 / 2, r_h = rho_h l4 / 2, thickness t_g)
merged into the l2 link's inertial. Visual and collision geometry: boxes for bars, a cylinder for the gear.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from ..errors import ConfigError, DesignError
from ..model.design import PARAMETER_NAMES, PARAMETER_UNITS, Design
from ..model.geometry import installation
from ..model.geometry import pose as closed_form_pose
from ..model.mass_properties import Material, components, gear_radii
from ..units import g_to_kg, mm_to_m, n_per_mm_to_n_per_m

__all__ = [
    "BRANCH_FILE",
    "ACTUATOR_FILE",
    "ACTUATOR_BRANCH_PREFIXES",
    "ActuatorLayout",
    "BodyInertia",
    "InstalledBranch",
    "installed_branch",
    "ActuatorParts",
    "actuator_parts",
    "branch_urdf",
    "actuator_urdf",
    "write_urdfs",
    "COLOURS",
    "format_number",
]

BRANCH_FILE = "cfb_cte.urdf"
ACTUATOR_FILE = "vsa.urdf"
#: Prefixes of the two branches inside the actuator; branch 1 is the mirrored one.
ACTUATOR_BRANCH_PREFIXES = ("branch_1_", "branch_2_")
#: Revolute limits written to the files (rad); no cfb_pin algorithm enforces them.
BRANCH_JOINT_LIMIT = math.pi
ACTUATOR_JOINT_LIMIT = 2 * math.pi
#: Effort (N m or N) and velocity (rad/s or m/s) limits required by the URDF schema; not used.
NOMINAL_EFFORT = 100.0
NOMINAL_VELOCITY = 100.0

#: RGBA colours of the visual geometry, by component (shared with the MJCF export).
COLOURS = {
    "ground": "0.35 0.35 0.35 1",
    "l2": "0.85 0.33 0.10 1",
    "l1": "0.00 0.45 0.74 1",
    "l3": "0.47 0.67 0.19 1",
    "gear": "0.93 0.69 0.13 1",
    "output": "0.49 0.18 0.56 1",
    "oldham": "0.30 0.75 0.93 1",
}


def format_number(value: float) -> str:
    """Shortest text that reads back as exactly ``value`` (so files are reproducible and lossless)."""
    value = float(value)
    if not math.isfinite(value):
        raise DesignError(f"Non-finite number {value} in a URDF/MJCF quantity", value=value, allowed="finite number")
    return repr(0.0 if value == 0 else value)


def _angle(value: float) -> float:
    """An angle wrapped to [-pi, pi], rad."""
    return math.remainder(float(value), 2 * math.pi)


def _vec(values) -> str:
    return " ".join(format_number(v) for v in values)


@dataclass(frozen=True)
class BodyInertia:
    """Rigid-body inertia in a link frame, SI.

    Attributes:
        mass: kg.
        centre: Centre of mass in the link frame, m (3,).
        inertia: Diagonal (Ixx, Iyy, Izz) about the centre, link axes, kg m^2 (every part here is
            symmetric about the link axes, so the tensor is diagonal).
    """

    mass: float
    centre: tuple[float, float, float]
    inertia: tuple[float, float, float]


def _box(mass_g: float, length_mm: float, width_mm: float, thickness_mm: float, centre_mm) -> BodyInertia:
    """A box along x (length), y (width), z (thickness): I = m (a^2 + b^2) / 12 per axis."""
    m = g_to_kg(mass_g)
    lx, ly, lz = (mm_to_m(v) for v in (length_mm, width_mm, thickness_mm))
    return BodyInertia(
        m,
        tuple(mm_to_m(float(c)) for c in centre_mm),
        (m * (ly**2 + lz**2) / 12, m * (lx**2 + lz**2) / 12, m * (lx**2 + ly**2) / 12),
    )


def _annulus(mass_g: float, outer_mm: float, hole_mm: float, thickness_mm: float) -> BodyInertia:
    """An annulus coaxial with z at the origin.

    Izz = m (r_o^2 + r_h^2) / 2, Ixx = Iyy = m (3 (r_o^2 + r_h^2) + h^2) / 12.
    """
    m = g_to_kg(mass_g)
    ro, rh, h = (mm_to_m(v) for v in (outer_mm, hole_mm, thickness_mm))
    radial = ro**2 + rh**2
    transverse = m * (3 * radial + h**2) / 12
    return BodyInertia(m, (0.0, 0.0, 0.0), (transverse, transverse, m * radial / 2))


def _disc(mass_kg: float, radius_m: float, thickness_m: float, centre_m=(0.0, 0.0, 0.0)) -> BodyInertia:
    transverse = mass_kg * (3 * radius_m**2 + thickness_m**2) / 12
    return BodyInertia(mass_kg, tuple(centre_m), (transverse, transverse, mass_kg * radius_m**2 / 2))


def _combine(parts: list[BodyInertia]) -> BodyInertia:
    """Sum of inertias expressed in the same frame, about the combined centre (parallel-axis theorem)."""
    mass = sum(p.mass for p in parts)
    centre = sum(p.mass * np.array(p.centre) for p in parts) / mass
    inertia = np.zeros(3)
    for p in parts:
        d = np.array(p.centre) - centre
        inertia += np.array(p.inertia) + p.mass * np.array(
            [d[1] ** 2 + d[2] ** 2, d[0] ** 2 + d[2] ** 2, d[0] ** 2 + d[1] ** 2]
        )
    # Off-diagonal parallel-axis terms vanish: all centres lie on the link's x axis.
    return BodyInertia(mass, tuple(float(c) for c in centre), tuple(float(i) for i in inertia))


@dataclass(frozen=True)
class InstalledBranch:
    """The numbers a branch file needs, in design units (mm, rad, g, g mm^2) unless stated.

    Attributes:
        design: The design.
        theta0, phi0, psi0: Angles of OP, PQ and EQ at installation, rad.
        rest_length: Spring free length l0 + delta, mm (the ``<spring rest_length>``; l0 when delta = 0).
        installed_length: l0 = |P0 - E|, mm.
        inertias: SI inertia of each link in its own frame: ``ground`` (l4 bar), ``l2`` (l2 bar + gear),
            ``l1``, ``l3``.
        gear: (r_p, r_o, r_h), mm.
    """

    design: Design
    theta0: float
    phi0: float
    psi0: float
    rest_length: float
    inertias: dict = field(repr=False)
    gear: tuple[float, float, float]
    installed_length: float = math.nan


def installed_branch(
    design: Design, material: Material | None = None, *, free_length_offset: float = 0.0
) -> InstalledBranch:
    """Installation angles and link inertias of a design (MODEL.md sections 3 and 6).

    ``free_length_offset`` is delta = spring free length - installed length l0, mm (MODEL.md s. 14): an
    as-built part whose spring is preloaded at installation.

    Raises:
        DesignError: The installation does not exist (no crossed circle intersection) or the gear hole
            leaves no rim.
    """
    if not isinstance(design, Design):
        raise DesignError(f"expected a Design, got {type(design).__name__}", value=design, allowed="cfb_pin.Design")
    material = Material() if material is None else material
    x = ca.DM(design.to_array())
    inst = installation(x)
    if float(inst.discriminant) <= 0 or float(inst.crossing_margin) > 0:
        raise DesignError(
            "The design has no crossed installation (circle(P0, l1) and circle(E, l3) give no "
            "crossed assembly); no URDF can be written",
            parameter="theta0",
            value=design.theta0,
        )
    pitch, outer, hole = (float(v) for v in gear_radii(x))
    if hole >= outer:
        raise DesignError(
            f"Gear hole radius {hole:g} mm >= outer radius {outer:g} mm", parameter="rho_h", value=design.rho_h
        )
    Q0 = np.array(inst.Q0).ravel()
    phi0 = float(inst.phi0)
    psi0 = math.atan2(Q0[1], Q0[0] - design.l4)
    parts = {c.name: c for c in components(closed_form_pose(0.0, x, inst), x, material.density)}
    masses = {name: float(c.mass) for name, c in parts.items()}
    b, t = design.b, design.t
    inertias = {
        "ground": _box(masses["l4"], design.l4, b, t, (design.l4 / 2, 0, 0)),
        "l2": _combine(
            [
                _box(masses["l2"], design.l2, b, t, (design.l2 / 2, 0, 0)),
                _annulus(masses["gear"], outer, hole, design.t_g),
            ]
        ),
        "l1": _box(masses["l1"], design.l1, b, t, (design.l1 / 2, 0, 0)),
        "l3": _box(masses["l3"], design.l3, b, t, (design.l3 / 2, 0, 0)),
    }
    return InstalledBranch(
        design=design,
        theta0=design.theta0,
        phi0=phi0,
        psi0=psi0,
        rest_length=float(inst.spring_length) + _offset(free_length_offset),
        inertias=inertias,
        gear=(pitch, outer, hole),
        installed_length=float(inst.spring_length),
    )


def _offset(value) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float, np.integer, np.floating))
        or not math.isfinite(value)
    ):
        raise DesignError(
            f"free_length_offset must be a finite number of mm, got {value!r}",
            parameter="free_length_offset",
            value=value,
            allowed="finite number of mm",
        )
    return float(value)


@dataclass(frozen=True)
class ActuatorLayout:
    """Choices of the actuator file that the paper leaves open (MODEL.md s. 10); lengths mm, masses g.

    Attributes:
        branch_plane_offset: Branch i lies in the plane z = +offset (branch 1) or -offset (branch 2), mm.
        output_radius: Radius of the output disc, mm; ``None`` means the gear pitch radius l4 / 2.
        output_thickness: Thickness of the output disc, mm; ``None`` means the link thickness t.
        oldham_radius: Radius of each Oldham disc and hub, mm; ``None`` means b / 2.
        oldham_thickness: Their thickness, mm; ``None`` means t.
        output_damping: Viscous damping of the output joint, N m s/rad (written as ``<dynamics damping>``).
    Output disc and Oldham parts are of the branch material.
    """

    branch_plane_offset: float = 10.0
    output_radius: float | None = None
    output_thickness: float | None = None
    oldham_radius: float | None = None
    oldham_thickness: float | None = None
    output_damping: float = 5e-4

    def __post_init__(self):
        checks = {
            "branch_plane_offset": (False, True),
            "output_radius": (True, False),
            "output_thickness": (True, False),
            "oldham_radius": (True, False),
            "oldham_thickness": (True, False),
            "output_damping": (False, True),
        }
        for name, (optional, zero_allowed) in checks.items():
            value = getattr(self, name)
            if value is None and optional:
                continue
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
                or value < 0
                or (value == 0 and not zero_allowed)
            ):
                allowed = ">= 0" if zero_allowed else "> 0"
                allowed += " or None" if optional else ""
                raise ConfigError(
                    f"ActuatorLayout.{name} must be a finite number {allowed}, got {value!r}",
                    key=f"layout.{name}",
                    value=value,
                )

    def resolved(self, design: Design) -> dict[str, float]:
        """Layout lengths with the ``None`` defaults filled in from ``design``, mm."""
        return {
            "branch_plane_offset": float(self.branch_plane_offset),
            "output_radius": design.l4 / 2 if self.output_radius is None else float(self.output_radius),
            "output_thickness": design.t if self.output_thickness is None else float(self.output_thickness),
            "oldham_radius": design.b / 2 if self.oldham_radius is None else float(self.oldham_radius),
            "oldham_thickness": design.t if self.oldham_thickness is None else float(self.oldham_thickness),
        }


# ----------------------------------------------------------------------------------------------- XML helpers


def _sub(parent, tag, **attributes):
    return ET.SubElement(parent, tag, {k.rstrip("_"): v for k, v in attributes.items()})


def _origin(parent, xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)):
    return _sub(parent, "origin", xyz=_vec(xyz), rpy=_vec(rpy))


def _inertial(link, body: BodyInertia):
    inertial = _sub(link, "inertial")
    _origin(inertial, body.centre)
    _sub(inertial, "mass", value=format_number(body.mass))
    ixx, iyy, izz = body.inertia
    _sub(
        inertial,
        "inertia",
        ixx=format_number(ixx),
        ixy="0",
        ixz="0",
        iyy=format_number(iyy),
        iyz="0",
        izz=format_number(izz),
    )


def _shape(link, kind, geometry_tag, size_attributes, xyz, colour_name):
    for tag in ("visual", "collision"):
        element = _sub(link, tag, name=f"{link.get('name')}_{kind}")
        _origin(element, xyz)
        geometry = _sub(element, "geometry")
        _sub(geometry, geometry_tag, **size_attributes)
        if tag == "visual":
            _sub(element, "material", name=colour_name)


def _bar_link(robot, name, body: BodyInertia | None, length, width, thickness, colour):
    link = _sub(robot, "link", name=name)
    if body is not None:
        _inertial(link, body)
    _shape(link, "bar", "box", {"size": _vec((length, width, thickness))}, (length / 2, 0, 0), colour)
    return link


def _joint(robot, name, kind, parent, child, xyz=(0, 0, 0), rpy=(0, 0, 0), axis=(0, 0, 1), limit=None, damping=None):
    joint = _sub(robot, "joint", name=name, type=kind)
    _sub(joint, "parent", link=parent)
    _sub(joint, "child", link=child)
    _origin(joint, xyz, rpy)
    if kind != "fixed":
        _sub(joint, "axis", xyz=_vec(axis))
        _sub(
            joint,
            "limit",
            lower=format_number(-limit),
            upper=format_number(limit),
            effort=format_number(NOMINAL_EFFORT),
            velocity=format_number(NOMINAL_VELOCITY),
        )
    if damping is not None:
        _sub(joint, "dynamics", damping=format_number(damping), friction="0")
    return joint


def _frame_link(robot, name, parent, xyz):
    _sub(robot, "link", name=name)
    _joint(robot, f"{name}_mount", "fixed", parent, name, xyz=xyz)


def _loop_joint(robot, name, kind, link1, xyz1, link2, xyz2, rpy2=(0, 0, 0)):
    loop = _sub(robot, "loop_joint", name=name, type=kind)
    if kind != "fixed":
        _sub(loop, "axis", xyz="0 0 1")
    _sub(loop, "link1", link=link1, xyz=_vec(xyz1), rpy="0 0 0")
    _sub(loop, "link2", link=link2, xyz=_vec(xyz2), rpy=_vec(rpy2))
    return loop


def _materials(robot, names):
    for name in names:
        material = _sub(robot, "material", name=name)
        _sub(material, "color", rgba=COLOURS[name])


def _header_comment(robot, design: Design, what: str):
    values = ", ".join(
        f"{n}={format_number(getattr(design, n))} {PARAMETER_UNITS[n]}".rstrip(" -") for n in PARAMETER_NAMES
    )
    robot.append(
        ET.Comment(
            f" {what} generated by cfb_pin.urdf from the design {values}. SI units: m, kg, kg m^2, "
            f"N/m. Zero configuration = installed pose (flexion 0). "
        )
    )


def _branch_elements(robot, branch: InstalledBranch, prefix: str, parent: str | None, mount_xyz, mount_rpy):
    """Add the links, joints, loop joint and spring of one branch; hang its ground link from ``parent``."""
    d = branch.design
    m = mm_to_m
    l1, l2, l3, l4, b, t = (m(v) for v in (d.l1, d.l2, d.l3, d.l4, d.b, d.t))
    inertias = branch.inertias
    ground = f"{prefix}ground"
    _bar_link(robot, ground, inertias["ground"], l4, b, t, "ground")
    if parent is not None:
        _joint(robot, f"{prefix}mount", "fixed", parent, ground, xyz=mount_xyz, rpy=mount_rpy)
    link_l2 = _bar_link(robot, f"{prefix}l2", inertias["l2"], l2, b, t, "l2")
    _, outer, _ = branch.gear
    _shape(
        link_l2,
        "gear",
        "cylinder",
        {"radius": format_number(m(outer)), "length": format_number(m(d.t_g))},
        (0, 0, 0),
        "gear",
    )
    _bar_link(robot, f"{prefix}l1", inertias["l1"], l1, b, t, "l1")
    _bar_link(robot, f"{prefix}l3", inertias["l3"], l3, b, t, "l3")
    _joint(
        robot,
        f"{prefix}hinge_O",
        "revolute",
        ground,
        f"{prefix}l2",
        rpy=(0, 0, branch.theta0),
        limit=BRANCH_JOINT_LIMIT,
    )
    _joint(
        robot,
        f"{prefix}hinge_P",
        "revolute",
        f"{prefix}l2",
        f"{prefix}l1",
        xyz=(l2, 0, 0),
        rpy=(0, 0, _angle(branch.phi0 - branch.theta0)),
        limit=BRANCH_JOINT_LIMIT,
    )
    _joint(
        robot,
        f"{prefix}hinge_E",
        "revolute",
        ground,
        f"{prefix}l3",
        xyz=(l4, 0, 0),
        rpy=(0, 0, branch.psi0),
        limit=BRANCH_JOINT_LIMIT,
    )
    _frame_link(robot, f"{prefix}spring_E", ground, (l4, 0, 0))
    _frame_link(robot, f"{prefix}spring_P", f"{prefix}l2", (l2, 0, 0))


def _branch_closures(robot, branch: InstalledBranch, prefix: str):
    d = branch.design
    _loop_joint(
        robot,
        f"{prefix}hinge_Q",
        "revolute",
        f"{prefix}l1",
        (mm_to_m(d.l1), 0, 0),
        f"{prefix}l3",
        (mm_to_m(d.l3), 0, 0),
        rpy2=(0, 0, _angle(branch.phi0 - branch.psi0)),
    )
    _sub(
        robot,
        "spring",
        name=f"{prefix}spring",
        type="linear",
        link1=f"{prefix}spring_E",
        link2=f"{prefix}spring_P",
        stiffness=format_number(n_per_mm_to_n_per_m(d.k)),
        rest_length=format_number(mm_to_m(branch.rest_length)),
    )


def _to_text(robot) -> str:
    ET.indent(robot, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def branch_urdf(
    design: Design, *, material: Material | None = None, name: str = "cfb_cte", free_length_offset: float = 0.0
) -> str:
    """URDF text of one CFB-CTE branch (ground link fixed, loop closed at Q), SI units.

    Args:
        design: The branch design (mm, rad, N/mm).
        material: Link and gear material (default aluminium).
        name: The ``<robot name>``.
        free_length_offset: delta, mm: the spring's ``rest_length`` is l0 + delta (MODEL.md s. 14).

    Raises:
        DesignError: The design cannot be installed.
    """
    branch = installed_branch(design, material, free_length_offset=free_length_offset)
    robot = ET.Element("robot", name=name)
    _header_comment(robot, design, "One CFB-CTE branch")
    _materials(robot, ("ground", "l2", "l1", "l3", "gear"))
    _branch_elements(robot, branch, "", None, None, None)
    _branch_closures(robot, branch, "")
    return _to_text(robot)


@dataclass(frozen=True)
class ActuatorParts:
    """Bodies and placements the actuator files share (URDF and MJCF), SI.

    Attributes:
        branch: The installed branch (both branches use it).
        output: Inertia of the output disc in its frame (origin on the output axis).
        oldham: Inertia of each Oldham disc and hub in its frame.
        output_size: (radius, thickness) of the output disc, m.
        oldham_size: (radius, thickness) of each Oldham part, m.
        plane_z: z of the plane of branch 1 and branch 2, m.
        coupler_mounts: Per branch, (xyz m, rpy rad) of the coupler frame at installation in the output frame
            (= world at the zero configuration): where the Oldham joints start.
        slide_limit: Limit written on the prismatic joints, m.
    """

    branch: InstalledBranch
    output: BodyInertia
    oldham: BodyInertia
    output_size: tuple[float, float]
    oldham_size: tuple[float, float]
    plane_z: tuple[float, float]
    coupler_mounts: tuple
    slide_limit: float


def actuator_parts(
    design: Design,
    layout: ActuatorLayout | None = None,
    material: Material | None = None,
    *,
    free_length_offset: float = 0.0,
) -> ActuatorParts:
    """The actuator's extra bodies (output disc, Oldham parts) and placements, from ``layout`` (MODEL.md s. 10).

    ``free_length_offset`` (delta, mm) sets both springs' free length to l0 + delta (MODEL.md s. 14).
    """
    layout = ActuatorLayout() if layout is None else layout
    material = Material() if material is None else material
    branch = installed_branch(design, material, free_length_offset=free_length_offset)
    sizes = layout.resolved(design)
    m = mm_to_m
    rho_si = g_to_kg(material.density) / mm_to_m(1.0) ** 3  # kg/m^3
    out_r, out_h = m(sizes["output_radius"]), m(sizes["output_thickness"])
    od_r, od_h = m(sizes["oldham_radius"]), m(sizes["oldham_thickness"])
    offset = m(sizes["branch_plane_offset"])
    P0 = (m(design.l2) * math.cos(branch.theta0), m(design.l2) * math.sin(branch.theta0))
    # Branch 1 is turned by pi about x: its coupler frame is Rx(pi) Rz(phi0) = Rz(-phi0) Rx(pi).
    mounts = (
        ((P0[0], -P0[1], offset), (math.pi, 0.0, _angle(-branch.phi0))),
        ((P0[0], P0[1], -offset), (0.0, 0.0, _angle(branch.phi0))),
    )
    return ActuatorParts(
        branch=branch,
        output=_disc(rho_si * math.pi * out_r**2 * out_h, out_r, out_h),
        oldham=_disc(rho_si * math.pi * od_r**2 * od_h, od_r, od_h),
        output_size=(out_r, out_h),
        oldham_size=(od_r, od_h),
        plane_z=(offset, -offset),
        coupler_mounts=mounts,
        slide_limit=m(design.l1 + design.l2 + design.l3 + design.l4),
    )


def actuator_urdf(
    design: Design,
    *,
    layout: ActuatorLayout | None = None,
    material: Material | None = None,
    name: str = "cfb_vsa",
    free_length_offset: float = 0.0,
) -> str:
    """URDF text of the antagonistic actuator: two mirrored branches on carriers, output, Oldham couplings.

    Args:
        design: The design of both branches (mm, rad, N/mm).
        layout: Output disc, Oldham parts, branch planes and output damping (:class:`ActuatorLayout`).
        material: Material of links, gear, output disc and Oldham parts (default aluminium).
        name: The ``<robot name>``.
        free_length_offset: delta, mm: each spring's ``rest_length`` is l0 + delta (MODEL.md s. 14).

    Raises:
        DesignError: The design cannot be installed.
    """
    layout = ActuatorLayout() if layout is None else layout
    parts = actuator_parts(design, layout, material, free_length_offset=free_length_offset)
    robot = ET.Element("robot", name=name)
    _header_comment(robot, design, "Antagonistic CFB-CTE actuator")
    _materials(robot, ("ground", "l2", "l1", "l3", "gear", "output", "oldham"))
    _sub(robot, "link", name="base")
    output = _sub(robot, "link", name="output")
    _inertial(output, parts.output)
    radius, thickness = parts.output_size
    _shape(
        output,
        "disc",
        "cylinder",
        {"radius": format_number(radius), "length": format_number(thickness)},
        (0, 0, 0),
        "output",
    )
    _joint(robot, "output", "revolute", "base", "output", limit=ACTUATOR_JOINT_LIMIT, damping=layout.output_damping)
    radius, thickness = parts.oldham_size
    for index, prefix in enumerate(ACTUATOR_BRANCH_PREFIXES):
        carrier = f"carrier_{index + 1}"
        _sub(robot, "link", name=carrier)
        _joint(robot, carrier, "revolute", "base", carrier, limit=ACTUATOR_JOINT_LIMIT)
        mount_rpy = (math.pi, 0.0, 0.0) if index == 0 else (0.0, 0.0, 0.0)
        _branch_elements(robot, parts.branch, prefix, carrier, (0.0, 0.0, parts.plane_z[index]), mount_rpy)
        coupler_xyz, coupler_rpy = parts.coupler_mounts[index]
        for part, axis, parent in (("disc", (1, 0, 0), "output"), ("hub", (0, 1, 0), f"{prefix}oldham_disc")):
            link = _sub(robot, "link", name=f"{prefix}oldham_{part}")
            _inertial(link, parts.oldham)
            _shape(
                link,
                part,
                "cylinder",
                {"radius": format_number(radius), "length": format_number(thickness)},
                (0, 0, 0),
                "oldham",
            )
            xyz, rpy = (coupler_xyz, coupler_rpy) if part == "disc" else ((0, 0, 0), (0, 0, 0))
            _joint(
                robot,
                f"{prefix}oldham_{'x' if part == 'disc' else 'y'}",
                "prismatic",
                parent,
                link.get("name"),
                xyz=xyz,
                rpy=rpy,
                axis=axis,
                limit=parts.slide_limit,
            )
    for prefix in ACTUATOR_BRANCH_PREFIXES:
        _branch_closures(robot, parts.branch, prefix)
        _loop_joint(robot, f"{prefix}oldham_weld", "fixed", f"{prefix}l1", (0, 0, 0), f"{prefix}oldham_hub", (0, 0, 0))
    return _to_text(robot)


def write_urdfs(
    design: Design,
    folder: str | os.PathLike,
    *,
    layout: ActuatorLayout | None = None,
    material: Material | None = None,
) -> list[Path]:
    """Write ``cfb_cte.urdf`` (one branch) and ``vsa.urdf`` (the actuator) into ``folder``.

    Returns:
        The two paths written, branch first.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = [folder / BRANCH_FILE, folder / ACTUATOR_FILE]
    paths[0].write_text(branch_urdf(design, material=material), encoding="utf-8")
    paths[1].write_text(actuator_urdf(design, layout=layout, material=material), encoding="utf-8")
    return paths
