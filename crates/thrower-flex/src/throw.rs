//! One throw of the flexible thrower: the paper's algorithm (its §4.1) with the event rules of
//! the reference notes §2.5 and §9.
//!
//! 1. The static sag at the start pose (computed once per thrower, by gfi-ode's Newton with load
//!    continuation); the cup face is checked there: the cup must push (F·n > 0).
//! 2. Dormand–Prince (gfi-ode's `Dopri5`) with the ball attached. The release is an event on
//!    F·n = 0 (falling), located inside the step on the dense output by gfi-ode's
//!    `EventLocator` (the paper checked at step ends only).
//! 3. Flight in closed form (no drag). The stick integrates on without the ball. Recapture is an
//!    event: the ball passes through the cup plane (d·n falls through 0, d = r_b − r_N) with
//!    |d·t| < R_cup. Recapture is armed only once d·n has exceeded the arming gap; a pass
//!    outside the rim (a miss) disarms it until the ball is above the gap again; a ball that
//!    never reaches the gap but is overtaken by the cup (d·n falls through −gap) counts too.
//!    Then the ball takes the cup's state (the paper's rule) or a plastic impact conserves
//!    momentum (the option of notes §2.5). If F·n ≤ 0 at once, the ball leaves again at once.
//! 4. Landing on the floor (y = 0) in closed form; the result is the horizontal distance in mm.
//!
//! A cup with walls (ours, [`CupParams::depth`], [`CupParams::ball_radius`]): when the base
//! stops pushing, the ball lifts off and slides along the cup axis, held against tangential
//! motion by the wall (its own integration phase, with the ball's height s above the base as
//! a state), until its centre rises over the rim (release) or it comes back onto the base
//! (reseat, by the recapture rule); a ball caught in flight enters over the rim into the
//! sliding phase; a ball of radius r_b lands when it touches the floor. Depth 0 with a point
//! ball is the paper's flat face, bit for bit.
//!
//! Every release and recapture counts as an event; when a release leaves no room in the event
//! cap for a recapture and a further release, recapture is not armed again and the report says
//! so.

// Times are compared exactly on purpose: a cached evaluation is reused only at the very time
// and state it was made at.
#![allow(clippy::float_cmp)]

use std::cell::Cell;

use gfi_ode::{
    Control, Direction, Dopri5, Dopri5Options, EventAction, EventFunctions, EventLocator,
    JacobianMut, Observer, Radau5, Radau5Options, SecondOrder, Step, StiffSystem, StiffnessMode,
};
use puma_rccl::{
    Arm, Interpolation, JointLimits, LimitPolicy, PUMA_VELOCITY_LIMITS, VelocitySchedule, puma760,
};
use serde::{Deserialize, Serialize};

use crate::base::{BaseMotion, BaseState, PumaBase, PumaSetup};
use crate::chain::{BallMode, Chain, ChainState, SlideState};
use crate::error::{FlexError, Phase};
use crate::model::ChainSpec;
use crate::params::{CupParams, RecaptureRule, StickParams, Variant, finite, positive};
use crate::statics::{Sag, SagProblem, SagStats};

/// Steps per throw (the paper's six 200 ms steps).
pub const STEPS: usize = 6;

/// Action components: joints 3 and 5, six setpoints each, joint-major.
pub const ACTION_DIM: usize = 2 * STEPS;

/// Capacity of the event log kept in every report (events past it are counted, not logged).
pub const EVENT_LOG: usize = 32;

/// Everything a thrower needs. Defaults are the reference notes' proposals (§4, §9): see
/// `docs/thrower-flex.md` for which is the paper's and which is ours.
#[derive(Debug, Clone, PartialEq)]
pub struct FlexConfig {
    /// The stick (steel 30 × 1.2 mm, L = 0.9 m, N = 3, variant P, rods, ζ₁ = 0.02).
    pub stick: StickParams,
    /// Ball (and cup) mass M (kg), 0.0577.
    pub ball_mass: f64,
    /// Gravity g (m/s²), 9.81.
    pub gravity: f64,
    /// The cup and its event rules.
    pub cup: CupParams,
    /// Where the PUMA 760 stands and how the stick is mounted.
    pub arm: PumaSetup,
    /// RCCL-style interpolation of the setpoints (quintic blends, τ = 50 ms).
    pub interpolation: Interpolation,
    /// Step length T (s), 0.2.
    pub step_time: f64,
    /// Velocity limits of joints 3 and 5 (rad/s): 0.5× the notes' §5.2 values, 50 and 65°/s.
    pub velocity_limits: [f64; 2],
    /// Joint-travel window of joints 3 and 5 relative to the start (rad), [−20°, +80°]
    /// (intersected with the arm's ranges); `None` leaves only the arm's ranges.
    pub travel_window: Option<[f64; 2]>,
    /// Reject (default) or clip commands outside the limits.
    pub limit_policy: LimitPolicy,
    /// Integrator tolerance, rtol = atol (1e-6).
    pub tolerance: f64,
    /// Event location tolerance in time (s), 1e-10.
    pub event_tolerance: f64,
    /// Simulated time from the start of the motion (s), 2.0 (the paper's 100 × 20 ms).
    pub horizon: f64,
    /// Interval of the recorded stick shapes (s), 0.02.
    pub output_interval: f64,
    /// Record the stick's shape every `output_interval` (allocates; off by default).
    pub record_shape: bool,
    /// Step attempts allowed per integration phase (Hairer's NMAX), 100 000.
    pub max_steps: u64,
    /// What the explicit integrator's stiffness test does (stop with an error by default).
    pub stiffness: StiffnessMode,
    /// Which integrator throws the stick: Dormand–Prince (the default, the paper's kind of
    /// method, fastest for small N) or Radau IIA (stiff, for large N; see [`Integrator`]).
    pub integrator: Integrator,
    /// How [`Integrator::Radau5`] gets the Jacobian of the stick's equations of motion: the
    /// analytic one of [`Chain::jacobian`] (the default) or Hairer's finite differences (the
    /// ball sliding in a cup with walls, or seated off the tip, always uses finite differences).
    /// Dormand–Prince ignores it.
    pub jacobian: JacobianKind,
    /// Stop integrating the stick once the ball can provably not be recaptured: the arm is at
    /// rest and the ball is more than L + R_cup + max(d, r_b) ahead of the clamp, moving away (the chain
    /// reaches no farther than L from the clamp). Exact: the landing is the same (on by
    /// default; off integrates to the landing or the horizon).
    pub stop_when_clear: bool,
}

impl Default for FlexConfig {
    fn default() -> Self {
        Self {
            stick: StickParams::default(),
            ball_mass: 0.0577,
            gravity: 9.81,
            cup: CupParams::default(),
            arm: PumaSetup::default(),
            interpolation: Interpolation::Quintic { tau: 0.05 },
            step_time: 0.2,
            velocity_limits: [0.5 * PUMA_VELOCITY_LIMITS[2], 0.5 * PUMA_VELOCITY_LIMITS[4]],
            travel_window: Some([(-20f64).to_radians(), 80f64.to_radians()]),
            limit_policy: LimitPolicy::Reject,
            tolerance: 1e-6,
            event_tolerance: 1e-10,
            horizon: 2.0,
            output_interval: 0.02,
            record_shape: false,
            max_steps: 100_000,
            stiffness: StiffnessMode::Stop,
            integrator: Integrator::Dopri5,
            jacobian: JacobianKind::Analytic,
            stop_when_clear: true,
        }
    }
}

/// Segments of the converged model ([`FlexConfig::converged`]).
pub const CONVERGED_SEGMENTS: usize = 16;

impl FlexConfig {
    /// The paper's crude model, as the paper simulated it: N = 3, variant P, Dormand–Prince
    /// (the [`Default`]).
    pub fn paper_crude() -> Self {
        Self::default()
    }

    /// The converged model (ours): the same stick, ball, cup, arm and limits as the paper's,
    /// discretised finely enough that its landings no longer move with N —
    /// [`CONVERGED_SEGMENTS`] segments of variant C2k (the clamp spring 2k, whose frequencies
    /// converge as O(1/N²)), thrown by Radau IIA at a tolerance whose landings are within
    /// 1 mm of a 10⁴ times tighter one, over a horizon of 3 s (the stand-in reality's). Chosen from the convergence study in
    /// `docs/thrower-flex.md` ("Convergence in N"). Build it as
    /// `FlexThrower::<CONVERGED_SEGMENTS>` or [`crate::AnyFlexThrower`].
    pub fn converged() -> Self {
        let mut c = Self::default();
        c.stick.segments = CONVERGED_SEGMENTS;
        c.stick.variant = Variant::C2k;
        c.integrator = Integrator::Radau5;
        c.tolerance = 1e-5;
        // The stand-in's horizon: on the finer chains slow ramps release late, from 3 m up,
        // and land after the paper's 2 s.
        c.horizon = 3.0;
        c
    }

