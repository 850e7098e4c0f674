"""Write the MJCF scenes of the three Spot tasks (``envs/spot_*/scene.xml``) from one description of Spot.

The robot is described once here (kinematics, masses, limits, gains, primitive collision geometry) and
written into three standalone scenes, so the tasks cannot drift apart:

    spot_box_grasp   standing Spot (body fixed, legs welded standing), 6-DOF arm + gripper; box with handle
    spot_ball_turn   Spot on its back (body fixed), 12 leg joints; free ball
    spot_stool_lift  two standing Spots (``spot1/``, ``spot2/``), arms with grippers held closed; free stool

Joint names are the bosdyn-client names (``fl.hx`` ... ``arm0.f1x``), so a deployment tool can map
them one to one. ``tests/test_tasks_spot.py`` checks that the committed files equal this script's output.

    python tools/make_spot_scenes.py            # rewrite envs/spot_*/scene.xml
    python tools/make_spot_scenes.py --check    # exit 1 if a committed scene differs
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

ENVS = Path(__file__).resolve().parent.parent / "envs"

SOURCES = """\
  Sources of the robot facts (numbers carried over; the MJCF itself is written here, primitives only):
  [S1] Spot SDK, docs/concepts/about_spot.md (github.com/boston-dynamics/spot-sdk): joint names
       fl.hx ... hr.kn; leg ranges HX +/-45 deg, HY +/-91 deg about a 50 deg bias, knee 14..160 deg.
  [S2] Spot SDK, docs/concepts/arm/arm_specification.md: 6 DOF + gripper, 984 mm at full extension,
       8 kg arm with gripper, 90 mm gripper depth.
  [S3] Spot SDK, python/examples/joint_control/constants.py: joint order and names (arm0.sh0 ...
       arm0.f1x) and the default joint position-control gains used as kp / kv here
       (k_q_p / k_qd_p: HX 624 / 5.2, HY 936 / 5.2, KN 286 / 2.04, SH0 1020 / 10.2, SH1 255 / 15.3,
       EL0 204 / 10.2, EL1 102 / 2.04, WR0 102 / 2.04, WR1 102 / 2.04, F1X 16 / 0.32).
  [S4] bdaiinstitute/spot_ros2, spot_description/urdf/spot_arm_macro.urdf and spot_macro.xacro: arm
       joint origins (sh0 at body (0.292, 0, 0.188), el0 0.3385 along sh1, el1 (0.4033, 0, 0.075),
       finger pivot (0.11745, 0, 0.01482)), axes, limits, link masses, CoMs and principal inertias
       (URDF rpy as inertial euler, eulerseq XYZ); leg origins (hip (+/-0.29785, +/-0.055, 0), upper
       leg 0.110945, knee (0.025, 0, -0.3205)).
  [S5] google-deepmind/mujoco_menagerie, boston_dynamics_spot/spot_arm.xml: the same kinematics as MJCF
       (cross-check), leg ranges in rad (HX +/-0.785398, HY -0.898845..2.295108, per-leg knee limits),
       body and leg link masses and inertias, foot sphere radius 0.036 m at -0.3365 m.
  [S6] Spot SDK, docs/concepts/joint_control/supplemental_data.md (its spot_with_arm URDF): body
       collision box 0.85 x 0.24 x 0.18 m at z -0.015 m, effort limits F1X 15.32 and SH1 181.8 N m, hip
       45 N m. Knee torque depends on the knee angle (linkage); 115 N m and the other arm limits (SH0 and
       EL0 90.9, EL1, WR0 and WR1 30.3 N m) are the values of the Jacta reference models
       (bdaiinstitute/jacta-manipulation, dexterity/models/xml/scenes/legacy/spot_components).
  Not public, chosen here for the 5 ms physics step: joint armature (reflected motor inertia) and the
  small joint damping (friction); gravity compensation of the arm (Spot's arm controller holds its own
  weight)."""


# ----------------------------------------------------------------------------- robot description
@dataclass(frozen=True)
class Link:
    """One arm link: its joint, frame offset, inertial (CoM, mass kg, principal inertia kg m², URDF rpy)."""

    body: str
    joint: str
    pos: tuple[float, float, float]
    axis: str
    range: tuple[float, float]
    com: tuple[float, float, float]
    mass: float
    inertia: tuple[float, float, float]
    rpy: tuple[float, float, float]
    geoms: tuple[str, ...]


# [S4]; the massless hr0 frame (fixed in the real robot) is merged into sh1.
ARM = (
    Link(
        "arm_link_sh0",
        "arm0.sh0",
        (0.292, 0.0, 0.188),
        "0 0 1",
        (-2.61799, 3.14159),
        (-0.012373, -0.000045, -0.021032),
        2.3364,
        (0.0090143, 0.0058351, 0.0077875),
        (0.00135, -0.15434, 0.00664),
        ('<geom class="spot/arm" type="capsule" fromto="-0.015 -0.06 0 -0.015 0.06 0" size="0.055"/>',),
    ),
    Link(
        "arm_link_sh1",
        "arm0.sh1",
        (0.0, 0.0, 0.0),
        "0 1 0",
        (-3.14159, 0.523599),
        (0.000024, 0.000002, -0.00001),
        0.2596,
        (0.00020293, 0.00017079, 0.00020385),
        (0.00991, -0.51230, 0.00221),
        ('<geom class="spot/arm" type="capsule" fromto="0.05 0 0 0.3 0 0" size="0.045"/>',),
    ),
    Link(
        "arm_link_el0",
        "arm0.el0",
        (0.3385, 0.0, 0.0),
        "0 1 0",
        (0.0, 3.14159),
        (0.055374, 0.000236, 0.048272),
        0.725,
        (0.00082154, 0.0020048, 0.0019723),
        (-0.00419, -0.61363, -0.00046),
        ('<geom class="spot/arm" type="capsule" fromto="0 0 0 0.07 0 0.075" size="0.045"/>',),
    ),
    Link(
        "arm_link_el1",
        "arm0.el1",
        (0.4033, 0.0, 0.075),
        "1 0 0",
        (-2.79253, 2.79253),
        (-0.125784, -0.013684, 0.000102),
        0.725,
        (0.00062548, 0.0044025, 0.0045159),
        (-0.15027, -0.00079, 0.00373),
        ('<geom class="spot/arm" type="capsule" fromto="-0.33 0 0 -0.06 0 0" size="0.04"/>',),
    ),
    Link(
        "arm_link_wr0",
        "arm0.wr0",
        (0.0, 0.0, 0.0),
        "0 1 0",
        (-1.83260, 1.83260),
        (0.008211, -0.012051, 0.000031),
        0.98,
        (0.00098513, 0.00089161, 0.0012355),
        (-0.49515, 0.00337, 0.02003),
        ('<geom class="spot/arm" type="capsule" fromto="0 -0.035 0 0 0.035 0" size="0.042"/>',),
    ),
    Link(
        "arm_link_wr1",
        "arm0.wr1",
        (0.0, 0.0, 0.0),
        "1 0 0",
        (-2.87979, 2.87979),
        (0.125168, 0.000101, -0.013998),
        0.785,
        (0.00076741, 0.0017628, 0.0016818),
        (0.00639, 0.29285, -0.02281),
        (
            '<geom class="spot/arm" type="box" pos="0.075 0 -0.004" size="0.05 0.042 0.04"/>',
            # fixed lower jaw, its upper face at z = -0.024; the jaw reaches 0.235 m from the wrist
            '<geom class="spot/jaw" type="box" pos="0.18 0 -0.032" size="0.055 0.028 0.008"/>',
        ),
    ),
    Link(
        "arm_link_fngr",
        "arm0.f1x",
        (0.11745, 0.0, 0.01482),
        "0 1 0",
        (-1.57, 0.0),
        (0.047879, -0.000207, -0.016288),
        0.2,
        (0.000144, 0.00030071, 0.00039128),
        (0.00034, 0.37517, -0.00406),
        # moving upper jaw: closed (f1x = 0) its lower face rests on the fixed jaw; opens with f1x < 0
        ('<geom class="spot/jaw" type="box" pos="0.0515 0 -0.0159" euler="0 0.314 0" size="0.054 0.026 0.007"/>',),
    ),
)

ARM_GAINS = {  # kp N m/rad, kv N m s/rad [S3]; force limit N m [S6]; armature kg m², damping N m s/rad (chosen)
    "arm0.sh0": (1020.0, 10.2, 90.9, 0.1, 0.5),
    "arm0.sh1": (255.0, 15.3, 181.8, 0.1, 0.5),
    "arm0.el0": (204.0, 10.2, 90.9, 0.05, 0.5),
    "arm0.el1": (102.0, 2.04, 30.3, 0.02, 0.1),
    "arm0.wr0": (102.0, 2.04, 30.3, 0.02, 0.1),
    "arm0.wr1": (102.0, 2.04, 30.3, 0.02, 0.1),
    "arm0.f1x": (16.0, 0.32, 15.32, 0.002, 0.02),
}
LEG_GAINS = {  # as ARM_GAINS
    "hx": (624.0, 5.2, 45.0, 0.05, 0.5),
    "hy": (936.0, 5.2, 45.0, 0.05, 0.5),
    "kn": (286.0, 2.04, 115.0, 0.02, 0.2),
}
LEG_RANGES = {"hx": (-0.785398, 0.785398), "hy": (-0.898845, 2.295108)}
KNEE_RANGES = {
    "fl": (-2.7929, -0.254402),
    "fr": (-2.7929, -0.255648),
    "hl": (-2.7929, -0.247067),
    "hr": (-2.7929, -0.248282),
}
LEGS = {"fl": (1, 1), "fr": (1, -1), "hl": (-1, 1), "hr": (-1, -1)}  # (front +1 / hind -1, left +1 / right -1)
STAND = {"hx": 0.0, "hy": 0.9, "kn": -1.6}
"""Standing leg pose of the fixed-body tasks, rad."""
FOOT_DEPTH = 0.3365
FOOT_RADIUS = 0.036
UPPER_LEG = (0.025, 0.0, -0.3205)
"""Knee joint in the upper-leg frame, m [S4]."""


def standing_height(pose: dict[str, float] = STAND) -> float:
    """Height (m) of the body frame above the ground with all feet on it, legs in ``pose`` (hx = 0)."""
    hy, kn = pose["hy"], pose["hy"] + pose["kn"]
    knee_z = UPPER_LEG[2] * math.cos(hy) - UPPER_LEG[0] * math.sin(hy)
    foot_z = knee_z - FOOT_DEPTH * math.cos(kn)
    return round(-(foot_z - FOOT_RADIUS), 4)


# ----------------------------------------------------------------------------- XML pieces
def _f(values: tuple[float, ...]) -> str:
    return " ".join(f"{v:g}" for v in values)


def _indent(lines: list[str], n: int) -> list[str]:
    return [" " * n + line if line else line for line in lines]


def defaults() -> list[str]:
    """Default classes: contact groups, robot joints and their position actuators."""
    lines = [
        "<default>",
        '  <geom condim="3" solref="0.005 1"/>',
        '  <default class="spot/static">',
        '    <geom contype="8" conaffinity="0" friction="0.8 0.005 0.0001" rgba="0.15 0.15 0.15 1"/>',
        "  </default>",
        '  <default class="spot/arm">',
        '    <geom contype="2" conaffinity="0" friction="0.8 0.005 0.0001" rgba="0.95 0.8 0.1 1"/>',
        "  </default>",
        '  <default class="spot/jaw">',
        '    <geom contype="2" conaffinity="0" friction="1.2 0.005 0.0001" rgba="0.2 0.2 0.2 1"/>',
        "  </default>",
        '  <default class="spot/leg">',
        '    <geom contype="2" conaffinity="0" friction="1 0.005 0.0001" rgba="0.95 0.8 0.1 1"/>',
        "  </default>",
        '  <default class="object">',
        '    <geom contype="4" conaffinity="11" rgba="0.75 0.45 0.2 1"/>',
        "  </default>",
    ]
    for name, (kp, kv, force, armature, damping) in {**ARM_GAINS, **LEG_GAINS}.items():
        short = name.removeprefix("arm0.")
        lines += [
            f'  <default class="spot/{short}">',
            f'    <joint type="hinge" limited="true" armature="{armature:g}" damping="{damping:g}"/>',
            f'    <position kp="{kp:g}" kv="{kv:g}" ctrllimited="true" forcelimited="true"'
            f' forcerange="{-force:g} {force:g}"/>',
            "  </default>",
        ]
    return [*lines, "</default>"]


def _inertial(com: tuple[float, ...], mass: float, inertia: tuple[float, ...], rpy: tuple[float, ...]) -> str:
    rot = f' euler="{_f(rpy)}"' if any(rpy) else ""
    return f'<inertial pos="{_f(com)}" mass="{mass:g}" diaginertia="{_f(inertia)}"{rot}/>'


def body_geoms(prefix: str) -> list[str]:
    """Spot's body: [S4] collision box, [S5] inertial (irrelevant while the body is fixed)."""
    return [
        '<inertial pos="0.0064 -0.0001 0.0009" mass="32.86" diaginertia="0.13144 0.13144 0.13144"/>',
        f'<geom name="{prefix}body" class="spot/static" type="box" pos="0 0 -0.015" size="0.425 0.12 0.09"/>',
        f'<site name="{prefix}body" size="0.01"/>',
    ]


