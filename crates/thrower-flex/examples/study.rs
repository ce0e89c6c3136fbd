//! The flexible thrower's studies, printed as Markdown: the default set-up, the ramp and
//! constant families, the best monotone and forward–backward–forward profiles of the grids the
//! qualitative tests search, random throws (release counts, failures, cost), the variants and
//! recapture rules side by side, and a throw at larger N.
//!
//! `cargo run --release -p thrower-flex --example study`
#![allow(clippy::print_stdout)]

use std::collections::BTreeMap;
use std::time::Instant;

use puma_rccl::LimitPolicy;
use thrower_flex::{
    ACTION_DIM, CupParams, FlexConfig, FlexError, FlexThrower, RecaptureRule, StickParams, Variant,
};

fn ramp(v: [f64; 2], frac: f64) -> [f64; ACTION_DIM] {
    std::array::from_fn(|i| frac * v[i / 6] * ((i % 6) + 1) as f64 / 6.0)
}

fn profile(v: [f64; 2], s: f64, prof: impl Fn(usize) -> f64) -> [f64; ACTION_DIM] {
    std::array::from_fn(|i| if i < 6 { v[0] * prof(i) } else { v[1] * s * prof(i - 6) })
}

fn m(r: Result<thrower_flex::ThrowReport, FlexError>) -> String {
    match r {
        Ok(r) => format!("{:.0}", r.landing_mm),
        Err(FlexError::JointLimit { .. }) => "limit".into(),
        Err(FlexError::HorizonTooShort { .. }) => "horizon".into(),
        Err(FlexError::NeverReleased { .. }) => "kept".into(),
        Err(e) => format!("{e}"),
    }
}

fn best_grids(t: &mut FlexThrower<3>) -> ((f64, [f64; ACTION_DIM]), (f64, [f64; ACTION_DIM])) {
    let v = t.config().velocity_limits;
    let levels = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0];
    let mut mono = (0.0, [0.0; ACTION_DIM]);
    for &a0 in &levels {
        for &b0 in levels.iter().filter(|b| **b >= a0) {
            for p in [0.5, 1.0, 2.0] {
                for s in [0.6, 0.8, 1.0] {
                    let a = profile(v, s, |k| a0 + (b0 - a0) * (k as f64 / 5.0).powf(p));
                    if let Ok(r) = t.throw(&a)
                        && r.landing_mm > mono.0
                    {
                        mono = (r.landing_mm, a);
                    }
                }
            }
        }
    }
    let mut whip = (0.0, [0.0; ACTION_DIM]);
    for i1 in 1..4 {
        for i2 in (i1 + 1)..6 {
            for f1 in [0.4, 0.7, 1.0] {
                for b in [0.3, 0.6, 1.0] {
                    for f2 in [0.6, 1.0] {
                        for s in [0.6, 1.0] {
                            let a = profile(v, s, |k| {
                                if k < i1 {
                                    f1
                                } else if k < i2 {
                                    -b
                                } else {
                                    f2
                                }
                            });
                            if let Ok(r) = t.throw(&a)
                                && r.landing_mm > whip.0
                            {
                                whip = (r.landing_mm, a);
                            }
                        }
                    }
                }
            }
        }
    }
    (mono, whip)
}

fn fractions(a: &[f64; ACTION_DIM], v: [f64; 2]) -> String {
    let f: Vec<String> = (0..ACTION_DIM).map(|i| format!("{:.1}", a[i] / v[i / 6])).collect();
    format!("[{}] / [{}]", f[..6].join(", "), f[6..].join(", "))
}

