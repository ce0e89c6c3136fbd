//! The cup with walls (ours, `docs/thrower-flex.md`, "The cup with walls"): the paper's flat
//! face keeps its bits at depth 0; the sliding ball's equation against closed forms (a
//! uniformly rotating straight stick: ζ̈ = ω²ζ; a stick at rest: ζ̈ = n·g); energy conservation
//! while the ball slides, without damping; a deeper cup releases later, on the very same
//! trajectory until the shallower cup lets the ball go; the seated ball off the tip is a static
//! equilibrium at the start; landing when the ball touches the floor; both integrators; the
//! plastic impacts dissipate; the event sequence; bad input as typed errors.
#![allow(clippy::float_cmp)] // bits are compared on purpose.

use gfi_ode::{Control, Dopri5, Dopri5Options, Observer, Step, StiffnessMode};
use thrower_flex::{
    ACTION_DIM, AnyFlexThrower, BallMode, BaseMotion, BaseState, Chain, ChainSpec, ChainState,
    Clamp, CupFace, CupParams, Dissipation, EventKind, FixedBase, FlexConfig, FlexError,
    FlexThrower, Integrator, JacobianKind, MassModel, RecaptureRule, SlideState, StickParams,
    ThrowReport, Variant,
};

fn limits() -> [f64; 2] {
    FlexConfig::default().velocity_limits
}

fn ramp(f: f64) -> [f64; ACTION_DIM] {
    let v = limits();
    std::array::from_fn(|i| f * v[i / 6] * ((i % 6) + 1) as f64 / 6.0)
}

fn shape(s: [f64; 6]) -> [f64; ACTION_DIM] {
    let v = limits();
    std::array::from_fn(|i| s[i % 6] * v[i / 6])
}

/// The commands of the bit-identity table (the same list as the generator that read the
/// numbers off the code before the cup had walls).
fn commands() -> Vec<[f64; ACTION_DIM]> {
    let v = limits();
    let mut out = vec![
        ramp(0.45),
        ramp(0.6),
        ramp(1.0),
        shape([0.4, -1.0, 1.0, 1.0, 1.0, 1.0]),
        shape([-0.5, 1.0, 1.0, 1.0, 1.0, 1.0]),
        shape([0.9, 0.9, -0.6, -0.6, 1.0, 1.0]),
    ];
    let mut rng = gfi_core::rng::stream(24, "cup-walls", 0);
    for _ in 0..4 {
        out.push(std::array::from_fn(|i| {
            gfi_core::rng::uniform(&mut rng, -0.25 * v[i / 6], v[i / 6])
        }));
    }
    out
}

fn configs() -> Vec<FlexConfig> {
    let mut block = FlexConfig::default();
    block.stick.segments = 6;
    block.stick.variant = Variant::C2k;
    block.stick.clamp = Clamp::Block { stiffness: 40.0, damping: 0.05 };
    block.cup = CupParams { recapture: RecaptureRule::Plastic, ..CupParams::default() };
    block.horizon = 3.0;
    vec![
        FlexConfig::default(),
        FlexConfig {
            cup: CupParams { recapture: RecaptureRule::Plastic, ..CupParams::default() },
            ..FlexConfig::default()
        },
        FlexConfig::converged(),
        block,
    ]
}

/// (config, command, Some((landing bits, final release time bits, releases, recaptures)))
/// read off the code at commit fd084c4, before the cup had walls (crude, crude with the
/// plastic recapture, the converged preset, a C2k N = 6 chain on a rubber block).
type Bits = (usize, usize, Option<(u64, u64, u32, u32)>);
const FLAT_FACE_BITS: &[Bits] = &include!("cup_walls_bits.in");

