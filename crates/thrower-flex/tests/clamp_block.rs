//! The rubber-block attachment (ours): its spring acts in series with the stick's clamp spring
//! and its damper across the clamp joint. Checked against the closed form of a single rigid
//! segment on a torsional spring, and for its refusals. (Its damper's power, dE/dt = −2F, is
//! in the proptest of `tests/dynamics.rs`.)

use thrower_flex::{ChainSpec, Clamp, Dissipation, FlexError, StickParams, Variant};

/// N = 1, variant C, no gravity: one rod of length L (inertia μL³/3 about the clamp) with the
/// ball at its end, on the clamp spring k in series with the block's k_b:
/// ω² = k_eff / (μL³/3 + M L²), k_eff = 1 / (1/k + 1/k_b).
#[test]
fn one_segment_on_a_block_oscillates_at_the_series_spring_frequency() {
    let base = StickParams {
        segments: 1,
        variant: Variant::C,
        dissipation: Dissipation::None,
        ..StickParams::default()
    };
    for (kb, ball) in [(0.5, 0.0), (2.0, 0.0577), (40.0, 0.1)] {
        let stick = StickParams { clamp: Clamp::Block { stiffness: kb, damping: 0.0 }, ..base };
        let spec = ChainSpec::new(stick, ball, 0.0).unwrap();
        let modes = thrower_flex::linear::modes(&spec, &[0.0], true, false).unwrap();
        let (l, mu, k) = (stick.length, stick.mu, stick.k());
        let k_eff = 1.0 / (1.0 / k + 1.0 / kb);
        let want = (k_eff / (mu * l * l * l / 3.0 + ball * l * l)).sqrt();
        assert!(
            (modes.omega[0] - want).abs() < 1e-10 * want,
            "k_b {kb}: {} vs {want}",
            modes.omega[0]
        );
        // Softer than the rigid clamp, and approaching it as the block stiffens.
        let rigid = thrower_flex::linear::modes(
            &ChainSpec::new(base, ball, 0.0).unwrap(),
            &[0.0],
            true,
            false,
        )
        .unwrap()
        .omega[0];
        assert!(modes.omega[0] < rigid);
    }
    let stiff = StickParams { clamp: Clamp::Block { stiffness: 1e9, damping: 0.0 }, ..base };
    assert!((stiff.clamp_spring_factor() - 1.0).abs() < 1e-8);
}

#[test]
fn a_block_needs_a_free_first_segment_and_sane_values() {
    let p = StickParams {
        clamp: Clamp::Block { stiffness: 1.0, damping: 0.0 },
        ..StickParams::default()
    };
    assert!(matches!(p.validate(), Err(FlexError::InvalidParameter { name: "clamp block", .. })));
    let c = StickParams { variant: Variant::C2k, ..StickParams::default() };
    for (stiffness, damping, name) in [
        (0.0, 0.0, "block stiffness"),
        (f64::NAN, 0.0, "block stiffness"),
        (1.0, -1.0, "block damping"),
    ] {
        let s = StickParams { clamp: Clamp::Block { stiffness, damping }, ..c };
        assert!(
            matches!(s.validate(), Err(FlexError::InvalidParameter { name: n, .. }) if n == name),
            "{stiffness} {damping}: {:?}",
            s.validate()
        );
    }
    assert!(
        StickParams { clamp: Clamp::Block { stiffness: 1.0, damping: 0.01 }, ..c }
            .validate()
            .is_ok()
    );
}