fn main() {
    let mut t = FlexThrower::<3>::new(FlexConfig::default()).unwrap();
    let v = t.config().velocity_limits;
    println!("## Default set-up\n");
    let sag = t.sag();
    println!(
        "- sag at the start: θ = {:?}° ({} Newton iterations over {} load steps, |R|∞ = {:.1e})",
        sag.theta.map(|x| (x.to_degrees() * 100.0).round() / 100.0),
        sag.stats.iterations,
        sag.stats.load_steps,
        sag.residual
    );
    println!(
        "- F·n at rest: {:.4} N; Rayleigh c = {:.5} N·m·s/rad (τ_d = {:.5} s)",
        t.start_normal_force(),
        t.spec().c,
        t.spec().retardation_time()
    );

    println!("\n## Families (landing, mm)\n");
    println!("| fraction of the limit | ramp v_k ∝ (k+1)/6 | constant |");
    println!("|---|---|---|");
    for i in 0..=10 {
        let f = 0.5 + 0.05 * f64::from(i);
        let c = 0.3 + 0.05 * f64::from(i);
        println!(
            "| {f:.2} / {c:.2} | {} | {} |",
            m(t.throw(&ramp(v, f))),
            m(t.throw(&profile(v, 1.0, |_| c)))
        );
    }
    let (mono, whip) = best_grids(&mut t);
    println!(
        "\n- best monotone of the test grid: {:.0} mm, setpoints / v_max {}",
        mono.0,
        fractions(&mono.1, v)
    );
    println!(
        "- best forward–backward–forward of the test grid: {:.0} mm, setpoints / v_max {}",
        whip.0,
        fractions(&whip.1, v)
    );
    let r = t.throw(&whip.1).unwrap();
    println!(
        "  (released at {:.3} s from ({:.3}, {:.3}) m at ({:.2}, {:.2}) m/s, {} releases, largest tip deflection {:.3} m)",
        r.final_release_time,
        r.release_position[0],
        r.release_position[1],
        r.release_velocity[0],
        r.release_velocity[1],
        r.releases,
        r.max_tip_deflection
    );

    println!("\n## Random commands\n");
    println!(
        "| box | policy | landed | releasing more than once | mean releases | most events | mean RHS calls | failures |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for (lo, policy) in [
        (-1.0, LimitPolicy::Clip),
        (-1.0, LimitPolicy::Reject),
        (-0.25, LimitPolicy::Reject),
        (0.0, LimitPolicy::Reject),
    ] {
        let mut t =
            FlexThrower::<3>::new(FlexConfig { limit_policy: policy, ..FlexConfig::default() })
                .unwrap();
        let mut rng = gfi_core::rng::stream(2026, "study", 0);
        let (mut ok, mut multi, mut rel, mut most, mut rhs) = (0u32, 0u32, 0u32, 0u32, 0u64);
        let mut fails: BTreeMap<&str, u32> = BTreeMap::new();
        let n = 2000;
        for _ in 0..n {
            let a: [f64; ACTION_DIM] =
                std::array::from_fn(|i| gfi_core::rng::uniform(&mut rng, lo * v[i / 6], v[i / 6]));
            match t.throw(&a) {
                Ok(r) => {
                    ok += 1;
                    multi += u32::from(r.releases > 1);
                    rel += r.releases;
                    most = most.max(r.releases + r.recaptures);
                    rhs += r.stats.rhs_evals;
                }
                Err(e) => {
                    let k = match e {
                        FlexError::JointLimit { .. } => "limit",
                        FlexError::HorizonTooShort { .. } => "horizon",
                        FlexError::NeverReleased { .. } => "kept",
                        _ => "other",
                    };
                    *fails.entry(k).or_default() += 1;
                }
            }
        }
        let f: Vec<String> = fails.iter().map(|(k, v)| format!("{k} {v}")).collect();
        println!(
            "| [{lo}, 1]·v_max | {policy:?} | {ok} of {n} | {:.1} % | {:.2} | {most} | {:.0} | {} |",
            100.0 * f64::from(multi) / f64::from(ok),
            f64::from(rel) / f64::from(ok),
            rhs as f64 / f64::from(ok),
            f.join(", ")
        );
    }

    println!("\n## Variants and recapture rules (landing, mm)\n");
    println!("| model | ramp 0.75 | ramp 1.0 | best whip of the grid above |");
    println!("|---|---|---|---|");
    for (name, variant, rule) in [
        ("P, paper reset", Variant::P, RecaptureRule::PaperReset),
        ("P, plastic", Variant::P, RecaptureRule::Plastic),
        ("C2k, paper reset", Variant::C2k, RecaptureRule::PaperReset),
        ("C, paper reset", Variant::C, RecaptureRule::PaperReset),
    ] {
        let c = FlexConfig {
            stick: StickParams { variant, ..StickParams::default() },
            cup: CupParams { recapture: rule, ..CupParams::default() },
            ..FlexConfig::default()
        };
        let mut t = FlexThrower::<3>::new(c).unwrap();
        println!(
            "| {name} | {} | {} | {} |",
            m(t.throw(&ramp(v, 0.75))),
            m(t.throw(&ramp(v, 1.0))),
            m(t.throw(&whip.1))
        );
    }

    println!("\n## Larger N (const N on the same hot path; variant C2k)\n");
    println!("The chain's highest frequency grows as N² and its Kelvin–Voigt damping as N, so the");
    println!(
        "explicit integrator's stiffness test fires from N ≈ 12 on; these runs use its warn mode.\n"
    );
    println!(
        "| N | ramp 0.75 | whip | RHS calls (whip) | stiffness warnings | time per whip throw |"
    );
    println!("|---|---|---|---|---|---|");
    macro_rules! at_n {
        ($n:literal) => {{
            let c = FlexConfig {
                stick: StickParams {
                    segments: $n,
                    variant: Variant::C2k,
                    ..StickParams::default()
                },
                stiffness: gfi_ode::StiffnessMode::Warn,
                max_steps: 10_000_000,
                ..FlexConfig::default()
            };
            let mut t = FlexThrower::<$n>::new(c).unwrap();
            let r = t.throw(&whip.1);
            let calls = r.as_ref().map(|r| r.stats.rhs_evals).unwrap_or(0);
            let reps = if $n > 6 { 2 } else { 20 };
            let t0 = Instant::now();
            for _ in 0..reps {
                let _ = t.throw(&whip.1);
            }
            let us = t0.elapsed().as_secs_f64() / f64::from(reps) * 1e6;
            let warn = r.as_ref().map(|r| r.stats.stiffness_warnings).unwrap_or(0);
            println!(
                "| {} | {} | {} | {calls} | {warn} | {us:.0} µs |",
                $n,
                m(t.throw(&ramp(v, 0.75))),
                m(r)
            );
        }};
    }
    at_n!(3);
    at_n!(6);
    at_n!(12);
    at_n!(24);
}