/// The bits of fd084c4 were made with Radau5's finite-difference Jacobian (the only one then):
/// the converged preset keeps them on that path ([`JacobianKind::FiniteDifference`]); with the
/// analytic Jacobian, its default since, the same throws land within 0.05 mm of them (the
/// Jacobian only steers the simplified Newton iteration) with the same events.
#[test]
fn depth_zero_is_the_flat_face_bit_for_bit() {
    let cmds = commands();
    let mut seen = 0;
    for (ci, c) in configs().into_iter().enumerate() {
        // Written out: the flat face is depth 0 with a point ball.
        let c = FlexConfig { cup: CupParams { depth: 0.0, ball_radius: 0.0, ..c.cup }, ..c };
        let stiff = c.integrator == Integrator::Radau5;
        let mut analytic = stiff.then(|| AnyFlexThrower::new(c.clone()).unwrap());
        let c = FlexConfig { jacobian: JacobianKind::FiniteDifference, ..c };
        let mut t = AnyFlexThrower::new(c).unwrap();
        for (k, a) in cmds.iter().enumerate() {
            let want = FLAT_FACE_BITS.iter().find(|b| b.0 == ci && b.1 == k).unwrap().2;
            let got = t.throw(a).ok().map(|r| {
                assert_eq!((r.lifts, r.reseats), (0, 0));
                (r.landing_mm.to_bits(), r.final_release_time.to_bits(), r.releases, r.recaptures)
            });
            assert_eq!(got, want, "config {ci}, command {k}");
            if let Some(an) = analytic.as_mut() {
                let got = an.throw(a).ok();
                match (got, want) {
                    (None, None) => {}
                    (Some(r), Some((landing, _, releases, recaptures))) => {
                        let pinned = f64::from_bits(landing);
                        assert!(
                            (r.landing_mm - pinned).abs() < 0.05,
                            "config {ci}, command {k}: analytic Jacobian {} mm, pinned {pinned} mm",
                            r.landing_mm
                        );
                        assert_eq!((r.releases, r.recaptures), (releases, recaptures));
                    }
                    (got, want) => panic!("config {ci}, command {k}: {got:?} against {want:?}"),
                }
            }
            seen += 1;
        }
    }
    assert_eq!(seen, FLAT_FACE_BITS.len());
}

/// A clamp at the origin turning at a constant rate.
struct Turning {
    phi0: f64,
    omega: f64,
}

impl BaseMotion for Turning {
    fn state(&self, t: f64) -> BaseState {
        let phi = self.phi0 + self.omega * t;
        let (s, c) = phi.sin_cos();
        BaseState {
            r: [0.0, 0.0],
            v: [0.0, 0.0],
            a: [0.0, 0.0],
            phi,
            phi_dot: self.omega,
            phi_ddot: 0.0,
            cos_phi: c,
            sin_phi: s,
        }
    }
}

/// Integrates the sliding ball's equations from `y0` over [0, t1] (no events), the energies at
/// every accepted step end in `energies`.
fn slide<const N: usize, B: BaseMotion>(
    chain: &Chain<N>,
    base: &B,
    y0: SlideState<N>,
    t1: f64,
    tol: f64,
    energies: &mut Vec<f64>,
) -> SlideState<N> {
    struct Log<'a, const N: usize, B> {
        chain: &'a Chain<N>,
        base: &'a B,
        e: &'a mut Vec<f64>,
    }
    impl<const N: usize, B: BaseMotion> Log<'_, N, B> {
        fn push(&mut self, t: f64, y: &SlideState<N>) {
            let mode = BallMode::Sliding { zeta: y.zeta(), zeta_dot: y.zeta_dot() };
            let e = self.chain.energy_mode(&self.base.state(t), &y.chain_state(), mode);
            self.e.push(e.total());
        }
    }
    impl<const N: usize, B: BaseMotion> Observer<SlideState<N>> for Log<'_, N, B> {
        fn start(&mut self, t0: f64, y0: &SlideState<N>) -> Control {
            self.push(t0, y0);
            Control::Continue
        }
        fn step(&mut self, step: &Step<'_, SlideState<N>>) -> Control {
            if let Some(y) = step.y {
                self.push(step.t, y);
            }
            Control::Continue
        }
    }
    let mut y = y0;
    let mut f = |t: f64, y: &SlideState<N>, dy: &mut SlideState<N>| {
        chain.rhs_sliding(&base.state(t), y, dy);
    };
    let options = Dopri5Options {
        stiffness: StiffnessMode::Off,
        max_steps: 2_000_000,
        ..Dopri5Options::with_tolerance(tol)
    };
    let mut solver = Dopri5::new(options, &y).unwrap();
    let mut log = Log { chain, base, e: energies };
    solver.solve(&mut f, 0.0, &mut y, t1, &mut log).unwrap();
    y
}

