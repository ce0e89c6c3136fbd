"""The MuJoCo model (MJCF) of the PUMA 760's forearm and wrist, the steel stick, the cup and
the ball.

Frames: MuJoCo's world x is the throw plane's forward axis, world z its up axis (the Rust
model's y), world y the lateral axis; the throw plane is y = 0 and the floor is z = 0 (not a
geom: the landing is detected when the ball's lowest point reaches z = 0). Angles in the throw
plane are counter-clockwise from +x towards up, as in thrower-flex, i.e. about world -y.

- The forearm hinges at the elbow (joint 3, axis +y: a positive rate tilts the tool from up
  towards forward, as on the PUMA), the wrist at the forearm's end (joint 5); both joint values
  are the PUMA's own (`ref` = the start posture). The links are light, with a large armature,
  and are driven along the schedule by a tracking loop (see `sim.py`); they do not collide.
- The stick: N rigid boxes 30 x 1.2 mm x h (h = L/N, steel: mass mu h, the box's inertia),
  joined by hinges (axis -y) with torsional springs k = N EI/L and the clamp's spring 2k
  (thrower-flex's variant C2k: O(1/N^2) convergence to the beam), and dampers c = tau_d k at
  the joints and 2c at the clamp (Rayleigh damping proportional to the springs, so every mode
  of the straight stick has zeta_n = omega_n tau_d / 2; tau_d is set so that zeta_1 = 0.02).
- The cup, bolted to the stick's forward face at the tip (its axis n = -e_perp(theta_N), the
  Rust model's `CupFace::Forward`): a bottom disc and a ring of wall boxes of the given depth
  around a circle of the rim radius, centred on the tip node r_N. Massless (the Rust model's
  ball mass M is "ball (and cup)").
- The ball: a free body, a sphere of radius r_b and mass M, colliding with the cup and the
  stick (MuJoCo's soft contact, friction 0.5, critically damped with a 2 ms time constant:
  nearly plastic impacts). Gravity 9.81 m/s^2. No air drag (as in the Rust model).
"""

import math

from . import params as P
from . import puma


def spring_constant(segments):
    """k = N EI / L (N m/rad), as thrower-flex's `StickParams::k`."""
    return segments * P.EI / P.LENGTH


def cup_offset(cfg):
    """Distance from the stick's centre line to the ball's centre when the ball sits on the
    cup bottom (m): half the stick's thickness, the bottom plate, the ball's radius."""
    return 0.5 * P.THICKNESS + P.CUP_WALL + cfg.ball_radius


def _fmt(*xs):
    return " ".join(repr(float(x)) for x in xs)