def arm(prefix: str) -> list[str]:
    """The 6-DOF arm and gripper as nested bodies, gravity compensated."""
    lines: list[str] = []
    depth = 0
    for link in ARM:
        pad = "  " * depth
        short = link.joint.removeprefix("arm0.")
        pos = f' pos="{_f(link.pos)}"' if any(link.pos) else ""
        lines.append(f'{pad}<body name="{prefix}{link.body}"{pos} gravcomp="1">')
        lines.append(
            f'{pad}  <joint name="{prefix}{link.joint}" class="spot/{short}" axis="{link.axis}"'
            f' range="{_f(link.range)}"/>'
        )
        lines.append(f"{pad}  {_inertial(link.com, link.mass, link.inertia, link.rpy)}")
        lines += [f"{pad}  {g}" for g in link.geoms]
        if link.joint == "arm0.wr1":
            lines.append(f'{pad}  <site name="{prefix}gripper" pos="0.185 0 -0.012" size="0.012" rgba="0 1 0 0.5"/>')
        if link.joint == "arm0.el1":
            lines.append(f'{pad}  <site name="{prefix}forearm" pos="-0.2 0 0" size="0.01" rgba="0 1 0 0.5"/>')
        depth += 1
    for d in reversed(range(depth)):
        lines.append("  " * d + "</body>")
    return lines