fn stick(segments: usize, variant: Variant, mass_model: MassModel) -> StickParams {
    StickParams {
        segments,
        variant,
        mass_model,
        dissipation: Dissipation::None,
        ..StickParams::default()
    }
}

/// A straight stick turning uniformly about its clamp is a solution of the chain's equations;
/// a massless ball on the cup axis (perpendicular to the stick, at its tip) then feels only the
/// centrifugal force along the axis, ζ̈ = ω²ζ: ζ(t) = ζ₀ cosh ωt + (ζ̇₀/ω) sinh ωt.
fn rotating_closed_form<const N: usize>(variant: Variant) {
    let spec = ChainSpec::new(stick(N, variant, MassModel::Rods), 0.0, 0.0).unwrap();
    let chain = Chain::<N>::new(&spec, CupFace::Forward).unwrap();
    let (phi0, omega) = (0.3, 3.0);
    let base = Turning { phi0, omega };
    let y0 = ChainState::new(spec.first(), &[phi0; N], &[omega; N]);
    let (z0, zd0, t1) = (0.01, 0.2, 0.5);
    let y = slide(&chain, &base, SlideState::new(&y0, z0, zd0), t1, 1e-12, &mut vec![]);
    let want = z0 * (omega * t1).cosh() + zd0 / omega * (omega * t1).sinh();
    assert!((y.zeta() - want).abs() < 1e-9 * want, "N = {N}: ζ = {} vs {want}", y.zeta());
    let want_rate = z0 * omega * (omega * t1).sinh() + zd0 * (omega * t1).cosh();
    assert!((y.zeta_dot() - want_rate).abs() < 1e-8 * want_rate);
    // The stick stayed straight and turning with the clamp.
    let s = y.chain_state();
    for j in spec.first()..N {
        assert!((s.theta(j) - (phi0 + omega * t1)).abs() < 1e-9, "N = {N}, segment {j}");
        assert!((s.omega(j) - omega).abs() < 1e-8);
    }
}

#[test]
fn the_sliding_ball_on_a_turning_stick_is_the_closed_form() {
    rotating_closed_form::<3>(Variant::P); // the dense solve
    rotating_closed_form::<4>(Variant::C2k);
    rotating_closed_form::<12>(Variant::C2k); // the recursion
}

/// A massless ball on the cup axis of a stick resting in its sag (without the ball's load)
/// falls along the axis with ζ̈ = n·g: ζ(t) = ζ₀ + ζ̇₀t + ½(n·g)t², n·g = −σg cos θ_N.
fn falling_closed_form<const N: usize>(variant: Variant, face: CupFace) {
    let g = 9.81;
    let spec = ChainSpec::new(stick(N, variant, MassModel::Rods), 0.0, g).unwrap();
    let chain = Chain::<N>::new(&spec, face).unwrap();
    let phi = 2.356;
    let p = thrower_flex::statics::SagProblem {
        segments: N,
        variant,
        length: spec.stick.length,
        ei: spec.stick.ei,
        weight_per_length: spec.stick.mu * g,
        tip_load: 0.0,
        clamp_angle: phi,
        clamp_factor: spec.stick.clamp_spring_factor(),
        rest_curvature: 0.0,
        tip_arm: 0.0,
    };
    let sag = p.solve::<N>(&gfi_ode::NewtonOptions::default()).unwrap();
    let y0 = ChainState::new(spec.first(), &sag.theta, &[0.0; N]);
    let base = FixedBase::new([0.0, 1.0], phi);
    let (z0, zd0, t1) = (0.02, -0.3, 0.4);
    let y = slide(&chain, &base, SlideState::new(&y0, z0, zd0), t1, 1e-12, &mut vec![]);
    let ng = -face.sign() * g * sag.theta[N - 1].cos();
    let want = z0 + zd0 * t1 + 0.5 * ng * t1 * t1;
    assert!((y.zeta() - want).abs() < 1e-9, "N = {N} {face:?}: ζ = {} vs {want}", y.zeta());
    assert!((y.zeta_dot() - (zd0 + ng * t1)).abs() < 1e-9);
}