    /// Checks every parameter (the stick, the cup, the arm set-up, limits, tolerances, times).
    pub fn validate(&self) -> Result<(), FlexError> {
        self.stick.validate()?;
        positive("ball mass", self.ball_mass)?;
        positive("gravity", self.gravity)?;
        self.cup.validate_for(self.stick.length)?;
        self.arm.validate()?;
        positive("step time", self.step_time)?;
        if let Interpolation::Cubic { tau } | Interpolation::Quintic { tau } = self.interpolation
            && !(tau > 0.0 && tau <= 0.5 * self.step_time)
        {
            return Err(FlexError::InvalidParameter {
                name: "tau",
                value: tau,
                reason: "blend half-width must lie in (0, T/2]",
            });
        }
        positive("velocity limit (joint 3)", self.velocity_limits[0])?;
        positive("velocity limit (joint 5)", self.velocity_limits[1])?;
        if let Some([lo, hi]) = self.travel_window {
            finite("travel window (low)", lo)?;
            finite("travel window (high)", hi)?;
            if !(lo <= 0.0 && hi >= 0.0) {
                return Err(FlexError::InvalidParameter {
                    name: "travel window",
                    value: if lo > 0.0 { lo } else { hi },
                    reason: "must contain the start (low <= 0 <= high)",
                });
            }
        }
        positive("tolerance", self.tolerance)?;
        if self.tolerance >= 1.0 {
            return Err(FlexError::InvalidParameter {
                name: "tolerance",
                value: self.tolerance,
                reason: "must be < 1",
            });
        }
        positive("event tolerance", self.event_tolerance)?;
        positive("horizon", self.horizon)?;
        positive("output interval", self.output_interval)?;
        if self.max_steps == 0 {
            return Err(FlexError::InvalidParameter {
                name: "max steps",
                value: 0.0,
                reason: "must be >= 1",
            });
        }
        Ok(())
    }

    fn dopri_options(&self, h0: Option<f64>) -> Dopri5Options {
        Dopri5Options {
            h0,
            max_steps: self.max_steps,
            stiffness: self.stiffness,
            ..Dopri5Options::with_tolerance(self.tolerance)
        }
    }

    /// Radau5's options for a state of `2m` components (m angles, m rates): the second-order
    /// structure halves its linear systems.
    fn radau_options(&self, h0: Option<f64>, m: usize) -> Radau5Options {
        Radau5Options {
            h0,
            max_steps: self.max_steps,
            second_order: Some(SecondOrder { m1: m, m2: m }),
            // Hairer's advice for costly Jacobians (ours is 2(N − F) right-hand sides): keep it
            // while the Newton iteration contracts by 0.1 (his default 0.001 re-evaluates it
            // after almost every step of a throw; measured in docs/thrower-flex.md).
            thet: 0.1,
            ..Radau5Options::with_tolerance(self.tolerance)
        }
    }
}

/// The integrator of the stick's equations of motion. Both share the events, the dense output,
/// the observers and the error semantics of gfi-ode; the landing of a throw agrees between them
/// to within the tolerance (`tests/stiff.rs`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Integrator {
    /// gfi-ode's Dormand–Prince 5(4) (explicit): the fastest at the paper's N = 3; its step is
    /// bounded by the stick's highest frequency, which grows like N², so its cost grows like
    /// N⁴ (N² steps of N² work).
    #[default]
    Dopri5,
    /// gfi-ode's Radau IIA of order 5 (implicit, Hairer's RADAU5) with a finite-difference
    /// Jacobian and the second-order structure: the step follows the motion, not the stiffest
    /// mode, so large N throws in practice. Its `tolerance` is Hairer's (internally
    /// 0.1·tol^(2/3)).
    Radau5,
}

/// Where [`Integrator::Radau5`] takes the Jacobian of the stick's equations of motion from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum JacobianKind {
    /// [`Chain::jacobian`]: the derivative of the inverse dynamics through the articulated-body
    /// recursion, O(N²) per Jacobian (ours; for the flying ball and the point ball seated at the
    /// tip, else finite differences).
    #[default]
    Analytic,
    /// Hairer's forward differences: 2(N − F) right-hand sides of O(N) per Jacobian, as
    /// `radau5.f` computes them.
    FiniteDifference,
}

/// The stick's equations of motion for one phase as gfi-ode's [`StiffSystem`]: the
/// right-hand side `rhs` and, when `analytic` and the chain covers the ball mode,
/// [`Chain::jacobian`] (else Radau5's finite differences).
struct ChainSystem<'a, const N: usize, B, R> {
    rhs: R,
    chain: &'a Chain<N>,
    base: &'a B,
    attached: bool,
    analytic: bool,
}

impl<const N: usize, const F: usize, B, R> StiffSystem<Free<N, F>> for ChainSystem<'_, N, B, R>
where
    B: BaseMotion,
    R: FnMut(f64, &Free<N, F>, &mut Free<N, F>),
{
    #[inline(always)]
    fn rhs(&mut self, t: f64, y: &Free<N, F>, dydt: &mut Free<N, F>) {
        (self.rhs)(t, y, dydt)
    }
    fn jacobian(&mut self, t: f64, y: &Free<N, F>, jac: &mut JacobianMut<'_>) -> bool {
        self.analytic
            && self.chain.jacobian(&self.base.state(t), &y.0, self.attached, jac.as_mut_slice())
    }
}

/// Where one integration phase ended.
struct PhaseOut {
    t: f64,
    reached_end: bool,
    h_next: f64,
}

/// One integration phase (ball seated, sliding, or in flight) from `t` to `t_end` with
/// `config`'s integrator, its work added to `stats`. The state is any of the phases' (the
/// stick's free angles and rates, with or without the sliding ball's ζ, ζ̇), laid out as
/// positions then velocities: Radau5 uses that second-order structure.
#[allow(clippy::too_many_arguments)]
fn solve_phase<S, Sys, O>(
    config: &FlexConfig,
    system: &mut Sys,
    t: f64,
    y: &mut S,
    t_end: f64,
    observer: &mut O,
    h_next: Option<f64>,
    phase: Phase,
    stats: &mut ThrowStats,
) -> Result<PhaseOut, FlexError>
where
    S: gfi_ode::MatrixState,
    Sys: StiffSystem<S>,
    O: Observer<S>,
{
    let fail = |source| FlexError::Integration { phase, t, source };
    match config.integrator {
        Integrator::Dopri5 => {
            let mut solver = Dopri5::new(config.dopri_options(h_next), y).map_err(fail)?;
            let mut rhs = |tt: f64, yy: &S, dy: &mut S| system.rhs(tt, yy, dy);
            let out = solver.solve(&mut rhs, t, y, t_end, observer).map_err(fail)?;
            add_stats(stats, &out.stats);
            Ok(PhaseOut { t: out.t, reached_end: out.reached_end, h_next: out.stats.h_next })
        }
        Integrator::Radau5 => {
            let m = y.dim() / 2;
            let mut solver = Radau5::new(config.radau_options(h_next, m), y).map_err(fail)?;
            let out = solver.solve(system, t, y, t_end, observer).map_err(fail)?;
            let s = &out.stats;
            stats.rhs_evals += s.rhs_evals;
            stats.accepted += s.naccpt;
            stats.rejected += s.nrejct;
            stats.jacobians += s.njac;
            stats.factorisations += s.ndec;
            stats.phases += 1;
            Ok(PhaseOut { t: out.t, reached_end: out.reached_end, h_next: s.h_next })
        }
    }
}

/// What happened to the ball.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum EventKind {
    /// The ball left the cup: the flat face (or a cup too shallow to hold it, depth ≤ ball
    /// radius) stopped pushing, F·n fell through 0; or, in a cup with walls, the sliding ball's
    /// centre rose over the rim.
    Release,
    /// A cup with walls: the base stopped pushing (F·n fell through 0) and the ball began to
    /// slide along the cup axis, held by the wall (ours).
    Lift,
    /// A cup with walls: the sliding ball came back down onto the base (ours).
    Reseat,
    /// The ball passed through the cup bottom within the rim.
    Recapture,
    /// The ball passed through the cup plane outside the rim.
    Miss,
}

/// One logged event.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ThrowEvent {
    /// What happened.
    pub kind: EventKind,
    /// When (s, schedule clock: the first setpoint starts at 0).
    pub t: f64,
}