def legs(prefix: str, jointed: bool) -> list[str]:
    """Four legs: hinge joints (``jointed``, gravity compensated) or welded in the standing pose ``STAND``.

    Inertials [S5] (hip 1.68 kg, upper leg 2.34 kg, lower leg 0.35 kg); collision capsules and the foot
    sphere chosen to cover the links.
    """
    lines: list[str] = []
    comp = ' gravcomp="1"' if jointed else ""
    cls = "spot/leg" if jointed else "spot/static"
    for leg, (fore, side) in LEGS.items():
        hip_com = (-0.00537 * fore, 0.01284 * side, 0.0001)
        joints = {
            kind: f'<joint name="{prefix}{leg}.{kind}" class="spot/{kind}" axis="{axis}" range="{_f(rng)}"/>'
            for kind, axis, rng in (
                ("hx", "1 0 0", LEG_RANGES["hx"]),
                ("hy", "0 1 0", LEG_RANGES["hy"]),
                ("kn", "0 1 0", KNEE_RANGES[leg]),
            )
        }
        pose = {kind: "" if jointed else f' euler="0 {STAND[kind]:g} 0"' for kind in ("hy", "kn")}
        hip_x = 0.02 * side
        lines += [
            f'<body name="{prefix}{leg}_hip" pos="{_f((0.29785 * fore, 0.055 * side, 0.0))}"{comp}>',
            *(["  " + joints["hx"]] if jointed else []),
            "  " + _inertial(hip_com, 1.68, (0.0022654, 0.0021147, 0.001813), (0, 0, 0)),
            f'  <geom class="{cls}" type="capsule" fromto="-0.05 {hip_x:g} 0 0.05 {hip_x:g} 0" size="0.045"/>',
            f'  <body name="{prefix}{leg}_uleg" pos="0 {0.110945 * side:g} 0"{pose["hy"]}{comp}>',
            *(["    " + joints["hy"]] if jointed else []),
            "    " + _inertial((0.00514, -0.00243 * side, -0.12101), 2.34, (0.02756, 0.027355, 0.0028482), (0, 0, 0)),
            f'    <geom class="{cls}" type="capsule" fromto="0 0 -0.03 0.015 0 -0.28" size="0.045"/>',
            f'    <body name="{prefix}{leg}_lleg" pos="{_f(UPPER_LEG)}"{pose["kn"]}{comp}>',
            *(["      " + joints["kn"]] if jointed else []),
            "      " + _inertial((0.00226, 0.00005, -0.18008), 0.35, (0.00405, 0.003999, 0.000149), (0, 0, 0)),
            f'      <geom class="{cls}" type="capsule" fromto="0 0 -0.03 0 0 -0.29" size="0.022"/>',
            f'      <geom name="{prefix}{leg}_foot" class="{cls}" type="sphere" pos="0 0 {-FOOT_DEPTH:g}"'
            f' size="{FOOT_RADIUS:g}"/>',
            f'      <site name="{prefix}{leg}_foot" pos="0 0 {-FOOT_DEPTH:g}" size="0.01" rgba="0 1 0 0.5"/>',
            "    </body>",
            "  </body>",
            "</body>",
        ]
    return lines


