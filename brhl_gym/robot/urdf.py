"""URDF of the BRHL, generated from :class:`~brhl_gym.robot.params.BRHLParams`.

The URDF is a tree: crotch -> (hip) thigh -> knee -> shank -> (ankle) foot for each leg. The bionic
knee's four-bar is the tree thigh -(A) anterior bar -(C) shank plus thigh -(B) posterior bar; the loop
D is closed at load time by a point-to-point constraint (:mod:`brhl_gym.sim`), because URDF cannot
express closed chains.

Frames: world x anterior, y to the left, z up. Every joint turns about the lateral axis; hip flexion,
knee flexion and ankle dorsiflexion are positive. Link frames sit at their proximal joint; inertial
origins carry the centres of mass; only ``iyy`` matters in the sagittal plane.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from brhl_gym.robot import fourbar
from brhl_gym.robot.params import BRHLParams, LegParams

PREFIX = {"artificial": "a_", "bionic": "b_"}
"""Name prefix of each leg's links and joints in the URDF."""

# Joint axes in URDF coordinates: +y turns a downward segment backwards (knee flexion);
# -y turns it forwards (hip flexion) and turns the toes up (ankle dorsiflexion).
_FLEXION_AXIS = {"hip": "0 -1 0", "knee": "0 1 0", "ankle": "0 -1 0"}
_COLOUR = {"artificial": "0.35 0.45 0.65 1", "bionic": "0.85 0.50 0.20 1", "bar": "0.15 0.15 0.15 1"}
_WIDTH = 0.05  # visual width of the segments (m)


def _inertial(mass: float, inertia: float, x: float, z: float) -> str:
    """The inertial element, at full precision (shortest round-trip repr).

    The loaded plant is then exactly the parameters; only visuals are rounded.
    """
    mass, inertia, x, z = float(mass), float(inertia), float(x), float(z)
    small = max(inertia * 0.1, 1e-6)
    return (f'<inertial><origin xyz="{x!r} 0 {z!r}"/><mass value="{mass!r}"/>'
            f'<inertia ixx="{inertia!r}" iyy="{inertia!r}" izz="{small!r}" ixy="0" ixz="0" iyz="0"/>'
            "</inertial>")


def _box(size: tuple[float, float, float], x: float, z: float, colour: str, pitch: float = 0.0) -> str:
    return (f'<visual><origin xyz="{x:.6f} 0 {z:.6f}" rpy="0 {pitch:.6f} 0"/>'
            f'<geometry><box size="{size[0]:.4f} {size[1]:.4f} {size[2]:.4f}"/></geometry>'
            f'<material name="c{colour.replace(" ", "_")}"><color rgba="{colour}"/></material></visual>')


def _link(name: str, inertial: str, visuals: str = "") -> str:
    return f'<link name="{name}">{inertial}{visuals}</link>'


def _joint(name: str, parent: str, child: str, x: float, y: float, z: float, axis: str,
           limits: tuple[float, float] | None, effort: float) -> str:
    kind = "revolute" if limits is not None else "continuous"
    x, y, z, effort = float(x), float(y), float(z), float(effort)
    limits = None if limits is None else (float(limits[0]), float(limits[1]))
    limit = (f'<limit lower="{limits[0]!r}" upper="{limits[1]!r}" effort="{effort!r}" velocity="100"/>'
             if limits is not None else f'<limit effort="{effort!r}" velocity="100"/>')
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{x!r} {y!r} {z!r}"/><axis xyz="{axis}"/>{limit}'
            '<dynamics damping="0" friction="0"/></joint>')


def bar_joint_limits(leg: LegParams, which: str) -> tuple[float, float]:
    """Limits (rad, URDF sign) of a bar's thigh joint (``"anterior"`` A or ``"posterior"`` B).

    Both bars turn monotonically with knee flexion, so limiting each to the knee's flexion range makes
    the two joint stops act together and neither has to stop the shank through the loop constraint alone.
    """
    assert leg.fourbar is not None
    lo, hi = leg.joint_limits[1]
    ends = [-getattr(fourbar.joint_angles(leg.fourbar, phi), which) for phi in (lo, hi)]
    return (min(ends), max(ends))


