//! The convergence study (`gfi flex-convergence`) on a few commands at its two finest N: its
//! frequencies against the Euler–Bernoulli cantilever with a tip mass (the frequency equation
//! of `fixtures/flex_reference.json`, solved here, checked against the fixture's own roots),
//! and its landings at N = 48 and 64 within 1 cm of each other.

use gfi_experiments::convergence::{self, ConvergenceConfig, Source, StudyCommand};
use gfi_experiments::puma::{self, Strategy};
use thrower_flex::{FlexConfig, StickParams, Variant};

fn reference() -> serde_json::Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/flex_reference.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn num(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap()
}

/// The fixture's frequency equation of the cantilever with a tip mass R = M/(μL):
/// 1 + cos b cosh b + R b (cos b sinh b − sin b cosh b) = 0.
fn tip_mass_equation(b: f64, r: f64) -> f64 {
    1.0 + b.cos() * b.cosh() + r * b * (b.cos() * b.sinh() - b.sin() * b.cosh())
}

/// The first `count` roots b_n, by a scan in steps of 0.01 and bisection.
fn tip_mass_roots(r: f64, count: usize) -> Vec<f64> {
    let mut roots = Vec::new();
    let mut a = 0.01;
    while roots.len() < count {
        let b = a + 0.01;
        if tip_mass_equation(a, r).signum() != tip_mass_equation(b, r).signum() {
            let (mut lo, mut hi) = (a, b);
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                if tip_mass_equation(lo, r).signum() == tip_mass_equation(mid, r).signum() {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            roots.push(0.5 * (lo + hi));
        }
        a = b;
    }
    roots
}

fn command(label: &str, action: [f64; 12]) -> StudyCommand {
    StudyCommand {
        label: label.into(),
        source: Source::Ceiling,
        strategy: Strategy::Other,
        action: action.to_vec(),
        crude_landing: f64::NAN,
    }
}

#[test]
fn the_finest_chains_match_the_beam_and_their_landings_have_settled() {
    let f = reference();
    // The equation solved here gives the fixture's roots at R = 0.25.
    let rows = &f["tip_mass_roots"];
    let b = tip_mass_roots(0.25, 3);
    let omega = rows["eb_r025_omega"].as_array().unwrap();
    for (k, w) in omega.iter().enumerate() {
        assert!((b[k] * b[k] / num(w) - 1.0).abs() < 1e-6, "root {k}: {} vs {w}", b[k] * b[k]);
    }
    // The physical stick with the ball: R = M/(μL), frequencies b² √(EI/(μL⁴)) / 2π.
    let p = &f["physical_stick"];
    let stick = StickParams::default();
    let ball = FlexConfig::default().ball_mass;
    let r = ball / (stick.mu * stick.length);
    assert!((r - num(&p["r"])).abs() < 5e-4);
    let scale = stick.frequency_scale() / std::f64::consts::TAU;
    let beam: Vec<f64> = tip_mass_roots(r, 3).iter().map(|b| b * b * scale).collect();
    assert!((beam[0] - num(&p["f1_continuum_ball"])).abs() < 5e-4, "{beam:?}");

    let cfg = ConvergenceConfig {
        segments: vec![48, 64],
        variants: vec![Variant::C2k],
        ..ConvergenceConfig::quick()
    };
    let v = FlexConfig::default().velocity_limits;
    let whip = |a: f64| -> [f64; 12] {
        std::array::from_fn(|i| v[i / 6] * [0.4, -1.0, 1.0, 1.0, a, a][i % 6])
    };
    let commands = vec![
        command("ramp 0.5", puma::ramp(v, 0.5)),
        command("ramp 0.75", puma::ramp(v, 0.75)),
        command("whip", whip(1.0)),
        command("whip, joint 5 easing", whip(0.6)),
    ];
    let c = convergence::run_commands(&cfg, commands, &|| {}).unwrap();
    let fine = c.model(Variant::C2k, 64).unwrap();
    // C2k converges as 1/N²: at N = 64 within 2e-4 of the beam in mode 1, 1e-3 in modes 2, 3.
    for (k, (got, want)) in fine.straight_frequencies.iter().zip(&beam).enumerate() {
        let tol = if k == 0 { 2e-4 } else { 1e-3 };
        assert!((got / want - 1.0).abs() < tol, "mode {}: {got} Hz vs the beam's {want}", k + 1);
    }
    // The landings have settled: from N = 48 to 64 each moves by less than 1 cm.
    let vc = &c.variants[0];
    for (i, d) in vc.last_move.iter().enumerate() {
        let d = d.unwrap_or_else(|| panic!("{} did not land at 48 or 64", c.commands[i].label));
        assert!(d < 10.0, "{}: moves {d} mm from N = 48 to 64", c.commands[i].label);
    }
    assert_eq!(vc.all_from, Some(48));
    // The tighter tolerance moves no landing by 1 mm or more.
    for m in &c.models {
        let t = m.tolerance_move(1.0);
        assert_eq!(t.over, 0, "N = {}: {t:?}", m.segments);
    }
}