def actuators(prefix: str, joints: list[str], ctrl: dict[str, tuple[float, float]]) -> list[str]:
    """One position actuator per joint, named like the joint; ``ctrl``: command range per joint (rad)."""
    lines = []
    for name in joints:
        short = name.split(".")[-1]
        lines.append(
            f'  <position name="{prefix}{name}" joint="{prefix}{name}" class="spot/{short}"'
            f' ctrlrange="{_f(ctrl[name])}"/>'
        )
    return lines


# ----------------------------------------------------------------------------- scenes
ARM_JOINTS = [link.joint for link in ARM]
LEG_JOINTS = [f"{leg}.{kind}" for leg in LEGS for kind in ("hx", "hy", "kn")]

# Command ranges (rad) of each task: the joint range narrowed to the task's workspace as in the Jacta
# reference task configs (bdaiinstitute/jacta-manipulation, dexterity/examples/learning/config); the
# box task's gripper may close fully (0), the reference stops at -0.05.
BOX_CTRL = {
    "arm0.sh0": (-1.5, 1.5),
    "arm0.sh1": (-2.0, 0.05),
    "arm0.el0": (0.1, 3.0),
    "arm0.el1": (-0.1, 0.1),
    "arm0.wr0": (-1.5, 1.5),
    "arm0.wr1": (-0.1, 0.1),
    "arm0.f1x": (-1.545, 0.0),
}
STOOL_CTRL = {  # sh1 and el0 wider than the reference, so the arms reach under the stool's upper legs
    "arm0.sh0": (-0.7, 0.7),
    "arm0.sh1": (-1.0, 0.5),
    "arm0.el0": (0.1, 2.6),
    "arm0.el1": (-0.1, 0.1),
    "arm0.wr0": (-1.5, 1.5),
    "arm0.wr1": (-0.1, 0.1),
    "arm0.f1x": (-0.05, 0.0),  # gripper held closed
}
BALL_CTRL = {
    **{f"{leg}.hx": (-0.5, 0.5) for leg in LEGS},
    **{f"{leg}.hy": (-0.5, 2.0) for leg in LEGS},
    **{f"{leg}.kn": (KNEE_RANGES[leg][0], KNEE_RANGES[leg][1]) for leg in LEGS},
}