def _leg(leg: LegParams) -> list[str]:
    p, colour = PREFIX[leg.name], _COLOUR[leg.name]
    th, sh, ft = leg.thigh, leg.shank, leg.foot
    parts = [
        _joint(f"{p}hip", "crotch", f"{p}thigh", 0.0, leg.lateral_offset, 0.0, _FLEXION_AXIS["hip"],
               leg.joint_limits[0], leg.torque_limits[0]),
        _link(f"{p}thigh", _inertial(th.mass, th.inertia, 0.0, -th.com * th.length),
              _box((_WIDTH, _WIDTH, th.length), 0.0, -0.5 * th.length, colour)),
    ]
    shank_visual = _box((0.8 * _WIDTH, 0.8 * _WIDTH, sh.length), 0.0, -0.5 * sh.length, colour)
    shank_inertial = (0.0, -sh.com * sh.length)  # (x, z) from the knee centre at extension
    ankle = (0.0, -sh.length)
    if leg.fourbar is None:
        parts += [
            _joint(f"{p}knee", f"{p}thigh", f"{p}shank", 0.0, 0.0, -th.length, _FLEXION_AXIS["knee"],
                   leg.joint_limits[1], leg.torque_limits[1]),
            _link(f"{p}shank", _inertial(sh.mass, sh.inertia, *shank_inertial), shank_visual),
        ]
    else:
        g = leg.fourbar
        # thigh frame of the linkage (x anterior, y up, origin at the knee centre) -> URDF (x, z - L_thigh)
        a, b, c, d = ((x, y - th.length) for x, y in (g.a, g.b, g.c, g.d))
        parts += _bar(p, "anterior", a, c, leg.bar_mass, bar_joint_limits(leg, "anterior"), leg.torque_limits[1])
        parts += _bar(p, "posterior", b, d, leg.bar_mass, bar_joint_limits(leg, "posterior"), leg.torque_limits[1])
        # the shank's frame sits at C; shift its inertial origin, visual and ankle accordingly
        cx, cz = g.c
        parts += [
            _joint(f"{p}knee_coupler", f"{p}anterior_bar", f"{p}shank", c[0] - a[0], 0.0, c[1] - a[1],
                   _FLEXION_AXIS["knee"], None, leg.torque_limits[1]),
            _link(f"{p}shank", _inertial(sh.mass, sh.inertia, shank_inertial[0] - cx, shank_inertial[1] - cz),
                  _box((0.8 * _WIDTH, 0.8 * _WIDTH, sh.length), -cx, -0.5 * sh.length - cz, colour)),
        ]
        ankle = (ankle[0] - cx, ankle[1] - cz)
    fx, fz = leg.foot_com
    parts += [
        _joint(f"{p}ankle", f"{p}shank", f"{p}foot", ankle[0], 0.0, ankle[1], _FLEXION_AXIS["ankle"],
               leg.joint_limits[2], leg.torque_limits[2]),
        _link(f"{p}foot", _inertial(ft.mass, ft.inertia, fx, fz),
              _box((ft.length, 1.5 * _WIDTH, 0.5 * leg.ankle_height), 0.5 * ft.length - leg.heel_offset,
                   -0.75 * leg.ankle_height, colour)),
    ]
    return parts


def _bar(p: str, which: str, start: tuple[float, float], end: tuple[float, float], mass: float,
         limits: tuple[float, float] | None, effort: float) -> list[str]:
    """A four-bar bar from ``start`` (on the thigh) to ``end`` (on the shank), URDF (x, z) coordinates."""
    dx, dz = end[0] - start[0], end[1] - start[1]
    length = math.hypot(dx, dz)
    pitch = math.atan2(dx, dz)  # turns the box's z axis onto the bar
    return [
        _joint(f"{p}knee_{which}", f"{p}thigh", f"{p}{which}_bar", start[0], 0.0, start[1],
               _FLEXION_AXIS["knee"], limits, effort),
        _link(f"{p}{which}_bar", _inertial(mass, mass * length**2 / 12.0, 0.5 * dx, 0.5 * dz),
              _box((0.006, 0.02, length), 0.5 * dx, 0.5 * dz, _COLOUR["bar"], pitch)),
    ]