#[test]
fn the_sliding_ball_on_a_stick_at_rest_falls_along_the_axis() {
    falling_closed_form::<3>(Variant::P, CupFace::Forward);
    falling_closed_form::<3>(Variant::P, CupFace::Upper);
    falling_closed_form::<6>(Variant::C, CupFace::Forward);
    falling_closed_form::<16>(Variant::C2k, CupFace::Forward);
}

/// Without damping, on a fixed clamp, the stick with the ball sliding along the cup axis
/// conserves T + V_s + V_g (computed from the masses' positions and velocities, not from the
/// equations): the ball's coupling to the stick (its inertia at ζ, the Coriolis and centrifugal
/// terms, the wall's push) is consistent.
fn sliding_energy<const N: usize>(variant: Variant, mass_model: MassModel) {
    let spec = ChainSpec::new(stick(N, variant, mass_model), 0.0577, 9.81).unwrap();
    let chain = Chain::<N>::new(&spec, CupFace::Forward).unwrap();
    let phi = 2.356;
    let base = FixedBase::new([0.0, 1.0], phi);
    // A bent, moving stick and a ball moving out of the cup.
    let th: [f64; N] = std::array::from_fn(|j| phi - 0.35 * (j + 1) as f64 / N as f64);
    let om: [f64; N] = std::array::from_fn(|j| 0.8 * (j as f64 - 0.4 * N as f64) / N as f64);
    let y0 = ChainState::new(spec.first(), &th, &om);
    let mut e = vec![];
    slide(&chain, &base, SlideState::new(&y0, 0.01, 0.4), 0.5, 1e-11, &mut e);
    let e0 = e[0];
    let spread = e.iter().fold(0.0_f64, |m, x| m.max((x - e0).abs()));
    // The scale: the ball's and the stick's kinetic energy at the start are about 0.01 J.
    let scale = chain
        .energy_mode(&base.state(0.0), &y0, BallMode::Sliding { zeta: 0.01, zeta_dot: 0.4 })
        .kinetic;
    assert!(scale > 1e-3);
    assert!(spread < 1e-8 * scale, "N = {N} {variant:?} {mass_model:?}: drift {spread} J");
}

#[test]
fn the_sliding_ball_conserves_energy_without_damping() {
    sliding_energy::<3>(Variant::P, MassModel::Rods);
    sliding_energy::<3>(Variant::C2k, MassModel::Lumped);
    sliding_energy::<4>(Variant::C, MassModel::Rods);
    sliding_energy::<8>(Variant::C2k, MassModel::Rods); // the recursion
    sliding_energy::<8>(Variant::P, MassModel::Lumped);
}