def header(name: str, text: str) -> list[str]:
    """The scene's header comment: what it models, the sources of the robot facts, how it is made."""
    return [
        "<!--",
        f"  {name}: {text.strip()}",
        "",
        SOURCES,
        "",
        "  Generated by tools/make_spot_scenes.py; edit that script, not this file.",
        "-->",
    ]


def scene(name: str, comment: str, world: list[str], acts: list[str]) -> str:
    """A whole MJCF file: header, compiler and option, defaults, floor, ``world`` bodies, actuators."""
    lines = [
        *header(name, comment),
        f'<mujoco model="{name}">',
        '  <compiler angle="radian" eulerseq="XYZ" autolimits="true"/>',
        '  <option timestep="0.005" integrator="implicitfast"/>',
        "",
        *_indent(defaults(), 2),
        "",
        "  <worldbody>",
        '    <light pos="0 -2 3" dir="0 0.6 -1" directional="true"/>',
        '    <geom name="floor" type="plane" size="3 3 0.1" contype="1" conaffinity="2" friction="0.8 0.005 0.0001"'
        ' rgba="0.8 0.8 0.8 1"/>',
        *_indent(world, 4),
        "  </worldbody>",
        "",
        "  <actuator>",
        *_indent(acts, 2),
        "  </actuator>",
        "</mujoco>",
        "",
    ]
    return "\n".join(lines)