def build_urdf(params: BRHLParams, boom: BoomLinks | None = None) -> str:
    """The URDF text of the whole robot: the crotch (base link) and both legs.

    With ``boom``, the walking rig's URDF instead: a fixed ``world`` link, a prismatic joint ``boom_x``
    (along x) to a slider and a prismatic joint ``boom_z`` (along z) from the slider to the crotch, which
    carries the payload; the crotch's pitch is held. The feet get collision spheres at heel and ball.
    """
    crotch_mass = params.crotch_mass + (boom.payload if boom is not None else 0.0)
    crotch = _link("crotch", _inertial(crotch_mass, 0.1, 0.0, 0.0),
                   _box((0.12, 2 * abs(params.artificial.lateral_offset) + 0.06, 0.10), 0.0, 0.05, "0.6 0.6 0.6 1"))
    parts = [crotch, *_leg(params.artificial), *_leg(params.bionic)]
    if boom is not None:
        parts = [*_boom(boom), *parts]
        for leg in params.legs:
            name = f'<link name="{PREFIX[leg.name]}foot">'
            i = next(k for k, part in enumerate(parts) if part.startswith(name))
            parts[i] = parts[i].removesuffix("</link>") + _foot_collisions(leg, boom) + "</link>"
    body = "\n  ".join(parts)
    rig = "the walking rig's boom" if boom is not None else "its rig"
    return ('<?xml version="1.0"?>\n'
            f"<!-- BRHL on {rig}. Generated by brhl_gym.robot.urdf from BRHLParams; do not edit by hand.\n"
            "     Segment parameters: Dempster via Winter (2009), Table 4.1; see brhl_gym/robot/params.py. -->\n"
            f'<robot name="brhl">\n  {body}\n</robot>\n')


@dataclass(frozen=True)
class BoomLinks:
    """What the walking rig adds to the URDF.

    Attributes:
        payload: mass on the crotch (kg), standing in for the trunk.
        slider_mass: the boom's x slider (kg), which moves along x only.
        contact_radius: radius of the feet's collision spheres (m).
        ball_fraction: the forward sphere's place from the heel, as a fraction of the foot's length.
    """

    payload: float
    slider_mass: float
    contact_radius: float
    ball_fraction: float


def foot_contact_centres(leg: LegParams, boom: BoomLinks) -> tuple[tuple[float, float], tuple[float, float]]:
    """Centres (x anterior, z up; m, from the ankle at neutral) of the heel and ball spheres of a foot.

    Both spheres touch the sole's plane from above: the heel's at the heel, the ball's at
    ``ball_fraction`` of the foot's length from it.
    """
    r, z = boom.contact_radius, -leg.ankle_height + boom.contact_radius
    heel = -leg.heel_offset + r
    ball = boom.ball_fraction * leg.foot.length - leg.heel_offset - r
    return (heel, z), (ball, z)


def _foot_collisions(leg: LegParams, boom: BoomLinks) -> str:
    sphere = f'<geometry><sphere radius="{float(boom.contact_radius)!r}"/></geometry>'
    return "".join(f'<collision><origin xyz="{x!r} 0 {z!r}"/>{sphere}</collision>'
                   for x, z in foot_contact_centres(leg, boom))


def _boom(boom: BoomLinks) -> list[str]:
    """The planarizing boom: world -(boom_x, prismatic x)- slider -(boom_z, prismatic z)- crotch."""
    m = float(boom.slider_mass)
    slider = _link("boom_slider", f'<inertial><origin xyz="0 0 0"/><mass value="{m!r}"/>'
                                  f'<inertia ixx="{m * 1e-3!r}" iyy="{m * 1e-3!r}" izz="{m * 1e-3!r}" '
                                  'ixy="0" ixz="0" iyz="0"/></inertial>')

    def prismatic(name: str, parent: str, child: str, axis: str) -> str:
        return (f'<joint name="{name}" type="prismatic"><parent link="{parent}"/><child link="{child}"/>'
                f'<origin xyz="0 0 0"/><axis xyz="{axis}"/>'
                '<limit lower="-1000" upper="1000" effort="0" velocity="100"/></joint>')

    return ['<link name="world"/>', slider, prismatic("boom_x", "world", "boom_slider", "1 0 0"),
            prismatic("boom_z", "boom_slider", "crotch", "0 0 1")]


def write_urdf(params: BRHLParams, path: str | Path) -> Path:
    """Write :func:`build_urdf` to ``path`` and return it."""
    path = Path(path)
    path.write_text(build_urdf(params))
    return path


if __name__ == "__main__":  # regenerate the shipped nominal URDF: python -m brhl_gym.robot.urdf
    from brhl_gym.resources import asset_path

    print(write_urdf(BRHLParams(), asset_path("brhl.urdf")))