def build_xml(cfg, tau_d=0.0, energy=False):
    """The MJCF text of the model for the configuration `cfg` (a `params.Config`) with the
    retardation time `tau_d` (s) of the stick's dampers."""
    tau_d = float(tau_d)
    n = cfg.segments
    h = P.LENGTH / n
    k = spring_constant(n)
    c = k * tau_d if cfg.damping else 0.0
    t_half = 0.5 * P.THICKNESS
    m_seg = P.MU * h
    b, t = P.WIDTH, P.THICKNESS
    ixx = m_seg * (b * b + t * t) / 12.0
    iyy = m_seg * (h * h + t * t) / 12.0  # bending, about the hinge axis
    izz = m_seg * (h * h + b * b) / 12.0
    pose = puma.start_pose()
    phi0 = pose["phi"]
    flags = []
    if not cfg.contact:
        flags.append('contact="disable"')
    if energy:
        flags.append('energy="enable"')
    flag = f"<flag {' '.join(flags)}/>" if flags else ""
    solref = _fmt(P.CONTACT_TIMECONST, P.CONTACT_DAMPRATIO)
    friction = _fmt(P.FRICTION, 0.005, 0.0001)

    # The stick's segments, nested: body i carries hinge i at its root (node i - 1).
    def segment(i):
        first = i == 0
        kk = 2.0 * k if first else k
        cc = 2.0 * c if first else c
        pos = "0 0 0" if first else _fmt(h, 0, 0)
        # Segment 1 points along the clamp angle phi0: a rotation about -y by phi0.
        quat = _fmt(math.cos(phi0 / 2), 0, -math.sin(phi0 / 2), 0) if first else "1 0 0 0"
        lines = [
            f'<body name="seg{i}" pos="{pos}" quat="{quat}">',
            f'<joint name="hinge{i}" type="hinge" axis="0 -1 0" stiffness="{kk!r}" '
            f'damping="{cc!r}" springref="0"/>',
            f'<inertial pos="{_fmt(h / 2, 0, 0)}" mass="{m_seg!r}" '
            f'diaginertia="{_fmt(ixx, iyy, izz)}"/>',
            f'<geom name="stick{i}" class="stick" type="box" pos="{_fmt(h / 2, 0, 0)}" '
            f'size="{_fmt(h / 2, b / 2, t / 2)}"/>',
        ]
        if i == n - 1:
            lines += cup_geoms(cfg, h, t_half)
            if cfg.ball_fixed:
                e = cup_offset(cfg)
                lines += [
                    f'<body name="ball" pos="{_fmt(h, 0, -e)}">',
                    ball_inertial(cfg),
                    f'<geom name="ball" class="ball" type="sphere" size="{cfg.ball_radius!r}" '
                    'contype="0" conaffinity="0"/>',
                    "</body>",
                ]
        else:
            lines += segment(i + 1)
        lines.append("</body>")
        return lines

    stick = segment(0)
    if cfg.arm_fixed:
        fx, fz = pose["flange"]
        arm = [f'<body name="clamp" pos="{_fmt(fx, 0, fz)}">', *stick, "</body>"]
    else:
        ex, ez = pose["elbow"]
        af, aa = pose["forearm"], pose["approach"]
        arm = [
            f'<body name="forearm" pos="{_fmt(ex, 0, ez)}">',
            f'<joint name="j3" type="hinge" axis="0 1 0" ref="{P.Q3_START!r}" '
            f'armature="{cfg.arm_armature!r}"/>',
            '<inertial pos="0 0 0" mass="0.001" diaginertia="1e-6 1e-6 1e-6"/>',
            f'<geom class="visual" type="capsule" size="0.04" '
            f'fromto="0 0 0 {_fmt(P.D4 * math.cos(af), 0, P.D4 * math.sin(af))}"/>',
            f'<body name="wrist" pos="{_fmt(P.D4 * math.cos(af), 0, P.D4 * math.sin(af))}">',
            f'<joint name="j5" type="hinge" axis="0 1 0" ref="{P.Q5_START!r}" '
            f'armature="{cfg.arm_armature!r}"/>',
            '<inertial pos="0 0 0" mass="0.001" diaginertia="1e-6 1e-6 1e-6"/>',
            f'<geom class="visual" type="capsule" size="0.03" '
            f'fromto="0 0 0 {_fmt(P.D6 * math.cos(aa), 0, P.D6 * math.sin(aa))}"/>',
            f'<body name="flange" pos="{_fmt(P.D6 * math.cos(aa), 0, P.D6 * math.sin(aa))}">',
            *stick,
            "</body>",
            "</body>",
            "</body>",
        ]
    ball = []
    if not cfg.ball_fixed:
        # At the start the ball sits on the cup bottom at the straight stick's tip (the
        # settling in sim.py lets it find its rest in the sagging stick's cup).
        tip = (
            pose["flange"][0] + P.LENGTH * math.cos(phi0),
            pose["flange"][1] + P.LENGTH * math.sin(phi0),
        )
        nx, nz = math.sin(phi0), -math.cos(phi0)  # n = -e_perp(phi0)
        e = cup_offset(cfg) + 1e-4
        ball = [
            f'<body name="ball" pos="{_fmt(tip[0] + e * nx, 0, tip[1] + e * nz)}">',
            '<freejoint name="ball"/>',
            ball_inertial(cfg),
            f'<geom name="ball" class="ball" type="sphere" size="{cfg.ball_radius!r}"/>',
            "</body>",
        ]
    actuators = ""
    if not cfg.arm_fixed:
        kp = cfg.arm_armature * cfg.arm_bandwidth**2
        kv = 2.0 * cfg.arm_armature * cfg.arm_bandwidth
        bias = _fmt(0, -kp, -kv)
        actuators = (
            "<actuator>"
            f'<general name="drive3" joint="j3" gainprm="1" biastype="affine" biasprm="{bias}"/>'
            f'<general name="drive5" joint="j5" gainprm="1" biastype="affine" biasprm="{bias}"/>'
            "</actuator>"
        )
    return "\n".join(
        [
            '<mujoco model="gfi flexible PUMA thrower">',
            '<compiler angle="radian" autolimits="true"/>',
            f'<option timestep="{cfg.timestep!r}" gravity="0 0 {-cfg.gravity!r}" '
            'integrator="implicitfast" cone="elliptic">',
            flag,
            "</option>",
            "<default>",
            f'<default class="stick"><geom contype="2" conaffinity="1" condim="3" '
            f'solref="{solref}" friction="{friction}" rgba="0.7 0.7 0.75 1"/></default>',
            f'<default class="cup"><geom contype="2" conaffinity="1" condim="3" '
            f'solref="{solref}" friction="{friction}" mass="0" rgba="0.9 0.3 0.2 0.6"/></default>',
            f'<default class="ball"><geom contype="1" conaffinity="2" condim="3" '
            f'solref="{solref}" friction="{friction}" rgba="0.8 0.9 0.2 1"/></default>',
            '<default class="visual"><geom contype="0" conaffinity="0" mass="0" '
            'rgba="0.5 0.5 0.5 0.3"/></default>',
            "</default>",
            "<worldbody>",
            *arm,
            *ball,
            "</worldbody>",
            actuators,
            "</mujoco>",
        ]
    )


def ball_inertial(cfg):
    i = P.BALL_INERTIA_FACTOR * cfg.ball_mass * cfg.ball_radius**2
    return f'<inertial pos="0 0 0" mass="{cfg.ball_mass!r}" diaginertia="{_fmt(i, i, i)}"/>'


def cup_geoms(cfg, h, t_half):
    """The cup on the last segment, in its frame (x along the stick, the cup opening to -z)."""
    w = P.CUP_WALL
    r = cfg.cup_radius
    out = [
        # The bottom plate against the stick's face, its inner surface at z = -(t/2 + w).
        f'<geom name="cup_bottom" class="cup" type="cylinder" '
        f'pos="{_fmt(h, 0, -(t_half + w / 2))}" size="{_fmt(r + w, w / 2)}"/>'
    ]
    if cfg.cup_depth > 0.0:
        pieces = P.CUP_WALL_PIECES
        half_len = (r + w) * math.tan(math.pi / pieces)
        zc = -(t_half + w + cfg.cup_depth / 2)
        for i in range(pieces):
            a = 2.0 * math.pi * i / pieces
            cx, cy = h + (r + w / 2) * math.cos(a), (r + w / 2) * math.sin(a)
            quat = _fmt(math.cos(a / 2), 0, 0, math.sin(a / 2))
            out.append(
                f'<geom name="cup_wall{i}" class="cup" type="box" pos="{_fmt(cx, cy, zc)}" '
                f'quat="{quat}" size="{_fmt(w / 2, half_len, cfg.cup_depth / 2)}"/>'
            )
    return out