def standing_spot(prefix: str, pos: tuple[float, float, float], yaw: float) -> list[str]:
    """A standing Spot with arm: body fixed at ``pos`` (m) turned by ``yaw`` (rad), legs welded."""
    rot = f' euler="0 0 {yaw:g}"' if yaw else ""
    return [
        f'<body name="{prefix}body_link" pos="{_f(pos)}"{rot}>',
        *_indent(body_geoms(prefix), 2),
        *_indent(legs(prefix, jointed=False), 2),
        *_indent(arm(prefix), 2),
        "</body>",
    ]


def box_grasp() -> str:
    height = standing_height()
    world = [
        *standing_spot("", (0.0, 0.0, height), 0.0),
        "<!-- box with a handle (arch of capsules on the lid), 1.7 kg; origin at the box centre -->",
        '<body name="box" pos="1 0 0.25">',
        '  <freejoint name="box"/>',
        '  <geom name="box" class="object" type="box" size="0.25 0.2 0.25" mass="1.5" friction="0.6 0.005 0.0001"/>',
        '  <geom name="handle_left" class="object" type="capsule" fromto="0 0.1 0.25 0 0.1 0.36" size="0.0125"'
        ' mass="0.05" friction="1 0.005 0.0001"/>',
        '  <geom name="handle_right" class="object" type="capsule" fromto="0 -0.1 0.25 0 -0.1 0.36" size="0.0125"'
        ' mass="0.05" friction="1 0.005 0.0001"/>',
        '  <geom name="handle_bar" class="object" type="capsule" fromto="0 -0.1 0.36 0 0.1 0.36" size="0.0125"'
        ' mass="0.1" friction="1 0.005 0.0001"/>',
        '  <site name="handle" pos="0 0 0.36" size="0.015" rgba="1 0 0 0.5"/>',
        '  <site name="box_center" size="0.01"/>',
        "</body>",
    ]
    return scene(
        "spot_box_grasp",
        "standing Spot grasps a box by its handle and lifts it (Jacta paper, Appendix C, 'Box grasp').\n"
        f"  Spot's body is fixed in the world {height:g} m above the floor, legs welded in a standing pose\n"
        "  (hx 0, hy 0.9, kn -1.6 rad); the Spot Arm (arm0.sh0 .. arm0.wr1) and gripper (arm0.f1x, open < 0)\n"
        "  are position controlled. The box (free joint) stands 1 m in front of the body centre.\n"
        "  Dimensions (Table tab:timings): nq 14 + nv 13 = state 27, observation 54, action 7.\n"
        "  Contacts: arm and gripper touch box and floor; box touches floor, body and legs; no self-contact.",
        world,
        actuators("", ARM_JOINTS, BOX_CTRL),
    )


def ball_turn() -> str:
    world = [
        "<!-- Spot lying on its back: body frame rotated by pi about x (legs up), fixed in the world -->",
        '<body name="body_link" pos="0 0 0.25" euler="3.14159265 0 0">',
        *_indent(body_geoms(""), 2),
        *_indent(legs("", jointed=True), 2),
        "</body>",
        "<!-- yoga ball (rigid here): radius 0.335 m, 1.04 kg as in the Jacta reference ball.xml; thin-shell",
        "     inertia 2/3 m r^2 -->",
        '<body name="ball" pos="0 0 0.9">',
        '  <freejoint name="ball"/>',
        '  <geom name="ball" class="object" type="sphere" size="0.335" mass="1.04" shellinertia="true"'
        ' friction="1.5 0.02 0.001" rgba="0.3 0.6 0.9 1"/>',
        '  <site name="ball_center" size="0.02"/>',
        '  <site name="ball_top" pos="0 0 0.335" size="0.03" rgba="1 0 0 1"/>',
        "</body>",
    ]
    return scene(
        "spot_ball_turn",
        "Spot on its back turns a ball with its legs (Jacta paper, Appendix C, 'Ball turn').\n"
        "  Spot's body is fixed 0.25 m above the floor, rotated by pi about x, so the 12 leg joints\n"
        "  (fl.hx .. hr.kn, position controlled) point the feet up and cradle the ball (free joint), which\n"
        "  rests on the belly. The arm is not modelled (stowed on the real robot; the action is the 12 legs).\n"
        "  Dimensions (Table tab:timings): nq 19 + nv 18 = state 37, observation 74, action 12.\n"
        "  Contacts: legs touch ball and floor; ball touches body and floor; no self-contact.",
        world,
        actuators("", LEG_JOINTS, BALL_CTRL),
    )