/// A ball of radius r_b seated in the cup, its centre r_b along the axis from the tip: the
/// start state (the sag with the ball's weight on its arm) is a static equilibrium.
#[test]
fn the_ball_off_the_tip_rests_in_the_sag() {
    fn check<const N: usize>(mut c: FlexConfig) {
        c.cup.ball_radius = 0.0335;
        c.cup.depth = 0.04;
        let t = FlexThrower::<N>::new(c.clone()).unwrap();
        let b = t.base().state(t.base().span().0);
        let e = t.chain().evaluate(&b, &t.initial_state(), true);
        for j in t.initial_state().first()..N {
            assert!(e.acc[j].abs() < 1e-7, "N = {N}: θ̈_{j} = {}", e.acc[j]);
        }
        // The cup carries the ball's weight: base and wall together push M·g upwards.
        let theta_n = t.initial_state().theta(N - 1);
        let (n, tang) = t.chain().cup_frame(theta_n);
        let up = e.normal_force * n[1] + e.wall_force * tang[1];
        let side = e.normal_force * n[0] + e.wall_force * tang[0];
        assert!((up - c.ball_mass * c.gravity).abs() < 1e-9 && side.abs() < 1e-9);
        // Without the arm in the sag it would not rest.
        let mut flat = c.clone();
        flat.cup.ball_radius = 0.0;
        flat.cup.depth = 0.0;
        let t0 = FlexThrower::<N>::new(flat).unwrap();
        let e0 = t.chain().evaluate(&b, &t0.initial_state(), true);
        assert!(e0.acc[N - 1].abs() > 1e-4);
    }
    check::<3>(FlexConfig::default());
    let mut c = FlexConfig::converged();
    c.stick.segments = 12;
    check::<12>(c);
    check::<16>(FlexConfig::converged());
}

fn with_cup(mut c: FlexConfig, depth: f64, ball_radius: f64) -> FlexConfig {
    c.cup.depth = depth;
    c.cup.ball_radius = ball_radius;
    c
}

/// The events before the first release.
fn before_release(r: &ThrowReport) -> Vec<(EventKind, u64)> {
    r.events
        .as_slice()
        .iter()
        .take_while(|e| e.kind != EventKind::Release)
        .map(|e| (e.kind, e.t.to_bits()))
        .collect()
}

/// Until the ball's centre rises over the rim of the shallower cup, a deeper cup holds it on
/// exactly the same trajectory (the same lifts and reseats at the same times, bit for bit: the
/// rim only moves an event that has not happened yet), so it releases later or at the same
/// time — the first release is monotone in the depth — on every command.
#[test]
fn a_deeper_cup_releases_later_on_the_same_trajectory() {
    let depths = [0.0, 0.005, 0.01, 0.02, 0.04];
    let mut cmds = vec![ramp(0.5), ramp(0.6), ramp(0.8), shape([0.9, 0.9, -0.6, -0.6, 1.0, 1.0])];
    cmds.extend(commands().into_iter().skip(6));
    let mut later = 0;
    for (k, a) in cmds.iter().enumerate() {
        let reports: Vec<ThrowReport> = depths
            .iter()
            .map(|&d| {
                FlexThrower::<3>::new(with_cup(FlexConfig::default(), d, 0.0))
                    .unwrap()
                    .throw(a)
                    .unwrap()
            })
            .collect();
        for i in 0..depths.len() {
            for j in i + 1..depths.len() {
                let (shallow, deep) = (&reports[i], &reports[j]);
                assert!(
                    deep.first_release_time >= shallow.first_release_time,
                    "command {k}: depth {} releases at {}, depth {} at {}",
                    depths[j],
                    deep.first_release_time,
                    depths[i],
                    shallow.first_release_time
                );
                let (s, d) = (before_release(shallow), before_release(deep));
                if i == 0 {
                    // The flat face releases where the walled cup's ball lifts off.
                    assert_eq!(s.len(), 0);
                    assert_eq!(d.first().map(|e| e.0), Some(EventKind::Lift));
                    assert_eq!(d[0].1, shallow.first_release_time.to_bits(), "command {k}");
                } else {
                    assert_eq!(&d[..s.len()], &s[..], "command {k}, depths {i} < {j}");
                }
                later += usize::from(deep.first_release_time > shallow.first_release_time);
            }
        }
    }
    assert!(later > 0, "the walls never held a ball longer");
}