/// The first [`EVENT_LOG`] events of a throw, in time order, in a fixed-size buffer (a throw
/// allocates nothing).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EventLog {
    items: [ThrowEvent; EVENT_LOG],
    len: u32,
}

impl Default for EventLog {
    fn default() -> Self {
        Self { items: [ThrowEvent { kind: EventKind::Release, t: 0.0 }; EVENT_LOG], len: 0 }
    }
}

impl EventLog {
    fn push(&mut self, kind: EventKind, t: f64) {
        if (self.len as usize) < EVENT_LOG {
            self.items[self.len as usize] = ThrowEvent { kind, t };
            self.len += 1;
        }
    }

    /// The logged events.
    pub fn as_slice(&self) -> &[ThrowEvent] {
        &self.items[..self.len as usize]
    }
}

/// The stick and the ball at one output time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShapeFrame {
    /// Time (s).
    pub t: f64,
    /// Node positions r₀ (the clamp) .. r_N (the cup) (m).
    pub nodes: Vec<[f64; 2]>,
    /// The ball's position (m).
    pub ball: [f64; 2],
    /// Whether the ball is in the cup.
    pub attached: bool,
}

/// The cup at one output time of a held-ball run ([`FlexThrower::held_ball`]): the ball kept in
/// the cup, release and recapture suppressed (the paper's §4.2 study of the release time).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HeldFrame {
    /// Time (s, schedule clock: the first setpoint starts at 0).
    pub t: f64,
    /// The ball's centre (m, throw plane): the cup's position r_N for the paper's point ball,
    /// r_N + r_b n for a ball of radius r_b seated in the cup.
    pub cup: [f64; 2],
    /// The ball's velocity (m/s), the cup's ṙ_N for the paper's point ball.
    pub velocity: [f64; 2],
    /// F·n (N): the cup's push on the ball along its axis; negative where the real cup would
    /// have to pull (the ball would have left it).
    pub normal_force: f64,
    /// Where the ball would land if released here with the cup's state (mm, the forward
    /// coordinate, as [`ThrowReport::landing_mm`]; closed-form flight, no drag).
    pub landing_mm: f64,
    /// When it would land (s).
    pub landing_time: f64,
}

/// Where a ball released at `p` (m) with velocity `v` (m/s) at time `t0` lands on the floor
/// y = 0 under gravity `g`, without drag: (forward coordinate x (m), landing time (s)). A ball
/// at or below the floor lands at once.
pub fn ballistic_landing(p: [f64; 2], v: [f64; 2], t0: f64, g: f64) -> ([f64; 2], f64) {
    ballistic_landing_at(p, v, t0, g, 0.0)
}

/// [`ballistic_landing`] of a ball of radius `floor` (m): it lands when its centre is `floor`
/// above the floor (the ball touches it).
pub fn ballistic_landing_at(
    p: [f64; 2],
    v: [f64; 2],
    t0: f64,
    g: f64,
    floor: f64,
) -> ([f64; 2], f64) {
    let f = Flight { p, v, t0, g, floor };
    let t = f.landing_time();
    (f.at(t).0, t)
}

/// Integrator work of one throw, summed over its phases.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ThrowStats {
    /// Right-hand-side evaluations by the integrator.
    pub rhs_evals: u64,
    /// Accepted steps.
    pub accepted: u64,
    /// Rejected steps (Hairer's NREJCT, summed).
    pub rejected: u64,
    /// Event-function evaluations that needed new work (cache misses).
    pub event_evals: u64,
    /// Times the integrator's stiffness test fired (in [`StiffnessMode::Warn`]).
    pub stiffness_warnings: u64,
    /// Jacobian evaluations ([`Integrator::Radau5`] only; each costs 2(N − F) right-hand sides,
    /// counted in `rhs_evals`).
    #[serde(default)]
    pub jacobians: u64,
    /// LU factorisations ([`Integrator::Radau5`] only).
    #[serde(default)]
    pub factorisations: u64,
    /// Integration phases (solves).
    pub phases: u32,
}

/// What one throw produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ThrowReport {
    /// Landing distance (mm): the forward coordinate of the landing point, from the robot's base
    /// axis along the throw (the arm's plane lies `lateral offset` to the side of the axis).
    pub landing_mm: f64,
    /// The full horizontal distance of the landing point from the base axis (mm),
    /// √(landing² + d₃²).
    pub landing_radial_mm: f64,
    /// Landing time (s).
    pub landing_time: f64,
    /// Releases (the ball leaving the cup).
    pub releases: u32,
    /// Lifts: a cup with walls, the ball rising off the base to slide along the axis (ours).
    #[serde(default)]
    pub lifts: u32,
    /// Reseats: a cup with walls, the sliding ball coming back onto the base (ours).
    #[serde(default)]
    pub reseats: u32,
    /// Recaptures.
    pub recaptures: u32,
    /// Passes through the cup plane outside the rim.
    pub misses: u32,
    /// Time of the first release (s).
    pub first_release_time: f64,
    /// Time of the final release, the one the ball lands from (s).
    pub final_release_time: f64,
    /// The last recapture's time (s), if any.
    pub last_recapture_time: Option<f64>,
    /// The ball's centre at the final release (m, throw plane): the cup's position for the
    /// paper's point ball on the flat face.
    pub release_position: [f64; 2],
    /// Ball velocity at the final release (m/s).
    pub release_velocity: [f64; 2],
    /// Whether the event cap stopped recapture.
    pub event_cap_hit: bool,
    /// The first [`EVENT_LOG`] events, in time order.
    pub events: EventLog,
    /// The largest tip deflection from the rigid stick's tip, over the accepted steps (m).
    pub max_tip_deflection: f64,
    /// The paper's effort: puma-rccl's discrete sum of squared joint accelerations of the
    /// executed schedule ((rad/s²)²).
    pub effort: f64,
    /// Setpoints changed by the clip policy.
    pub clipped_setpoints: u32,
    /// The Newton work of the initial sag.
    pub sag: SagStats,
    /// Integrator statistics.
    pub stats: ThrowStats,
    /// The stick's shape every `output_interval` (when recording).
    pub shape: Vec<ShapeFrame>,
}

/// The ball in flight: closed-form ballistics from (p, v) at t0; it lands when its centre is
/// at the height `floor` (the ball's radius; 0 for the paper's point ball).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Flight {
    p: [f64; 2],
    v: [f64; 2],
    t0: f64,
    g: f64,
    floor: f64,
}

impl Flight {
    #[inline(always)]
    fn at(&self, t: f64) -> ([f64; 2], [f64; 2]) {
        let s = t - self.t0;
        (
            [self.p[0] + self.v[0] * s, self.p[1] + self.v[1] * s - 0.5 * self.g * s * s],
            [self.v[0], self.v[1] - self.g * s],
        )
    }

    /// When the ball's centre reaches y = floor.
    fn landing_time(&self) -> f64 {
        let height = self.p[1] - self.floor;
        if height <= 0.0 {
            return self.t0;
        }
        let vy = self.v[1];
        self.t0 + (vy + (vy * vy + 2.0 * self.g * height).sqrt()) / self.g
    }
}

/// The last right-hand-side evaluation, for reuse by the observers at the step end.
#[derive(Debug, Clone, Copy)]
struct LastEval<const N: usize> {
    t: f64,
    y: ChainState<N>,
    base: BaseState,
    normal_force: f64,
    cos: [f64; N],
    sin: [f64; N],
}

struct Cache<const N: usize>(Cell<Option<LastEval<N>>>);

impl<const N: usize> Cache<N> {
    #[inline(always)]
    fn hit(&self, t: f64, y: &ChainState<N>) -> Option<LastEval<N>> {
        use gfi_ode::State;
        self.0.get().filter(|e| e.t == t && e.y.as_slice() == y.as_slice())
    }
}

/// The clamp's states at the last [`ClampCache::SLOTS`] times a right-hand side asked for:
/// Dormand–Prince's last two stages share their time, and Radau5's three stages cycle through
/// the same three times in every Newton iteration (a one-entry cache missed on every call).
/// [`BaseMotion::state`] is a pure function of t, so a hit gives the same bits.
#[derive(Debug, Clone, Copy)]
struct ClampCache {
    t: [f64; ClampCache::SLOTS],
    state: [BaseState; ClampCache::SLOTS],
    next: usize,
}

impl ClampCache {
    /// Radau5's three stage times and the step's end (its error estimate, the next step).
    const SLOTS: usize = 4;

    fn new() -> Self {
        Self { t: [f64::NAN; Self::SLOTS], state: [BaseState::nan(); Self::SLOTS], next: 0 }
    }

