"""The physical and experimental parameters of the MuJoCo reality, with their sources.

Every number marked "Rust" is the default of the Rust model in `crates/thrower-flex`
(`StickParams::default()`, `CupParams::default()`, `FlexConfig::default()`, `PumaSetup::default()`)
or of `crates/puma-rccl` (`puma760()`, `PUMA_VELOCITY_LIMITS`), and
`tests/test_clamp_fixture.py` checks it against the copy of those defaults in
`fixtures/clamp_trajectory.json`. Numbers marked "ours" are choices of this model.
"""

import math
from dataclasses import dataclass

DEG = math.pi / 180.0

# --- The stick (Rust: StickParams::default(), a steel strip 30 x 1.2 mm, L = 0.9 m) -----------
YOUNG = 200e9  # Pa (Rust: steel_strip)
DENSITY = 7850.0  # kg/m^3 (Rust: steel_strip)
WIDTH = 0.030  # m (Rust)
THICKNESS = 0.0012  # m (Rust)
LENGTH = 0.9  # m, the paper's effective cantilever length (Rust)
# Computed exactly as the Rust code does (e * b * t * t * t / 12.0 and rho * b * t).
EI = YOUNG * WIDTH * THICKNESS * THICKNESS * THICKNESS / 12.0  # 0.864 N m^2
MU = DENSITY * WIDTH * THICKNESS  # 0.2826 kg/m
ZETA1 = 0.02  # first-mode damping ratio (Rust: Dissipation::default())

# --- The ball and the cup ------------------------------------------------------------------
BALL_MASS = 0.0577  # kg (Rust: FlexConfig::default().ball_mass, a tennis ball)
BALL_RADIUS = 0.0335  # m (ours: a tennis ball, ITF diameter 6.54-6.86 cm)
# Moment of inertia of a thick rubber shell, outer radius 33.5 mm, wall 6 mm:
# (2/5) m (R^5 - r^5)/(R^3 - r^3) = 0.56 m R^2 (ours).
BALL_INERTIA_FACTOR = 0.56
CUP_RADIUS = 0.04  # m, the rim's inner radius (Rust: CupParams::default().radius)
CUP_DEPTH = 0.015  # m, wall height above the inner bottom (ours, the brief's default)
CUP_WALL = 0.003  # m, wall and bottom thickness (ours)
CUP_WALL_PIECES = 24  # boxes forming the wall ring (ours)
GRAVITY = 9.81  # m/s^2 (Rust)

# --- Contact (ours) ------------------------------------------------------------------------
CONTACT_TIMECONST = 0.002  # s, MuJoCo solref time constant: stiff, critically damped
CONTACT_DAMPRATIO = 1.0
FRICTION = 0.5  # felt on plastic / steel (ours)

# --- The arm (Rust: puma-rccl puma760(), PumaSetup::default()) -----------------------------
A2 = 0.650  # m, upper arm
D3 = 0.190  # m, shoulder offset (the throw plane lies this far beside the base axis)
D4 = 0.600  # m, forearm
D6 = 0.125  # m, flange
SHOULDER_HEIGHT = 1.12  # m
Q2 = 90.0 * DEG  # joint 2, held
Q3_START = -90.0 * DEG
Q5_START = 45.0 * DEG
MOUNT_ANGLE = 90.0 * DEG  # the stick's angle from the approach vector

# --- The command (Rust: FlexConfig::default(), puma-rccl) ----------------------------------
STEPS = 6
ACTION_DIM = 2 * STEPS
STEP_TIME = 0.2  # s
TAU = 0.05  # s, quintic blend half-width
# 0.5 x the PUMA benchmark limits of joints 3 and 5 (100 and 130 deg/s).
VELOCITY_LIMITS = (0.5 * (100.0 * DEG), 0.5 * (130.0 * DEG))
# Joint ranges of joints 3 and 5 (puma-rccl: the PUMA 560's, Wang & Chen 1991).
ARM_RANGES = ((-225.0 * DEG, 45.0 * DEG), (-100.0 * DEG, 100.0 * DEG))
TRAVEL_WINDOW = ((-20.0) * DEG, 80.0 * DEG)  # relative to the start (Rust)

# --- The experiment (like crates/flex-reality) ---------------------------------------------
HORIZON = 3.0  # s from the start of the motion (gfi-reality's)
TEACHER_TARGETS = (1430.0, 1530.0, 1640.0)  # mm: the paper's 143, 153 and 164 cm
GOAL = (1430.0, 6000.0)  # mm (gfi-reality's goal region)


@dataclass
class Config:
    """Everything one MuJoCo reality needs; the defaults are the ones above."""

    segments: int = 16
    cup_depth: float = CUP_DEPTH
    cup_radius: float = CUP_RADIUS
    ball_radius: float = BALL_RADIUS
    ball_mass: float = BALL_MASS
    timestep: float = 0.0002
    horizon: float = HORIZON
    zeta1: float = ZETA1
    gravity: float = GRAVITY
    # Switches for the tests.
    damping: bool = True
    contact: bool = True
    ball_fixed: bool = False  # the ball welded into the cup (no free joint)
    arm_fixed: bool = False  # no arm joints: the clamp is the world at the start pose
    # The arm's drive (ours): armature (kg m^2) and the tracking loop's bandwidth (rad/s).
    arm_armature: float = 1000.0
    arm_bandwidth: float = 150.0

    def validate(self):
        if not (isinstance(self.segments, int) and 1 <= self.segments <= 256):
            raise ValueError(f"segments must be an integer in [1, 256], got {self.segments}")
        for name in ("cup_radius", "ball_radius", "ball_mass", "timestep", "horizon"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {v}")
        if not (math.isfinite(self.cup_depth) and 0.0 <= self.cup_depth < LENGTH):
            raise ValueError(f"cup depth must lie in [0, {LENGTH}) m, got {self.cup_depth}")
        if self.ball_radius >= self.cup_radius:
            raise ValueError("the ball must be narrower than the cup")
        if self.timestep > 0.001:
            raise ValueError("timestep must be <= 1 ms (the contact time constant is 2 ms)")
        if not (0.0 <= self.zeta1 < 1.0):
            raise ValueError(f"zeta1 must lie in [0, 1), got {self.zeta1}")