/// Each event follows from the state before it: seated → lift (or, out of events, release);
/// sliding → reseat or release over the rim; flying → recapture (into the sliding phase over
/// the rim); and the counts balance.
#[test]
fn the_walled_cup_events_follow_each_other() {
    #[derive(PartialEq, Debug)]
    enum S {
        Seated,
        Sliding,
        Flying,
    }
    let mut rng = gfi_core::rng::stream(5, "cup-walls events", 0);
    let v = limits();
    let mut t = FlexThrower::<3>::new(with_cup(FlexConfig::default(), 0.02, 0.0)).unwrap();
    let (mut landed, mut lifted, mut reseated, mut recaught) = (0, 0, 0, 0);
    for _ in 0..60 {
        let a: [f64; ACTION_DIM] =
            std::array::from_fn(|i| gfi_core::rng::uniform(&mut rng, -0.25 * v[i / 6], v[i / 6]));
        let Ok(r) = t.throw(&a) else { continue };
        if r.event_cap_hit {
            continue;
        }
        landed += 1;
        assert_eq!(r.lifts + r.recaptures, r.reseats + r.releases);
        let log = r.events.as_slice();
        if log.len() == thrower_flex::EVENT_LOG {
            continue;
        }
        let mut s = S::Seated;
        for e in log {
            s = match (s, e.kind) {
                (S::Seated, EventKind::Lift) => S::Sliding,
                (S::Sliding, EventKind::Reseat) => S::Seated,
                (S::Sliding, EventKind::Release) => S::Flying,
                (S::Flying, EventKind::Recapture) => S::Sliding,
                (S::Flying, EventKind::Miss) => S::Flying,
                (s, k) => panic!("{k:?} after {s:?}: {log:?}"),
            };
        }
        assert_eq!(s, S::Flying);
        lifted += r.lifts;
        reseated += r.reseats;
        recaught += r.recaptures;
    }
    assert!(landed >= 30, "{landed} throws landed");
    assert!(lifted >= landed && reseated > 0 && recaught > 0, "{lifted} {reseated} {recaught}");
}

/// The ball of radius r_b lands when it touches the floor: its centre is r_b above it, on the
/// parabola from its release state.
#[test]
fn the_ball_lands_when_it_touches_the_floor() {
    let rb = 0.0335;
    for depth in [0.0, 0.04] {
        let mut t = FlexThrower::<3>::new(with_cup(FlexConfig::default(), depth, rb)).unwrap();
        for a in [ramp(0.6), ramp(1.0)] {
            let r = t.throw(&a).unwrap();
            let tau = r.landing_time - r.final_release_time;
            let [px, py] = r.release_position;
            let [vx, vy] = r.release_velocity;
            let y = py + vy * tau - 0.5 * 9.81 * tau * tau;
            assert!((y - rb).abs() < 1e-9, "centre at {y} m on landing");
            assert!((1000.0 * (px + vx * tau) - r.landing_mm).abs() < 1e-6);
        }
    }
}

/// Dormand–Prince and Radau IIA throw the walled cup through the same phases to the same
/// landing (tight tolerances), on the dense solve and on the recursion.
#[test]
fn both_integrators_throw_the_walled_cup() {
    fn config(n: usize, variant: Variant, integrator: Integrator) -> FlexConfig {
        let mut c = with_cup(FlexConfig::default(), 0.02, 0.01);
        c.stick.segments = n;
        c.stick.variant = variant;
        c.integrator = integrator;
        c.tolerance = 1e-10;
        c.stiffness = StiffnessMode::Off;
        c.max_steps = 2_000_000;
        c.horizon = 3.0;
        c
    }
    let mut slid = 0;
    for (n, variant) in [(3, Variant::P), (6, Variant::C2k), (8, Variant::C2k)] {
        for a in [ramp(0.6), shape([0.9, 0.9, -0.6, -0.6, 1.0, 1.0])] {
            let e = AnyFlexThrower::new(config(n, variant, Integrator::Dopri5))
                .unwrap()
                .throw(&a)
                .unwrap();
            let s = AnyFlexThrower::new(config(n, variant, Integrator::Radau5))
                .unwrap()
                .throw(&a)
                .unwrap();
            assert!(
                (e.landing_mm - s.landing_mm).abs() < 0.05,
                "N = {n}: Dopri5 {} mm, Radau5 {} mm",
                e.landing_mm,
                s.landing_mm
            );
            assert_eq!((e.lifts, e.reseats, e.releases), (s.lifts, s.reseats, s.releases));
            slid += e.lifts;
        }
    }
    assert!(slid >= 6);
}