    #[inline(always)]
    fn state<B: BaseMotion>(&mut self, base: &B, t: f64) -> BaseState {
        for i in 0..Self::SLOTS {
            if self.t[i] == t {
                return self.state[i];
            }
        }
        let s = base.state(t);
        let i = self.next;
        self.t[i] = t;
        self.state[i] = s;
        self.next = (i + 1) % Self::SLOTS;
        s
    }
}

/// The integrated state with the first free segment `F` a constant: the same numbers as a
/// [`ChainState`], shown to the integrator as a slice of the constant length 2(N − F), so its
/// loops unroll (`F` = 1 for variant P, 0 otherwise; chosen once per throw).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Free<const N: usize, const F: usize>(ChainState<N>);

impl<const N: usize, const F: usize> gfi_ode::State for Free<N, F> {
    #[inline(always)]
    fn as_slice(&self) -> &[f64] {
        self.0.tail(2 * F)
    }
    #[inline(always)]
    fn as_mut_slice(&mut self) -> &mut [f64] {
        self.0.tail_mut(2 * F)
    }
}

/// Radau5's matrices for the free state: allocated once per phase, when the solver is built
/// (their size 2(N − F) is not a constant the type system can name).
impl<const N: usize, const F: usize> gfi_ode::MatrixState for Free<N, F> {
    type Matrix = Vec<f64>;
    type Pivots = Vec<usize>;
    fn zero_matrix(&self) -> Vec<f64> {
        let n = 2 * (N - F);
        vec![0.0; n * n]
    }
    fn zero_pivots(&self) -> Vec<usize> {
        vec![0; 2 * (N - F)]
    }
}

/// The integrated state while the ball slides ([`SlideState`]) with the first free segment
/// `F` a constant: a slice of the constant length 2(N − F) + 2.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Slide<const N: usize, const F: usize>(SlideState<N>);

impl<const N: usize, const F: usize> gfi_ode::State for Slide<N, F> {
    #[inline(always)]
    fn as_slice(&self) -> &[f64] {
        self.0.head(2 * (N - F) + 2)
    }
    #[inline(always)]
    fn as_mut_slice(&mut self) -> &mut [f64] {
        self.0.head_mut(2 * (N - F) + 2)
    }
}

/// Radau5's matrices for the sliding state, allocated once per phase.
impl<const N: usize, const F: usize> gfi_ode::MatrixState for Slide<N, F> {
    type Matrix = Vec<f64>;
    type Pivots = Vec<usize>;
    fn zero_matrix(&self) -> Vec<f64> {
        let n = 2 * (N - F) + 2;
        vec![0.0; n * n]
    }
    fn zero_pivots(&self) -> Vec<usize> {
        vec![0; 2 * (N - F) + 2]
    }
}

/// What the observers need of a phase's state: the stick's part, and the sliding ball's ζ, ζ̇.
trait PhaseState<const N: usize>: gfi_ode::MatrixState + Copy {
    /// The stick's angles and rates.
    fn stick(&self) -> ChainState<N>;
    /// ζ and ζ̇ of a sliding ball (`None`: seated or flying).
    fn slide(&self) -> Option<(f64, f64)>;
}

impl<const N: usize, const F: usize> PhaseState<N> for Free<N, F> {
    #[inline(always)]
    fn stick(&self) -> ChainState<N> {
        self.0
    }
    #[inline(always)]
    fn slide(&self) -> Option<(f64, f64)> {
        None
    }
}

impl<const N: usize, const F: usize> PhaseState<N> for Slide<N, F> {
    #[inline(always)]
    fn stick(&self) -> ChainState<N> {
        self.0.chain_state()
    }
    #[inline(always)]
    fn slide(&self) -> Option<(f64, f64)> {
        Some((self.0.zeta(), self.0.zeta_dot()))
    }
}

/// How a sliding phase ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum SlideEnd {
    /// The ball's centre rose over the rim: it leaves the cup.
    OverRim,
    /// The ball came back onto the base.
    Reseat,
}

/// The sliding ball's events, on its height s = ζ − r_b above the base: g₀ = s − gap (rising:
/// arm the reseat), g₁ = s (falling: reseat when armed), g₂ = s + gap (falling: reseat when
/// fresh, so a ball that never rises by the gap cannot pass through the base), g₃ = s − (d − r_b)
/// (rising: over the rim).
struct SlideEvents {
    offset: f64,
    gap: f64,
    travel: f64,
    state: Arming,
    end: Option<SlideEnd>,
}

impl<const N: usize, const F: usize> EventFunctions<Slide<N, F>, 4> for SlideEvents {
    #[inline]
    fn eval(&mut self, _t: f64, y: &Slide<N, F>, g: &mut [f64; 4]) {
        let h = y.0.zeta() - self.offset;
        *g = [h - self.gap, h, h + self.gap, h - self.travel];
    }
    fn on_event(&mut self, index: usize, _t: f64, _y: &Slide<N, F>) -> EventAction {
        match (index, self.state) {
            (0, _) => {
                self.state = Arming::Armed;
                EventAction::Continue
            }
            (1, Arming::Armed) | (2, Arming::Fresh) => {
                self.end = Some(SlideEnd::Reseat);
                EventAction::Stop
            }
            (3, _) => {
                self.end = Some(SlideEnd::OverRim);
                EventAction::Stop
            }
            _ => EventAction::Continue,
        }
    }
}

/// Release: F·n falls through zero.
struct ReleaseEvent<'a, const N: usize, B> {
    chain: &'a Chain<N>,
    base: &'a B,
    cache: &'a Cache<N>,
    evals: u64,
}

impl<const N: usize, const F: usize, B: BaseMotion> EventFunctions<Free<N, F>, 1>
    for ReleaseEvent<'_, N, B>
{
    #[inline]
    fn eval(&mut self, t: f64, y: &Free<N, F>, g: &mut [f64; 1]) {
        let y = &y.0;
        g[0] = match self.cache.hit(t, y) {
            Some(e) => e.normal_force,
            None => {
                self.evals += 1;
                self.chain.evaluate(&self.base.state(t), y, true).normal_force
            }
        };
    }
    fn on_event(&mut self, _index: usize, _t: f64, _y: &Free<N, F>) -> EventAction {
        EventAction::Stop
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Arming {
    /// Just released: the ball has not yet left the cup plane by the gap.
    Fresh,
    /// The ball was above the gap: a pass through the plane within the rim is a recapture.
    Armed,
    /// The last pass was outside the rim: wait until the ball is above the gap again.
    Missed,
}

/// Recapture: g₀ = d·n − gap (rising: arm), g₁ = d·n (falling: recapture or miss when armed),
/// g₂ = d·n + gap (falling: recapture or miss when fresh), with d·n measured from the entry
/// level (the rim of a cup with walls, the seat of the ball's centre otherwise), g₃ = min(t − t_rest, clearance)
/// (rising: the ball is clear for good; only with `stop_when_clear`).
struct RecaptureEvents<'a, const N: usize, B> {
    chain: &'a Chain<N>,
    base: &'a B,
    cache: &'a Cache<N>,
    flight: Flight,
    gap: f64,
    radius: f64,
    /// The height of the ball's centre above the cup's base at which it enters the cup (the
    /// rim, or the seat; 0 for the paper's point ball on the flat face).
    level: f64,
    state: Arming,
    misses: u32,
    miss_times: [f64; 4],
    recaptured: bool,
    clear: bool,
    reach: f64,
    rest_from: f64,
    evals: u64,
}

/// How far the ball is beyond the stick's reach, ahead of the clamp in the direction it
/// moves horizontally: (x_b − x₀)·sign(v_x) − reach (negative when it could still come back).
#[inline(always)]
fn clearance(flight: &Flight, base: &BaseState, t: f64, reach: f64) -> f64 {
    let (b, v) = flight.at(t);
    let dir = if v[0] > 0.0 {
        1.0
    } else if v[0] < 0.0 {
        -1.0
    } else {
        return -reach;
    };
    (b[0] - base.r[0]) * dir - reach
}

impl<const N: usize, B: BaseMotion> RecaptureEvents<'_, N, B> {
    /// d·n, d·t and g₃ at (t, y).
    #[inline(always)]
    fn offsets(&mut self, t: f64, y: &ChainState<N>) -> (f64, f64, f64) {
        let (base, tip, n, tang) = match self.cache.hit(t, y) {
            Some(e) => {
                let (tip, _) = self.chain.tip_with_trig(&e.base, y, &e.cos, &e.sin);
                let (n, tang) = self.chain.cup_frame_with_trig(e.cos[N - 1], e.sin[N - 1]);
                (e.base, tip, n, tang)
            }
            None => {
                self.evals += 1;
                let base = self.base.state(t);
                let (tip, _, theta_n) = self.chain.tip(&base, y);
                let (n, tang) = self.chain.cup_frame(theta_n);
                (base, tip, n, tang)
            }
        };
        let (b, _) = self.flight.at(t);
        let d = [b[0] - tip[0], b[1] - tip[1]];
        let g3 = (t - self.rest_from).min(clearance(&self.flight, &base, t, self.reach));
        (d[0] * n[0] + d[1] * n[1] - self.level, d[0] * tang[0] + d[1] * tang[1], g3)
    }

    fn pass(&mut self, t: f64, y: &ChainState<N>) -> EventAction {
        let (_, dt, _) = self.offsets(t, y);
        if dt.abs() < self.radius {
            self.recaptured = true;
            EventAction::Stop
        } else {
            if (self.misses as usize) < self.miss_times.len() {
                self.miss_times[self.misses as usize] = t;
            }
            self.misses += 1;
            self.state = Arming::Missed;
            EventAction::Continue
        }
    }
}

