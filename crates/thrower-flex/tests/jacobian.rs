//! The analytic Jacobian of the chain ([`Chain::jacobian`]) against central finite differences
//! of [`Chain::rhs`], at several N, every variant, both mass models, with and without the clamp
//! block, the ball flying and seated at the tip, on random states and clamp motions.
//!
//! Tolerance: central differences with steps δ = 1e-6·max(1, |y_k|) err by about
//! δ²|f‴|/6 (truncation, relative 1e-12 for these smooth trigonometric right-hand sides) plus
//! ε|f|/δ ≈ 2e-10·|f| (rounding of f, |f| the largest derivative at the state), so an entry may
//! be off by ~1e-9 of the column's largest entry plus ~1e-9 of |f|; the test allows 1e-6 of
//! both (measured worst: 2e-9; three orders of margin; a wrong term — a sign, a factor 2, a missing spring — is off by
//! order 1 of its column).

use gfi_ode::State;
use thrower_flex::{
    BaseState, Chain, ChainSpec, ChainState, Clamp, CupFace, MassModel, StickParams, Variant,
};

fn check<const N: usize>() {
    let mut seed = 0x2545_f491_4f6c_dd1d_u64 ^ (N as u64).wrapping_mul(0x9e37_79b9);
    let mut next = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut worst = 0.0_f64;
    for variant in [Variant::P, Variant::C, Variant::C2k] {
        for mass_model in [MassModel::Rods, MassModel::Lumped] {
            for clamp in [Clamp::Rigid, Clamp::Block { stiffness: 40.0, damping: 0.05 }] {
                if variant == Variant::P && clamp != Clamp::Rigid {
                    continue;
                }
                let stick = StickParams {
                    segments: N,
                    variant,
                    mass_model,
                    clamp,
                    ..StickParams::default()
                };
                let Ok(spec) = ChainSpec::new(stick, 0.0577, 9.81) else { continue };
                for face in [CupFace::Forward, CupFace::Upper] {
                    let chain = Chain::<N>::new(&spec, face).unwrap();
                    let n = chain.state_dim();
                    for _ in 0..6 {
                        let phi = next();
                        let (sp, cp) = phi.sin_cos();
                        let base = BaseState {
                            r: [next(), next()],
                            v: [next(), next()],
                            a: [30.0 * next(), 30.0 * next()],
                            phi,
                            phi_dot: 5.0 * next(),
                            phi_ddot: 50.0 * next(),
                            cos_phi: cp,
                            sin_phi: sp,
                        };
                        let th: [f64; N] =
                            std::array::from_fn(|j| phi + 0.3 * next() + 0.05 * j as f64);
                        let om: [f64; N] = std::array::from_fn(|_| 8.0 * next());
                        let y = ChainState::new(spec.first(), &th, &om);
                        for attached in [false, true] {
                            assert!(chain.has_analytic_jacobian(attached));
                            let mut jac = vec![0.0; n * n];
                            assert!(chain.jacobian(&base, &y, attached, &mut jac));
                            let mut f0 = y;
                            chain.rhs(&base, &y, &mut f0, attached);
                            let fmax = f0.as_slice().iter().fold(0.0_f64, |m, v| m.max(v.abs()));
                            for k in 0..n {
                                let yk = y.as_slice()[k];
                                let d = 1e-6 * yk.abs().max(1.0);
                                let (mut yp, mut ym) = (y, y);
                                yp.as_mut_slice()[k] = yk + d;
                                ym.as_mut_slice()[k] = yk - d;
                                let (mut fp, mut fm) = (y, y);
                                chain.rhs(&base, &yp, &mut fp, attached);
                                chain.rhs(&base, &ym, &mut fm, attached);
                                let col: Vec<f64> = (0..n)
                                    .map(|i| (fp.as_slice()[i] - fm.as_slice()[i]) / (2.0 * d))
                                    .collect();
                                let an = &jac[k * n..(k + 1) * n];
                                let cmax =
                                    col.iter().chain(an).fold(0.0_f64, |m, v| m.max(v.abs()));
                                for i in 0..n {
                                    let err = (an[i] - col[i]).abs();
                                    worst = worst.max(err / (cmax + fmax));
                                    assert!(
                                        err <= 1e-6 * (cmax + fmax),
                                        "N = {N} {variant:?} {mass_model:?} {clamp:?} {face:?} \
                                         attached {attached}: J[{i}, {k}] analytic {} central \
                                         differences {}",
                                        an[i],
                                        col[i]
                                    );
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    assert!(worst < 1e-6, "N = {N}: worst relative error {worst:e}");
}

#[test]
fn the_analytic_jacobian_is_the_central_difference_one() {
    check::<1>();
    check::<2>();
    check::<3>();
    check::<6>();
    check::<13>();
    check::<32>();
}

#[test]
fn a_ball_seated_off_the_tip_is_left_to_finite_differences() {
    let spec = ChainSpec::new(
        StickParams { segments: 6, variant: Variant::C2k, ..StickParams::default() },
        0.0577,
        9.81,
    )
    .unwrap();
    let chain = Chain::<6>::new(&spec, CupFace::Forward).unwrap().with_ball_offset(0.01).unwrap();
    assert!(chain.has_analytic_jacobian(false));
    assert!(!chain.has_analytic_jacobian(true));
    let y = ChainState::new(0, &[0.1; 6], &[0.0; 6]);
    let base = BaseState {
        r: [0.0; 2],
        v: [0.0; 2],
        a: [0.0; 2],
        phi: 0.1,
        phi_dot: 0.0,
        phi_ddot: 0.0,
        cos_phi: 0.1_f64.cos(),
        sin_phi: 0.1_f64.sin(),
    };
    let mut jac = vec![0.0; 144];
    assert!(!chain.jacobian(&base, &y, true, &mut jac));
    assert!(chain.jacobian(&base, &y, false, &mut jac));
    // Too short a buffer: refused, not a panic.
    assert!(!chain.jacobian(&base, &y, false, &mut jac[..10]));
}