/// The plastic impacts onto the cup lose kinetic energy and never gain it, the ball keeps its
/// velocity along the axis when it enters the sliding phase, and the seat at ζ → 0 is the
/// paper-cup impact.
#[test]
fn the_plastic_impacts_dissipate() {
    fn check<const N: usize>(variant: Variant) {
        let spec = ChainSpec::new(stick(N, variant, MassModel::Rods), 0.0577, 9.81).unwrap();
        let chain = Chain::<N>::new(&spec, CupFace::Forward).unwrap();
        let mut rng = gfi_core::rng::stream(9, "cup-walls impacts", N as u64);
        let mut u = |lo: f64, hi: f64| gfi_core::rng::uniform(&mut rng, lo, hi);
        for _ in 0..30 {
            // A clamp at rest: then an inelastic impact cannot add kinetic energy (a moving
            // clamp, imposed, could feed the stick through its impulse).
            let phi = u(1.5, 2.8);
            let base = BaseState::at_rest([u(-0.5, 0.5), u(1.0, 2.0)], phi);
            let th: [f64; N] = std::array::from_fn(|j| phi - u(0.0, 0.2) * (j + 1) as f64);
            let om: [f64; N] = std::array::from_fn(|_| u(-3.0, 3.0));
            let y = ChainState::new(spec.first(), &th, &om);
            let ball_v = [u(-3.0, 3.0), u(-3.0, 3.0)];
            let ke_ball = 0.5 * 0.0577 * (ball_v[0] * ball_v[0] + ball_v[1] * ball_v[1]);
            let before = chain.energy(&base, &y, false).kinetic + ke_ball;
            for into in [
                BallMode::Seated { zeta: 0.0 },
                BallMode::Seated { zeta: 0.03 },
                BallMode::Sliding { zeta: 0.02, zeta_dot: 0.0 },
            ] {
                let (after, zd) = chain.plastic_impact_into(&base, &y, ball_v, into).unwrap();
                let mode = match into {
                    BallMode::Sliding { zeta, .. } => BallMode::Sliding { zeta, zeta_dot: zd },
                    m => m,
                };
                let k = chain.energy_mode(&base, &after, mode).kinetic;
                assert!(k <= before * (1.0 + 1e-12), "{into:?}: {k} J after, {before} J before");
                if let BallMode::Sliding { zeta, .. } = into {
                    let (_, v) = chain.ball_point(&base, &after, zeta, zd);
                    let (_, _, theta_n) = chain.tip(&base, &after);
                    let (n, _) = chain.cup_frame(theta_n);
                    let along = |w: [f64; 2]| w[0] * n[0] + w[1] * n[1];
                    assert!((along(v) - along(ball_v)).abs() < 1e-12);
                }
            }
            // ζ → 0: the paper's seat.
            let (tiny, _) = chain
                .plastic_impact_into(&base, &y, ball_v, BallMode::Seated { zeta: 1e-13 })
                .unwrap();
            let paper = chain.plastic_impact(&base, &y, ball_v).unwrap();
            for j in spec.first()..N {
                assert!((tiny.omega(j) - paper.omega(j)).abs() < 1e-9);
            }
        }
    }
    check::<3>(Variant::P);
    check::<4>(Variant::C2k);
}