impl<const N: usize, const F: usize, B: BaseMotion> EventFunctions<Free<N, F>, 4>
    for RecaptureEvents<'_, N, B>
{
    #[inline]
    fn eval(&mut self, t: f64, y: &Free<N, F>, g: &mut [f64; 4]) {
        let (dn, _, g3) = self.offsets(t, &y.0);
        *g = [dn - self.gap, dn, dn + self.gap, g3];
    }
    fn on_event(&mut self, index: usize, t: f64, y: &Free<N, F>) -> EventAction {
        let y = &y.0;
        match (index, self.state) {
            (0, _) => {
                self.state = Arming::Armed;
                EventAction::Continue
            }
            (1, Arming::Armed) | (2, Arming::Fresh) => self.pass(t, y),
            (3, _) => {
                self.clear = true;
                EventAction::Stop
            }
            _ => EventAction::Continue,
        }
    }
}

/// Tracks the largest tip deflection at step ends and records shapes at output times.
struct Tracker<'a, const N: usize, S, B> {
    chain: &'a Chain<N>,
    base: &'a B,
    cache: &'a Cache<N>,
    max_deflection: f64,
    flight: Option<Flight>,
    record: Option<&'a mut Vec<ShapeFrame>>,
    out_times: &'a [f64],
    next_out: usize,
    scratch: S,
    evals: u64,
}

impl<const N: usize, S: PhaseState<N>, B: BaseMotion> Tracker<'_, N, S, B> {
    fn frame(&mut self, t: f64, y: &S) {
        let base = self.base.state(t);
        let stick = y.stick();
        let nodes = self.chain.nodes(&base, &stick);
        let (ball, attached) = match (self.flight, y.slide()) {
            (Some(f), _) => (f.at(t).0, false),
            (None, Some((zeta, zeta_dot))) => {
                (self.chain.ball_point(&base, &stick, zeta, zeta_dot).0, true)
            }
            (None, None) if self.chain.ball_offset() == 0.0 => (nodes[N], true),
            (None, None) => {
                (self.chain.ball_point(&base, &stick, self.chain.ball_offset(), 0.0).0, true)
            }
        };
        if let Some(rec) = self.record.as_deref_mut() {
            rec.push(ShapeFrame { t, nodes, ball, attached });
        }
    }
}

impl<const N: usize, S: PhaseState<N>, B: BaseMotion> Observer<S> for Tracker<'_, N, S, B> {
    fn wants_dense(&self) -> bool {
        self.record.is_some()
    }
    fn start(&mut self, t0: f64, y0: &S) -> Control {
        if self.record.is_some() {
            while self.next_out < self.out_times.len() && self.out_times[self.next_out] <= t0 {
                if self.out_times[self.next_out] == t0 {
                    self.frame(t0, y0);
                }
                self.next_out += 1;
            }
        }
        Control::Continue
    }
    fn step(&mut self, step: &Step<'_, S>) -> Control {
        let mut yf = self.scratch;
        if step.state_at(step.t, &mut yf) {
            let y = yf.stick();
            let d = match self.cache.hit(step.t, &y) {
                Some(e) => {
                    let (p, _) = self.chain.tip_with_trig(&e.base, &y, &e.cos, &e.sin);
                    self.chain.deflection_of(&e.base, p)
                }
                None => {
                    self.evals += 1;
                    self.chain.tip_deflection(&self.base.state(step.t), &y)
                }
            };
            if d > self.max_deflection {
                self.max_deflection = d;
            }
        }
        if self.record.is_some() {
            while self.next_out < self.out_times.len() && self.out_times[self.next_out] <= step.t {
                let t = self.out_times[self.next_out];
                let mut s = self.scratch;
                if step.state_at(t, &mut s) {
                    self.frame(t, &s);
                }
                self.next_out += 1;
            }
        }
        Control::Continue
    }
}

/// The flexible thrower for N segments (N = 3 for the paper's model): a PUMA 760 driving the
/// stick through joints 3 and 5. Holds its workspace (the schedule is reused), so a throw
/// allocates nothing; clone one per thread for parallel throws.
#[derive(Debug, Clone)]
pub struct FlexThrower<const N: usize> {
    config: FlexConfig,
    spec: ChainSpec,
    chain: Chain<N>,
    arm: Arm<6>,
    limits: JointLimits,
    base: PumaBase,
    sag: Sag<N>,
    y0: ChainState<N>,
    start_normal_force: f64,
    out_times: Vec<f64>,
    bounds: gfi_core::ActionBounds,
}

impl<const N: usize> FlexThrower<N> {
    /// Builds a thrower: checks `config`, resolves the dissipation, finds the static sag at the
    /// start pose (gfi-ode's Newton with load continuation) and checks that the cup face holds
    /// the ball there.
    pub fn new(config: FlexConfig) -> Result<Self, FlexError> {
        config.validate()?;
        if config.stick.segments != N {
            return Err(FlexError::InvalidSegments {
                segments: config.stick.segments,
                reason: "the thrower is built for another N",
            });
        }
        let spec = ChainSpec::new(config.stick, config.ball_mass, config.gravity)?;
        let chain =
            Chain::<N>::new(&spec, config.cup.face)?.with_ball_offset(config.cup.ball_radius)?;
        let arm = puma760();
        let start = [config.arm.q3, config.arm.q5];
        let mut limits = JointLimits::of_arm(&arm, &[2, 4])?;
        limits.v_max = config.velocity_limits.to_vec();
        if let Some([lo, hi]) = config.travel_window {
            for j in 0..2 {
                limits.q_min[j] = limits.q_min[j].max(start[j] + lo);
                limits.q_max[j] = limits.q_max[j].min(start[j] + hi);
            }
        }
        let mut schedule = VelocitySchedule::new(
            &start,
            &[0.0; ACTION_DIM],
            STEPS,
            config.step_time,
            config.interpolation,
        )?;
        // The start posture must lie within the limits (a zero command moves nothing).
        schedule.enforce_limits_counted(&limits, LimitPolicy::Reject).map_err(limit_error)?;
        let base = PumaBase::new(&arm, config.arm, schedule)?;
        let rest = base.state(base.span().0);
        let problem = SagProblem {
            segments: N,
            variant: config.stick.variant,
            length: config.stick.length,
            ei: config.stick.ei,
            weight_per_length: config.stick.mu * config.gravity,
            tip_load: config.ball_mass * config.gravity,
            clamp_angle: rest.phi,
            clamp_factor: config.stick.clamp_spring_factor(),
            rest_curvature: config.stick.rest_curvature,
            tip_arm: config.cup.face.sign() * config.cup.ball_radius,
        };
        let sag = problem.solve::<N>(&gfi_ode::NewtonOptions::default())?;
        let y0 = ChainState::new(spec.first(), &sag.theta, &[0.0; N]);
        let start_normal_force = chain.evaluate(&rest, &y0, true).normal_force;
        if start_normal_force.is_nan() || start_normal_force <= 0.0 {
            return Err(FlexError::CupCannotHold {
                face: config.cup.face,
                normal_force: start_normal_force,
            });
        }
        let (t0, _) = base.span();
        let count = (config.horizon / config.output_interval).floor() as usize;
        let out_times = (0..=count).map(|k| t0 + k as f64 * config.output_interval).collect();
        let bounds = crate::plant::bounds_of(config.velocity_limits)?;
        Ok(Self {
            config,
            spec,
            chain,
            arm,
            limits,
            base,
            sag,
            y0,
            start_normal_force,
            out_times,
            bounds,
        })
    }

    /// The action bounds: ±the velocity limit of each joint on its six setpoints (the plant's
    /// bounds).
    pub fn action_bounds(&self) -> &gfi_core::ActionBounds {
        &self.bounds
    }

