//! Random commands on random valid configurations: a finite result or a typed error, never a
//! panic and never a NaN.
#![allow(clippy::float_cmp)] // the plant reports the throw's number, bit for bit.

use gfi_core::Plant;
use proptest::prelude::*;
use puma_rccl::LimitPolicy;
use thrower_flex::{
    ACTION_DIM, CupParams, Dissipation, FlexConfig, FlexError, FlexThrower, MassModel,
    RecaptureRule, StickParams, Variant,
};

fn config() -> impl Strategy<Value = FlexConfig> {
    (
        prop_oneof![Just(Variant::P), Just(Variant::C), Just(Variant::C2k)],
        any::<bool>(),
        0.0..0.1f64,
        (0.5..3.0f64, 0.2..0.4f64, 0.7..1.1f64),
        (0.02..0.1f64, 4.0..12.0f64),
        (any::<bool>(), any::<bool>(), 0.02..0.08f64),
        (prop_oneof![Just(1e-5), Just(1e-6), Just(1e-7)], 1.2..3.0f64),
    )
        .prop_map(
            |(
                variant,
                lumped,
                zeta,
                (ei, mu, length),
                (ball, g),
                (clip, plastic, radius),
                (tol, horizon),
            )| {
                FlexConfig {
                    stick: StickParams {
                        length,
                        ei,
                        mu,
                        segments: 3,
                        variant,
                        mass_model: if lumped { MassModel::Lumped } else { MassModel::Rods },
                        dissipation: Dissipation::FirstModeRatio { zeta },
                        clamp: thrower_flex::Clamp::Rigid,
                        rest_curvature: 0.0,
                    },
                    ball_mass: ball,
                    gravity: g,
                    cup: CupParams {
                        radius,
                        recapture: if plastic {
                            RecaptureRule::Plastic
                        } else {
                            RecaptureRule::PaperReset
                        },
                        ..CupParams::default()
                    },
                    limit_policy: if clip { LimitPolicy::Clip } else { LimitPolicy::Reject },
                    tolerance: tol,
                    horizon,
                    ..FlexConfig::default()
                }
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn random_throws_give_a_finite_result_or_a_typed_error(
        c in config(),
        a in prop::array::uniform12(-1.3..1.3f64),
    ) {
        let t = FlexThrower::<3>::new(c.clone());
        let mut t = match t {
            Ok(t) => t,
            // A configuration can be physically unusable; that is a typed error too.
            Err(FlexError::NoStableSag { .. } | FlexError::CupCannotHold { .. }) => return Ok(()),
            Err(e) => { prop_assert!(false, "unexpected construction error {e}"); unreachable!() }
        };
        let v = c.velocity_limits;
        let action: [f64; ACTION_DIM] = std::array::from_fn(|i| a[i] * v[i / 6]);
        match t.throw(&action) {
            Ok(r) => {
                prop_assert!(r.landing_mm.is_finite() && r.landing_radial_mm.is_finite());
                prop_assert!(r.landing_time.is_finite() && r.final_release_time.is_finite());
                prop_assert!(r.effort.is_finite() && r.effort >= 0.0);
                prop_assert!(r.max_tip_deflection.is_finite());
                prop_assert!(r.release_position.iter().chain(&r.release_velocity).all(|x| x.is_finite()));
                prop_assert_eq!(r.releases, r.recaptures + 1);
                let o = t.execute(&action).unwrap();
                prop_assert_eq!(o.result[0], r.landing_mm);
            }
            Err(
                FlexError::JointLimit { .. }
                | FlexError::NeverReleased { .. }
                | FlexError::HorizonTooShort { .. }
                | FlexError::Integration { .. },
            ) => {
                prop_assert!(t.execute(&action).is_err());
            }
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
    }
}
