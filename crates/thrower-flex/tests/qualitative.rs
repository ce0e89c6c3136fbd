//! The qualitative facts of the notes' §9, asserted from runs of our model at its defaults
//! (N = 3, variant P, the 90° mount, 0.5× velocity limits, the [−20°, +80°] travel window,
//! reject policy): the ramp family saturates as velocity rises, a forward–backward–forward
//! profile beats the best monotone profile under the same limits, and a sizeable share of
//! random throws release more than once. The numbers behind them are in
//! `docs/thrower-flex.md` (`cargo run --release -p thrower-flex --example study`).

use puma_rccl::LimitPolicy;
use thrower_flex::{ACTION_DIM, FlexConfig, FlexThrower};

fn landing(t: &mut FlexThrower<3>, a: &[f64; ACTION_DIM]) -> Option<f64> {
    t.throw(a).ok().map(|r| r.landing_mm)
}

/// Both joints v_k = frac·v_max·(k + 1)/6: the paper's "smoothly accelerate both joints forward".
fn ramp(v: [f64; 2], frac: f64) -> [f64; ACTION_DIM] {
    std::array::from_fn(|i| frac * v[i / 6] * ((i % 6) + 1) as f64 / 6.0)
}

#[test]
fn the_ramp_family_saturates_as_velocity_rises() {
    let mut t = FlexThrower::<3>::new(FlexConfig::default()).unwrap();
    let v = t.config().velocity_limits;
    let fracs: Vec<f64> = (0..=10).map(|i| 0.5 + 0.05 * f64::from(i)).collect();
    let d: Vec<f64> = fracs.iter().map(|&f| landing(&mut t, &ramp(v, f)).unwrap()).collect();
    // The first half of the range gains more than half a metre...
    let gain_low = d[5] - d[0];
    assert!(gain_low > 500.0, "ramps 0.5 -> 0.75: {d:?}");
    // ... the second half gains nothing: no ramp up to the limit beats the best at 0.75 by
    // more than 2 %, and the ramp at the limit throws less far than that best.
    let best_low = d[..=5].iter().copied().fold(f64::MIN, f64::max);
    let best_high = d[5..].iter().copied().fold(f64::MIN, f64::max);
    assert!(best_high <= 1.02 * best_low, "{d:?}");
    assert!(d[10] < best_low, "{d:?}");
}

#[test]
fn a_whip_beats_the_best_monotone_profile_under_the_same_limits() {
    let mut t = FlexThrower::<3>::new(FlexConfig::default()).unwrap();
    let v = t.config().velocity_limits;
    let levels = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0];
    // Monotone: forward only and never slowing down, v_k = v_max(a + (b − a)(k/5)^p), a ≤ b,
    // joint 5 scaled by s.
    let mut best_monotone: f64 = 0.0;
    for &a0 in &levels {
        for &b0 in levels.iter().filter(|b| **b >= a0) {
            for p in [0.5, 1.0, 2.0] {
                for s in [0.6, 0.8, 1.0] {
                    let prof = |k: usize| a0 + (b0 - a0) * (k as f64 / 5.0).powf(p);
                    let a: [f64; ACTION_DIM] = std::array::from_fn(|i| {
                        if i < 6 { v[0] * prof(i) } else { v[1] * s * prof(i - 6) }
                    });
                    if let Some(x) = landing(&mut t, &a) {
                        best_monotone = best_monotone.max(x);
                    }
                }
            }
        }
    }
    // Forward–backward–forward: f₁ before step i₁, −b until step i₂, f₂ after.
    let mut best_whip: f64 = 0.0;
    for i1 in 1..4 {
        for i2 in (i1 + 1)..6 {
            for f1 in [0.4, 0.7, 1.0] {
                for b in [0.3, 0.6, 1.0] {
                    for f2 in [0.6, 1.0] {
                        for s in [0.6, 1.0] {
                            let prof = |k: usize| {
                                if k < i1 {
                                    f1
                                } else if k < i2 {
                                    -b
                                } else {
                                    f2
                                }
                            };
                            let a: [f64; ACTION_DIM] = std::array::from_fn(|i| {
                                if i < 6 { v[0] * prof(i) } else { v[1] * s * prof(i - 6) }
                            });
                            if let Some(x) = landing(&mut t, &a) {
                                best_whip = best_whip.max(x);
                            }
                        }
                    }
                }
            }
        }
    }
    assert!(best_monotone > 3000.0, "monotone {best_monotone}");
    assert!(best_whip > 1.2 * best_monotone, "whip {best_whip} vs monotone {best_monotone}");
}

#[test]
fn a_sizeable_share_of_random_throws_release_more_than_once() {
    // Uniform random commands in ±v_max (the notes' prototype: 26 %), limits clipped.
    let mut t = FlexThrower::<3>::new(FlexConfig {
        limit_policy: LimitPolicy::Clip,
        ..FlexConfig::default()
    })
    .unwrap();
    let v = t.config().velocity_limits;
    let mut rng = gfi_core::rng::stream(2026, "release share", 0);
    let (mut ok, mut multi) = (0, 0);
    for _ in 0..400 {
        let a: [f64; ACTION_DIM] =
            std::array::from_fn(|i| gfi_core::rng::uniform(&mut rng, -v[i / 6], v[i / 6]));
        if let Ok(r) = t.throw(&a) {
            ok += 1;
            multi += usize::from(r.releases > 1);
        }
    }
    let share = multi as f64 / ok as f64;
    assert!(ok >= 300, "{ok} landed");
    assert!(share >= 0.15, "{multi} of {ok} = {share}");
}