    /// The configuration.
    pub fn config(&self) -> &FlexConfig {
        &self.config
    }

    /// The chain specification (with the resolved dissipation coefficient).
    pub fn spec(&self) -> &ChainSpec {
        &self.spec
    }

    /// The fixed-size equations of motion.
    pub fn chain(&self) -> &Chain<N> {
        &self.chain
    }

    /// The arm model (puma-rccl's PUMA 760).
    pub fn arm(&self) -> &Arm<6> {
        &self.arm
    }

    /// The limits of joints 3 and 5 in force (velocity limits and the travel window).
    pub fn limits(&self) -> &JointLimits {
        &self.limits
    }

    /// The static sag at the start pose.
    pub fn sag(&self) -> &Sag<N> {
        &self.sag
    }

    /// The initial state (the sag, at rest).
    pub fn initial_state(&self) -> ChainState<N> {
        self.y0
    }

    /// F·n at the start (N): the cup's push on the ball at rest.
    pub fn start_normal_force(&self) -> f64 {
        self.start_normal_force
    }

    /// The clamp motion of the last throw (or of the zero command before any).
    pub fn base(&self) -> &PumaBase {
        &self.base
    }

    /// Runs the throw's event logic (attached phase, release, flight, recapture, landing) on
    /// another clamp motion, from the state `y0` over `[t0, t1]`: for studies and tests (a
    /// clamp at rest keeps the ball; a free fall unloads the cup). No shapes are recorded.
    pub fn simulate_on<B: BaseMotion>(
        &self,
        base: &B,
        y0: ChainState<N>,
        t0: f64,
        t1: f64,
    ) -> Result<ThrowReport, FlexError> {
        finite("start time", t0)?;
        finite("end time", t1)?;
        simulate(&self.config, &self.chain, base, y0, (t0, t1), &[], None)
    }

    /// The joint-3/joint-5 schedule of `action` after the limit policy, and how many setpoints
    /// the clip policy changed (allocates a new schedule; the throw itself reuses its own).
    pub fn schedule(
        &self,
        action: &[f64; ACTION_DIM],
    ) -> Result<(VelocitySchedule, usize), FlexError> {
        check_action(action)?;
        let mut s = self.base.schedule().clone();
        s.set_setpoints(action)?;
        let clipped = s
            .enforce_limits_counted(&self.limits, self.config.limit_policy)
            .map_err(limit_error)?;
        Ok((s, clipped))
    }

    /// The first `count` natural frequencies (Hz) of the stick about its static sag at the
    /// start pose, with the ball in the cup and the gravity stiffness (faer's generalized
    /// symmetric eigensolver, [`crate::linear::modes`]).
    pub fn frequencies(&self, count: usize) -> Result<Vec<f64>, FlexError> {
        let modes = crate::linear::modes(&self.spec, &self.sag.theta, true, true)?;
        Ok(modes.omega.iter().take(count).map(|w| w / std::f64::consts::TAU).collect())
    }

    /// The paper's effort of `action`: puma-rccl's discrete sum of squared joint accelerations,
    /// of the schedule the throw would execute.
    pub fn effort(&self, action: &[f64; ACTION_DIM]) -> Result<f64, FlexError> {
        Ok(self.schedule(action)?.0.discrete_effort())
    }

    /// One throw of `action` (joint-major: joint 3 × 6, joint 5 × 6, rad/s). Allocates nothing
    /// unless shapes are recorded (and except for the error values of a failed throw).
    pub fn throw(&mut self, action: &[f64; ACTION_DIM]) -> Result<ThrowReport, FlexError> {
        check_action(action)?;
        let schedule = self.base.schedule_mut();
        schedule.set_setpoints(action)?;
        let limited = schedule.enforce_limits_counted(&self.limits, self.config.limit_policy);
        // Keep the prepared clamp motion in step with the schedule, also for a refused command.
        self.base.refresh();
        let clipped = limited.map_err(limit_error)?;
        let effort = self.base.schedule().discrete_effort();
        let mut shape = Vec::new();
        let span = (self.base.span().0, self.base.span().0 + self.config.horizon);
        let mut report = simulate(
            &self.config,
            &self.chain,
            &self.base,
            self.y0,
            span,
            &self.out_times,
            if self.config.record_shape { Some(&mut shape) } else { None },
        )?;
        report.effort = effort;
        report.clipped_setpoints = clipped as u32;
        report.sag = self.sag.stats;
        report.landing_radial_mm = {
            let d3 = 1000.0 * self.base.lateral_offset();
            (report.landing_mm * report.landing_mm + d3 * d3).sqrt()
        };
        report.shape = shape;
        Ok(report)
    }
}

impl<const N: usize> FlexThrower<N> {
    /// The paper's max-throw study (§4.2): `action` executed with release and recapture
    /// suppressed — the ball rides in the cup for the whole horizon — and, at every output
    /// time (the `output_interval` grid from the start of the motion over the horizon), the
    /// cup's state and the ballistic landing of a release there. The paper "calculated the
    /// ballistic trajectory for release at the end of each time step and saved the longest".
    /// Allocates the frames; the limit policy applies as in [`FlexThrower::throw`].
    pub fn held_ball(&mut self, action: &[f64; ACTION_DIM]) -> Result<Vec<HeldFrame>, FlexError> {
        let times = std::mem::take(&mut self.out_times);
        let out = self.held_ball_at(action, &times);
        self.out_times = times;
        out
    }

    /// [`FlexThrower::held_ball`] at the given times (s, schedule clock; non-decreasing,
    /// within the motion's start and the horizon).
    pub fn held_ball_at(
        &mut self,
        action: &[f64; ACTION_DIM],
        times: &[f64],
    ) -> Result<Vec<HeldFrame>, FlexError> {
        check_action(action)?;
        let span = (self.base.span().0, self.base.span().0 + self.config.horizon);
        let mut prev = span.0;
        for &t in times {
            if !(t.is_finite() && t >= prev && t <= span.1) {
                return Err(FlexError::InvalidParameter {
                    name: "held-ball time",
                    value: t,
                    reason: "times must be finite, non-decreasing and within the horizon",
                });
            }
            prev = t;
        }
        let schedule = self.base.schedule_mut();
        schedule.set_setpoints(action)?;
        let limited = schedule.enforce_limits_counted(&self.limits, self.config.limit_policy);
        self.base.refresh();
        limited.map_err(limit_error)?;
        let end = times.last().copied().unwrap_or(span.0);
        if self.chain.first() == 1 {
            held::<N, 1, _>(
                &self.config,
                &self.chain,
                &self.base,
                Free(self.y0),
                span.0,
                end,
                times,
            )
        } else {
            held::<N, 0, _>(
                &self.config,
                &self.chain,
                &self.base,
                Free(self.y0),
                span.0,
                end,
                times,
            )
        }
    }
}

/// Records the cup at the requested times of a held-ball run.
struct HeldRecorder<'a, const N: usize, const F: usize, B> {
    chain: &'a Chain<N>,
    base: &'a B,
    gravity: f64,
    times: &'a [f64],
    next: usize,
    frames: Vec<HeldFrame>,
    scratch: Free<N, F>,
}

impl<const N: usize, const F: usize, B: BaseMotion> HeldRecorder<'_, N, F, B> {
    fn record(&mut self, t: f64, y: &ChainState<N>) {
        let b = self.base.state(t);
        let offset = self.chain.ball_offset();
        let (cup, velocity) = self.chain.ball_point(&b, y, offset, 0.0);
        let normal_force = self.chain.evaluate(&b, y, true).normal_force;
        let (landing, landing_time) = ballistic_landing_at(cup, velocity, t, self.gravity, offset);
        self.frames.push(HeldFrame {
            t,
            cup,
            velocity,
            normal_force,
            landing_mm: 1000.0 * landing[0],
            landing_time,
        });
    }
}

impl<const N: usize, const F: usize, B: BaseMotion> Observer<Free<N, F>>
    for HeldRecorder<'_, N, F, B>
{
    fn wants_dense(&self) -> bool {
        true
    }
    fn start(&mut self, t0: f64, y0: &Free<N, F>) -> Control {
        while self.next < self.times.len() && self.times[self.next] <= t0 {
            self.record(self.times[self.next], &y0.0);
            self.next += 1;
        }
        Control::Continue
    }
    fn step(&mut self, step: &Step<'_, Free<N, F>>) -> Control {
        while self.next < self.times.len() && self.times[self.next] <= step.t {
            let t = self.times[self.next];
            let mut s = self.scratch;
            if step.state_at(t, &mut s) {
                self.record(t, &s.0);
            }
            self.next += 1;
        }
        Control::Continue
    }
}