def stool_lift() -> str:
    height = standing_height()
    legs_xml = []
    for i, angle in enumerate((45, 135, 225, 315)):
        a = math.radians(angle)
        top = (0.11 * math.cos(a), 0.11 * math.sin(a), 0.25)
        foot = (0.17 * math.cos(a), 0.17 * math.sin(a), -0.35)
        ends = _f(tuple(round(v, 4) for v in (*top, *foot)))
        legs_xml.append(
            f'  <geom name="leg{i}" class="object" type="capsule" fromto="{ends}" size="0.015" mass="0.35"/>'
        )
    ring = []
    for i, angle in enumerate((45, 135, 225, 315)):
        a, b = math.radians(angle), math.radians(angle + 90)
        r = 0.11 + (0.17 - 0.11) * (0.25 + 0.15) / 0.6  # leg radius at the footrest height z = -0.15
        p = (r * math.cos(a), r * math.sin(a), -0.15, r * math.cos(b), r * math.sin(b), -0.15)
        ends = _f(tuple(round(v, 4) for v in p))
        ring.append(
            f'  <geom name="footrest{i}" class="object" type="capsule" fromto="{ends}" size="0.01" mass="0.1"/>'
        )
    world = [
        *standing_spot("spot1/", (0.0, 1.0, height), -math.pi / 2),
        *standing_spot("spot2/", (0.0, -1.0, height), math.pi / 2),
        "<!-- bar stool, 3.2 kg: round seat (cylinder), four splayed legs and a footrest ring (capsules);",
        "     origin 0.365 m above the floor when upright, seat top 0.28 m above the origin -->",
        '<body name="stool" pos="0 0 0.2" quat="0.7071068 0 0.7071068 0">',
        '  <freejoint name="stool"/>',
        '  <geom name="seat" class="object" type="cylinder" pos="0 0 0.26" size="0.18 0.02" mass="1.4"'
        ' rgba="0.35 0.2 0.1 1"/>',
        *legs_xml,
        *ring,
        '  <site name="seat" pos="0 0 0.26" size="0.02" rgba="1 0 0 0.5"/>',
        '  <site name="lift" pos="0 0 0.12" size="0.02" rgba="1 0 0 0.5"/>',  # under the seat, between the legs
        '  <site name="stool_center" size="0.01"/>',
        "</body>",
    ]
    acts = [*actuators("spot1/", ARM_JOINTS, STOOL_CTRL), *actuators("spot2/", ARM_JOINTS, STOOL_CTRL)]
    return scene(
        "spot_stool_lift",
        "two Spots lift a fallen bar stool upright with their arms (Jacta paper, Appendix C, 'Stool lift').\n"
        f"  Both bodies are fixed {height:g} m above the floor, legs welded standing, 2 m apart and facing\n"
        "  each other (spot1 at y = +1 m, spot2 at y = -1 m). Each arm has its 6 joints and the gripper\n"
        "  joint held closed (ctrlrange of arm0.f1x -0.05 .. 0 rad), so contact happens on the arm links.\n"
        "  Joint names carry the robot prefix (spot1/arm0.sh0 ...). The stool has a free joint.\n"
        "  Dimensions: nq 21 + nv 20 = state 41, observation 82, action 14. Table tab:timings lists\n"
        "  observation 84; 14 hinge joints and a free-jointed stool give 82 (the Jacta reference model of\n"
        "  this task, spot_bimanual_stool.xml, has the same 41-dimensional state).\n"
        "  Contacts: arms touch stool and floor; stool touches floor, bodies and legs; robots do not touch\n"
        "  each other or themselves.",
        world,
        acts,
    )


SCENES = {"spot_box_grasp": box_grasp, "spot_ball_turn": ball_turn, "spot_stool_lift": stool_lift}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="only compare; exit 1 if a scene file differs")
    args = parser.parse_args(argv)
    stale = []
    for name, build in SCENES.items():
        path = ENVS / name / "scene.xml"
        text = build()
        if args.check:
            if not path.is_file() or path.read_text() != text:
                stale.append(str(path))
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        print(f"wrote {path}")
    if stale:
        print("out of date (run tools/make_spot_scenes.py):", *stale, sep="\n  ")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