/// Bad cups are typed errors that carry the values: negative or non-finite depth, ball radius
/// and cup radius; a cup deeper than the stick is long; a ball wider than the cup.
#[test]
fn bad_cups_are_typed_errors() {
    let cup = |depth: f64, radius: f64, ball_radius: f64| FlexConfig {
        cup: CupParams { depth, radius, ball_radius, ..CupParams::default() },
        ..FlexConfig::default()
    };
    let invalid = |c: FlexConfig, name: &str, value: f64| {
        for e in [
            c.validate().unwrap_err(),
            FlexThrower::<3>::new(c.clone()).unwrap_err(),
            AnyFlexThrower::new(c.clone()).unwrap_err(),
        ] {
            match e {
                FlexError::InvalidParameter { name: n, value: v, .. } => {
                    assert_eq!(n, name);
                    assert!(v == value || (v.is_nan() && value.is_nan()), "{v} vs {value}");
                }
                other => panic!("{name}: {other:?}"),
            }
        }
    };
    invalid(cup(-0.01, 0.04, 0.0), "cup depth", -0.01);
    invalid(cup(f64::NAN, 0.04, 0.0), "cup depth", f64::NAN);
    invalid(cup(f64::INFINITY, 0.04, 0.0), "cup depth", f64::INFINITY);
    invalid(cup(0.02, 0.04, -0.001), "ball radius", -0.001);
    invalid(cup(0.02, 0.04, f64::NEG_INFINITY), "ball radius", f64::NEG_INFINITY);
    invalid(cup(0.02, -0.04, 0.0), "cup radius", -0.04);
    invalid(cup(0.02, f64::NAN, 0.0), "cup radius", f64::NAN);
    for c in [cup(1.0, 0.04, 0.0), cup(0.9000001, 0.04, 0.02)] {
        let d = c.cup.depth;
        assert_eq!(
            FlexThrower::<3>::new(c.clone()).unwrap_err(),
            FlexError::CupDeeperThanStick { depth: d, length: 0.9 }
        );
        assert_eq!(
            c.validate().unwrap_err(),
            FlexError::CupDeeperThanStick { depth: d, length: 0.9 }
        );
    }
    // As deep as the stick is long is a cup (a silly one).
    assert!(cup(0.9, 0.04, 0.0).validate().is_ok());
    assert_eq!(
        AnyFlexThrower::new(cup(0.02, 0.04, 0.05)).unwrap_err(),
        FlexError::BallWiderThanCup { ball_radius: 0.05, cup_radius: 0.04 }
    );
    assert!(cup(0.02, 0.04, 0.04).validate().is_ok());
    // The chain refuses a negative ball offset too.
    let spec = ChainSpec::new(StickParams::default(), 0.0577, 9.81).unwrap();
    assert!(matches!(
        Chain::<3>::new(&spec, CupFace::Forward).unwrap().with_ball_offset(-1e-3),
        Err(FlexError::InvalidParameter { name: "ball offset", .. })
    ));
}

/// The cup's serde form refuses unknown fields, and a cup written before it had walls reads as
/// the flat face.
#[test]
fn the_cup_reads_and_writes_with_its_defaults() {
    let c = CupParams { depth: 0.02, ball_radius: 0.01, ..CupParams::default() };
    let text = serde_json::to_string(&c).unwrap();
    assert_eq!(serde_json::from_str::<CupParams>(&text).unwrap(), c);
    let old = r#"{"face":"Forward","radius":0.04,"arming_gap":1e-6,"recapture":"PaperReset","event_cap":200}"#;
    assert_eq!(serde_json::from_str::<CupParams>(old).unwrap(), CupParams::default());
    let unknown = r#"{"face":"Forward","radius":0.04,"arming_gap":1e-6,"recapture":"PaperReset","event_cap":200,"dept":0.02}"#;
    assert!(serde_json::from_str::<CupParams>(unknown).is_err());
}