/// The held-ball integration: the ball attached throughout, from the rest state `y0` at `t0`
/// to `t1`, recording the cup at `times`.
fn held<const N: usize, const F: usize, B: BaseMotion>(
    config: &FlexConfig,
    chain: &Chain<N>,
    base: &B,
    y0: Free<N, F>,
    t0: f64,
    t1: f64,
    times: &[f64],
) -> Result<Vec<HeldFrame>, FlexError> {
    let mut recorder = HeldRecorder {
        chain,
        base,
        gravity: config.gravity,
        times,
        next: 0,
        frames: Vec::with_capacity(times.len()),
        scratch: y0,
    };
    let mut y = y0;
    if t1 > t0 {
        let mut clamp = ClampCache::new();
        let rhs = |tt: f64, yy: &Free<N, F>, dy: &mut Free<N, F>| {
            chain.rhs(&clamp.state(base, tt), &yy.0, &mut dy.0, true);
        };
        let analytic = config.jacobian == JacobianKind::Analytic;
        let mut system = ChainSystem { rhs, chain, base, attached: true, analytic };
        let mut stats = ThrowStats::default();
        solve_phase(
            config,
            &mut system,
            t0,
            &mut y,
            t1,
            &mut recorder,
            None,
            Phase::Attached,
            &mut stats,
        )?;
    } else {
        recorder.start(t0, &y);
    }
    Ok(recorder.frames)
}

/// Names the PUMA joint of a limit error of the two-joint schedule.
fn limit_error(e: puma_rccl::PumaError) -> FlexError {
    use puma_rccl::PumaError as P;
    match e {
        P::VelocityLimit { joint, .. } | P::PositionLimit { joint, .. } => {
            FlexError::JointLimit { puma_joint: if joint == 0 { 3 } else { 5 }, source: e }
        }
        other => FlexError::Puma(other),
    }
}

fn check_action(action: &[f64; ACTION_DIM]) -> Result<(), FlexError> {
    match action.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(FlexError::NonFinite { what: "action", index, value: action[index] }),
        None => Ok(()),
    }
}

/// Where an attached or flying solve ended.
enum PhaseEnd {
    /// The event (release, or recapture) at this time; the state is there.
    Event(f64),
    /// The end time was reached without the event.
    End,
}

/// Runs the event loop of one throw on `[t_start, t_end]` from the rest state `y0` under the
/// clamp motion `base`.
pub(crate) fn simulate<const N: usize, B: BaseMotion>(
    config: &FlexConfig,
    chain: &Chain<N>,
    base: &B,
    y0: ChainState<N>,
    span: (f64, f64),
    out_times: &[f64],
    record: Option<&mut Vec<ShapeFrame>>,
) -> Result<ThrowReport, FlexError> {
    if y0.first() != chain.first() {
        return Err(FlexError::DimensionMismatch {
            what: "first free segment of the state",
            expected: chain.first(),
            got: y0.first(),
        });
    }
    if chain.first() == 1 {
        simulate_with::<N, 1, B>(config, chain, base, Free(y0), span, out_times, record)
    } else {
        simulate_with::<N, 0, B>(config, chain, base, Free(y0), span, out_times, record)
    }
}

/// [`simulate`] with the first free segment a constant.
///
/// The ball is seated (`sliding` is `None`), slides along the cup axis (a cup with walls:
/// `sliding` holds its ζ, ζ̇ at the start of the phase), or flies; for the paper's flat face
/// (depth 0, a point ball) it is never sliding and the loop is the paper's.
fn simulate_with<const N: usize, const F: usize, B: BaseMotion>(
    config: &FlexConfig,
    chain: &Chain<N>,
    base: &B,
    y0: Free<N, F>,
    (t_start, t_end): (f64, f64),
    out_times: &[f64],
    mut record: Option<&mut Vec<ShapeFrame>>,
) -> Result<ThrowReport, FlexError> {
    let cup = &config.cup;
    let cache = Cache::<N>(Cell::new(None));
    let mut stats = ThrowStats::default();
    let mut y = y0;
    let mut t = t_start;
    let mut h_next: Option<f64> = None;
    let mut max_deflection = 0.0_f64;
    let mut next_out = 0usize;
    let mut log = EventLog::default();
    let (mut releases, mut recaptures, mut misses) = (0u32, 0u32, 0u32);
    let (mut lifts, mut reseats) = (0u32, 0u32);
    let mut first_release = f64::NAN;
    let mut last_recapture = None;
    let mut cap_hit = false;
    let mut flight;
    // The cup with walls (ours): the seated ball's centre r_b above the base, the height it can
    // rise by before its centre passes the rim (0: it is released at once, as from the flat
    // face), and the level at which its centre enters or leaves the cup.
    let offset = chain.ball_offset();
    let travel = cup.slide_travel();
    let level = cup.entry_level();
    let mut sliding: Option<(f64, f64)> = None;
    let reach = chain.spec().stick.length + cup.radius + level;
    let analytic = config.jacobian == JacobianKind::Analytic;
    let rest_from = match (config.stop_when_clear, base.at_rest_from()) {
        (true, Some(t)) => t,
        _ => f64::INFINITY,
    };
    loop {
        let (p, v);
        if let Some((zeta0, zeta_dot0)) = sliding.take() {
            // ---- The ball slides along the cup axis, held by the wall, until its centre
            // rises over the rim or it comes back onto the base. ----
            let mut ys = Slide::<N, F>(SlideState::new(&y.0, zeta0, zeta_dot0));
            let end = if zeta0 - offset >= travel && zeta_dot0 >= 0.0 {
                // It enters at the rim moving outwards: it leaves again at once.
                SlideEnd::OverRim
            } else {
                let mut clamp = ClampCache::new();
                let mut system = |tt: f64, yy: &Slide<N, F>, dy: &mut Slide<N, F>| {
                    chain.rhs_sliding(&clamp.state(base, tt), &yy.0, &mut dy.0);
                };
                let events_fn = SlideEvents {
                    offset,
                    gap: cup.arming_gap,
                    travel,
                    state: if zeta0 - offset > cup.arming_gap {
                        Arming::Armed
                    } else {
                        Arming::Fresh
                    },
                    end: None,
                };
                let dirs =
                    [Direction::Rising, Direction::Falling, Direction::Falling, Direction::Rising];
                let locator =
                    EventLocator::new(events_fn, dirs, config.event_tolerance, &ys).map_err(
                        |source| FlexError::Integration { phase: Phase::Sliding, t, source },
                    )?;
                let tracker = Tracker {
                    chain,
                    base,
                    cache: &cache,
                    max_deflection,
                    flight: None,
                    record: record.as_deref_mut(),
                    out_times,
                    next_out,
                    scratch: ys,
                    evals: 0,
                };
                let mut observers = (locator, tracker);
                let out = solve_phase(
                    config,
                    &mut system,
                    t,
                    &mut ys,
                    t_end,
                    &mut observers,
                    h_next,
                    Phase::Sliding,
                    &mut stats,
                )?;
                let (locator, tracker) = observers;
                max_deflection = tracker.max_deflection;
                next_out = tracker.next_out;
                stats.event_evals += tracker.evals;
                h_next = Some(out.h_next);
                let ended = locator.into_functions().end;
                match ended {
                    Some(e) if !out.reached_end => {
                        t = out.t;
                        e
                    }
                    _ => {
                        return Err(FlexError::NeverReleased {
                            horizon: t_end - t_start,
                            releases,
                        });
                    }
                }
            };
            y = Free(ys.0.chain_state());
            let (zeta, zeta_dot) = (ys.0.zeta(), ys.0.zeta_dot());
            match end {
                SlideEnd::Reseat => {
                    reseats += 1;
                    log.push(EventKind::Reseat, t);
                    if cup.recapture == RecaptureRule::Plastic {
                        let b = base.state(t);
                        let (_, ball_v) = chain.ball_point(&b, &y.0, zeta, zeta_dot);
                        let into = BallMode::Seated { zeta: offset };
                        y = Free(chain.plastic_impact_into(&b, &y.0, ball_v, into)?.0);
                    }
                    // The paper's rule: the ball takes the cup's state, the stick feels nothing.
                    continue;
                }
                SlideEnd::OverRim => {
                    (p, v) = chain.ball_point(&base.state(t), &y.0, zeta, zeta_dot);
                }
            }
        } else {
            // ---- The ball rides in the cup until F·n falls through 0. ----
            let fn_now = chain.evaluate(&base.state(t), &y.0, true).normal_force;
            stats.event_evals += 1;
            if fn_now > 0.0 {
                let mut clamp = ClampCache::new();
                let rhs = |tt: f64, yy: &Free<N, F>, dy: &mut Free<N, F>| {
                    let b = clamp.state(base, tt);
                    let e = chain.rhs(&b, &yy.0, &mut dy.0, true);
                    cache.0.set(Some(LastEval {
                        t: tt,
                        y: yy.0,
                        base: b,
                        normal_force: e.normal_force,
                        cos: e.cos,
                        sin: e.sin,
                    }));
                };
                let mut system = ChainSystem { rhs, chain, base, attached: true, analytic };
                let events_fn = ReleaseEvent { chain, base, cache: &cache, evals: 0 };
                let locator =
                    EventLocator::new(events_fn, [Direction::Falling], config.event_tolerance, &y)
                        .map_err(|source| FlexError::Integration {
                            phase: Phase::Attached,
                            t,
                            source,
                        })?;
                let tracker = Tracker {
                    chain,
                    base,
                    cache: &cache,
                    max_deflection,
                    flight: None,
                    record: record.as_deref_mut(),
                    out_times,
                    next_out,
                    scratch: y,
                    evals: 0,
                };
                let mut observers = (locator, tracker);
                let out = solve_phase(
                    config,
                    &mut system,
                    t,
                    &mut y,
                    t_end,
                    &mut observers,
                    h_next,
                    Phase::Attached,
                    &mut stats,
                )?;
                let (locator, tracker) = observers;
                max_deflection = tracker.max_deflection;
                next_out = tracker.next_out;
                stats.event_evals += locator.functions().evals + tracker.evals;
                h_next = Some(out.h_next);
                let end = if out.reached_end { PhaseEnd::End } else { PhaseEnd::Event(out.t) };
                match end {
                    PhaseEnd::End => {
                        return Err(FlexError::NeverReleased {
                            horizon: t_end - t_start,
                            releases,
                        });
                    }
                    PhaseEnd::Event(te) => t = te,
                }
            }
            // ---- The base stops pushing at t: in a cup with walls the ball lifts off and
            // slides (while the event cap leaves room for a reseat and a further event);
            // otherwise it is released. ----
            if travel > 0.0 && releases + recaptures + lifts + reseats + 3 <= cup.event_cap {
                lifts += 1;
                log.push(EventKind::Lift, t);
                sliding = Some((offset, 0.0));
                continue;
            }
            let b = base.state(t);
            if offset == 0.0 {
                let (tp, tv, _) = chain.tip(&b, &y.0);
                (p, v) = (tp, tv);
            } else {
                (p, v) = chain.ball_point(&b, &y.0, offset, 0.0);
            }
        }
        // ---- Release at t. ----
        flight = Flight { p, v, t0: t, g: config.gravity, floor: cup.ball_radius };
        releases += 1;
        if releases == 1 {
            first_release = t;
        }
        log.push(EventKind::Release, t);
        let events_so_far = releases + recaptures + lifts + reseats;
        let recapture_armed = events_so_far + 2 <= cup.event_cap;
        if !recapture_armed {
            cap_hit = true;
        }
        // ---- Flight until landing, the horizon, or a recapture. ----
        let t_land = flight.landing_time();
        let stop = t_land.min(t_end);
        let mut recaptured = false;
        let mut clear = false;
        if stop > t {
            let mut clamp = ClampCache::new();
            let rhs = |tt: f64, yy: &Free<N, F>, dy: &mut Free<N, F>| {
                let b = clamp.state(base, tt);
                let e = chain.rhs(&b, &yy.0, &mut dy.0, false);
                cache.0.set(Some(LastEval {
                    t: tt,
                    y: yy.0,
                    base: b,
                    normal_force: 0.0,
                    cos: e.cos,
                    sin: e.sin,
                }));
            };
            let mut system = ChainSystem { rhs, chain, base, attached: false, analytic };
            let tracker = Tracker {
                chain,
                base,
                cache: &cache,
                max_deflection,
                flight: Some(flight),
                record: record.as_deref_mut(),
                out_times,
                next_out,
                scratch: y,
                evals: 0,
            };
            let (out, tracker_out, hit) = if recapture_armed {
                let fns = RecaptureEvents {
                    chain,
                    base,
                    cache: &cache,
                    flight,
                    gap: cup.arming_gap,
                    radius: cup.radius,
                    level,
                    state: Arming::Fresh,
                    misses: 0,
                    miss_times: [0.0; 4],
                    recaptured: false,
                    clear: false,
                    reach,
                    rest_from,
                    evals: 0,
                };
                let locator = EventLocator::new(
                    fns,
                    [Direction::Rising, Direction::Falling, Direction::Falling, Direction::Rising],
                    config.event_tolerance,
                    &y,
                )
                .map_err(|source| FlexError::Integration {
                    phase: Phase::Flying,
                    t,
                    source,
                })?;
                let mut observers = (locator, tracker);
                let out = solve_phase(
                    config,
                    &mut system,
                    t,
                    &mut y,
                    stop,
                    &mut observers,
                    h_next,
                    Phase::Flying,
                    &mut stats,
                )?;
                let (locator, tracker) = observers;
                let f = locator.into_functions();
                stats.event_evals += f.evals;
                for k in 0..(f.misses as usize).min(f.miss_times.len()) {
                    log.push(EventKind::Miss, f.miss_times[k]);
                }
                misses += f.misses;
                clear = f.clear;
                (out, tracker, f.recaptured)
            } else {
                let mut tracker = tracker;
                let out = solve_phase(
                    config,
                    &mut system,
                    t,
                    &mut y,
                    stop,
                    &mut tracker,
                    h_next,
                    Phase::Flying,
                    &mut stats,
                )?;
                (out, tracker, false)
            };
            max_deflection = tracker_out.max_deflection;
            next_out = tracker_out.next_out;
            stats.event_evals += tracker_out.evals;
            h_next = Some(out.h_next);
            if hit && !out.reached_end {
                recaptured = true;
            }
            t = out.t;
        }
        if recaptured {
            recaptures += 1;
            last_recapture = Some(t);
            log.push(EventKind::Recapture, t);
            let (_, ball_v) = flight.at(t);
            if travel > 0.0 {
                // A cup with walls: the ball's centre passed the rim; the wall stops its
                // tangential motion and it slides on along the axis (the paper's rule: it takes
                // the cup's tangential velocity, the stick feels nothing; or the plastic impact).
                let b = base.state(t);
                let into = BallMode::Sliding { zeta: level, zeta_dot: 0.0 };
                let zeta_dot = if config.cup.recapture == RecaptureRule::Plastic {
                    let (ynew, zd) = chain.plastic_impact_into(&b, &y.0, ball_v, into)?;
                    y = Free(ynew);
                    zd
                } else {
                    let (_, tip_v, theta_n) = chain.tip(&b, &y.0);
                    let (n, _) = chain.cup_frame(theta_n);
                    n[0] * (ball_v[0] - tip_v[0]) + n[1] * (ball_v[1] - tip_v[1])
                };
                sliding = Some((level, zeta_dot));
            } else if config.cup.recapture == RecaptureRule::Plastic {
                let into = BallMode::Seated { zeta: offset };
                y = Free(chain.plastic_impact_into(&base.state(t), &y.0, ball_v, into)?.0);
            }
            continue;
        }
        // In flight at the horizon: the landing counts only if recapture is impossible.
        if t_land > t_end && !clear {
            let b = base.state(t);
            let free = t >= rest_from && clearance(&flight, &b, t, reach) >= 0.0;
            if !(config.stop_when_clear && free) {
                return Err(FlexError::HorizonTooShort {
                    horizon: t_end - t_start,
                    landing_time: t_land,
                });
            }
        }
        let (landing, _) = flight.at(t_land);
        return Ok(ThrowReport {
            landing_mm: 1000.0 * landing[0],
            landing_radial_mm: 1000.0 * landing[0].abs(),
            landing_time: t_land,
            releases,
            lifts,
            reseats,
            recaptures,
            misses,
            first_release_time: first_release,
            final_release_time: flight.t0,
            last_recapture_time: last_recapture,
            release_position: flight.p,
            release_velocity: flight.v,
            event_cap_hit: cap_hit,
            events: log,
            max_tip_deflection: max_deflection,
            effort: 0.0,
            clipped_setpoints: 0,
            sag: SagStats::default(),
            stats,
            shape: Vec::new(),
        });
    }
}

fn add_stats(total: &mut ThrowStats, s: &gfi_ode::Stats) {
    total.rhs_evals += s.rhs_evals;
    total.accepted += s.naccpt;
    total.rejected += s.nrejct;
    total.stiffness_warnings += s.stiffness_warnings;
    total.phases += 1;
}
