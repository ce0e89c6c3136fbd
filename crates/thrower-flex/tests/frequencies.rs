//! Small oscillations and buckling of the chain against the reference tables (notes §3a, §3c,
//! §8.1–8.4, §8.7), all through faer's generalized symmetric eigensolver.
#![allow(clippy::float_cmp)] // the fixtures mark missing entries with -1, compared exactly.

mod common;

use common::{num, nums, reference, rel};
use thrower_flex::linear::{
    buckling_self_weight, buckling_tip_load, generalized_symmetric, nondimensional_frequencies,
};
use thrower_flex::{ChainSpec, Dissipation, MassModel, StickParams, Variant};

fn omega(n: usize, v: Variant, m: MassModel, r: f64) -> Vec<f64> {
    nondimensional_frequencies(n, v, m, r).unwrap()
}

#[test]
fn n3_frequencies_of_each_variant_with_and_without_tip_mass() {
    let f = reference();
    let t = &f["chain_n3_frequencies"];
    for (key, v) in [("c", Variant::C), ("c2k", Variant::C2k), ("p", Variant::P)] {
        for (rk, r) in [("r0", 0.0), ("r025", 0.25)] {
            let want = nums(&t[key][rk]);
            let got = omega(3, v, MassModel::Rods, r);
            assert_eq!(got.len(), want.len(), "{key} {rk}: mode count");
            for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                assert!(rel(*g, *w) < 1e-6, "{key} {rk} mode {}: {g} vs {w}", i + 1);
            }
        }
    }
}

#[test]
fn mode1_ratio_table_for_every_variant_and_mass_model() {
    let f = reference();
    let eb = nums(&f["euler_bernoulli"]["omega"])[0];
    let missing = num(&f["chain_mode1_ratio"]["missing_marker"]);
    let cols = [
        (Variant::C, MassModel::Rods),
        (Variant::C, MassModel::Lumped),
        (Variant::P, MassModel::Rods),
        (Variant::C2k, MassModel::Rods),
        (Variant::C2k, MassModel::Lumped),
    ];
    for row in f["chain_mode1_ratio"]["rows"].as_array().unwrap() {
        let row = nums(row);
        let n = row[0] as usize;
        for (i, &(v, m)) in cols.iter().enumerate() {
            let want = row[i + 1];
            if want == missing {
                assert!(nondimensional_frequencies(n, v, m, 0.0).is_err(), "P needs N >= 2");
                continue;
            }
            let got = omega(n, v, m, 0.0)[0] / eb;
            // The table is printed to 4 decimals (5 for 0.99955, 0.99989, 0.99979).
            let five = ((want * 1e4).round() - want * 1e4).abs() > 1e-6;
            let digits = if five { 5e-6 } else { 5e-5 };
            assert!((got - want).abs() <= digits + 1e-12, "N = {n} {v:?} {m:?}: {got} vs {want}");
        }
    }
}

#[test]
fn convergence_to_euler_bernoulli_at_the_stated_rates() {
    let f = reference();
    let eb = nums(&f["euler_bernoulli"]["omega"]);
    let eb_r = nums(&f["tip_mass_roots"]["eb_r025_omega"]);
    // The EB anchors are (beta L)^2 of the printed roots.
    let beta = nums(&f["euler_bernoulli"]["beta_l"]);
    for i in 0..3 {
        assert!(rel(beta[i] * beta[i], eb[i]) < 2e-7);
    }
    let rate = |v: Variant, r: f64, target: f64| {
        let e = |n| (omega(n, v, MassModel::Rods, r)[0] - target).abs() / target;
        [(e(16) / e(32)).log2(), (e(32) / e(64)).log2()]
    };
    let c2k = num(&f["convergence_rates"]["c2k_order"]);
    let c = num(&f["convergence_rates"]["c_order"]);
    let p = num(&f["convergence_rates"]["p_order"]);
    for (r, target) in [(0.0, eb[0]), (0.25, eb_r[0])] {
        for o in rate(Variant::C2k, r, target) {
            assert!((o - c2k).abs() < 0.1, "C2k order {o} at R = {r}");
        }
        for o in rate(Variant::C, r, target) {
            assert!((o - c).abs() < 0.1, "C order {o} at R = {r}");
        }
        for o in rate(Variant::P, r, target) {
            assert!((o - p).abs() < 0.1, "P order {o} at R = {r}");
        }
    }
    // Richardson extrapolation of C2k (O(1/N²)) lands on the EB root and the tip-mass root.
    for (r, target, tol) in [(0.0, eb[0], 2e-7), (0.25, eb_r[0], 2e-7)] {
        let (a, b) = (
            omega(32, Variant::C2k, MassModel::Rods, r)[0],
            omega(64, Variant::C2k, MassModel::Rods, r)[0],
        );
        let extrapolated = (4.0 * b - a) / 3.0;
        assert!(rel(extrapolated, target) < tol, "R = {r}: {extrapolated} vs {target}");
    }
    // P with R = 0.75: errors 5.3 %, 2.6 %, 1.3 % at N = 16, 32, 64 (printed to 2 digits).
    let pr = &f["convergence_rates"]["p_r075"];
    let r075 = f["tip_mass_roots"]["rows"].as_array().unwrap();
    let _ = r075;
    // EB with R = 0.75 from the frequency equation, by bisection on
    // 1 + cos b cosh b + R b (cos b sinh b − sin b cosh b) = 0 in [1.247917, 1.419964] (the
    // R = 1 and R = 0.5 roots bracket it).
    let feq =
        |b: f64| 1.0 + b.cos() * b.cosh() + 0.75 * b * (b.cos() * b.sinh() - b.sin() * b.cosh());
    let (mut lo, mut hi) = (1.247917, 1.419964);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if (feq(lo) > 0.0) == (feq(mid) > 0.0) { lo = mid } else { hi = mid }
    }
    let w075 = lo * lo;
    for (n, e) in nums(&pr["n"]).iter().zip(nums(&pr["omega1_error"])) {
        let got = omega(*n as usize, Variant::P, MassModel::Rods, 0.75)[0] / w075 - 1.0;
        assert!((got - e).abs() < 0.0005 + 1e-12, "P N = {n}: error {got} vs {e}");
    }
}

#[test]
fn tip_mass_roots_are_the_limit_of_the_chain() {
    let f = reference();
    // C2k at N = 64, Richardson with N = 32, against every tabulated first and second root.
    for row in f["tip_mass_roots"]["rows"].as_array().unwrap() {
        let r = num(&row["r"]);
        let a = omega(32, Variant::C2k, MassModel::Rods, r);
        let b = omega(64, Variant::C2k, MassModel::Rods, r);
        for (m, key) in [(0, "omega1"), (1, "omega2")] {
            let x = (4.0 * b[m] - a[m]) / 3.0;
            let want = num(&row[key]);
            // Printed to 6 significant digits.
            assert!(rel(x, want) < 1e-5, "R = {r} mode {}: {x} vs {want}", m + 1);
            let beta = num(&row[if m == 0 { "beta1" } else { "beta2" }]);
            assert!(rel(x.sqrt(), beta) < 1e-5, "R = {r}: beta {} vs {beta}", x.sqrt());
        }
    }
}

#[test]
fn n48_c2k_frequencies() {
    let f = reference();
    let t = &f["chain_n48_c2k"];
    let eb = nums(&f["euler_bernoulli"]["omega"]);
    for (rk, r) in [("r0", 0.0), ("r025", 0.25)] {
        let got = omega(48, Variant::C2k, MassModel::Rods, r);
        for (i, w) in nums(&t[rk]).iter().enumerate() {
            assert!((got[i] - w).abs() <= 5e-6, "{rk} mode {}: {} vs {w}", i + 1, got[i]);
        }
    }
    let within = num(&t["mode1_within"]);
    let got = omega(48, Variant::C2k, MassModel::Rods, 0.0)[0];
    assert!(rel(got, eb[0]) < within);
}

#[test]
fn buckling_loads() {
    let f = reference();
    let b = &f["buckling"];
    let missing = -1.0;
    for row in b["rows"].as_array().unwrap() {
        let row = nums(row);
        let n = row[0] as usize;
        for (i, v) in [Variant::C, Variant::C2k, Variant::P].into_iter().enumerate() {
            if row[i + 1] == missing {
                assert!(buckling_tip_load(n, v).is_err());
                continue;
            }
            let got = buckling_tip_load(n, v).unwrap();
            assert!(
                (got - row[i + 1]).abs() <= 5e-7 + 1e-12,
                "N = {n} {v:?}: {got} vs {}",
                row[i + 1]
            );
        }
    }
    // Variant C, any N: the closed form 4N² sin²(π/(4N + 2)).
    let tol = num(&b["c_closed_form_tolerance"]);
    for n in [1usize, 2, 3, 5, 7, 12, 20, 33, 48, 64] {
        let nn = n as f64;
        let s = (std::f64::consts::PI / (4.0 * nn + 2.0)).sin();
        let want = 4.0 * nn * nn * s * s;
        let got = buckling_tip_load(n, Variant::C).unwrap();
        assert!(rel(got, want) < tol, "N = {n}: {got} vs {want}");
    }
    // C2k at N = 64 within 0.01 % of Euler's π²/4.
    let euler = num(&b["euler"]);
    assert!(rel(euler, std::f64::consts::PI.powi(2) / 4.0) < 1e-6);
    let got = buckling_tip_load(64, Variant::C2k).unwrap();
    assert!(rel(got, euler) < num(&b["c2k_n64_within"]), "{got}");
    // Greenhill's self-weight column (optional check of the notes): C2k at N = 64.
    let green = num(&b["greenhill_self_weight"]);
    let got = buckling_self_weight(64, Variant::C2k).unwrap();
    assert!(rel(got, green) < 2e-3, "self weight {got} vs {green}");
}

#[test]
fn physical_steel_stick_frequencies() {
    let f = reference();
    let p = &f["physical_stick"];
    for (key, v) in [("c", Variant::C), ("c2k", Variant::C2k), ("p", Variant::P)] {
        let stick = StickParams {
            length: num(&p["length"]),
            ei: num(&p["ei"]),
            mu: num(&p["mu"]),
            segments: 3,
            variant: v,
            mass_model: MassModel::Rods,
            dissipation: Dissipation::None,
            clamp: thrower_flex::Clamp::Rigid,
            rest_curvature: 0.0,
        };
        for (with_ball, table) in [(false, "f1_n3_bare"), (true, "f1_n3_ball")] {
            let m = if with_ball { num(&p["ball_mass"]) } else { 0.0 };
            let spec = ChainSpec::new(stick, m, 0.0).unwrap();
            let modes = thrower_flex::linear::modes(&spec, &[0.0; 3], true, false).unwrap();
            let hz = modes.omega[0] / (2.0 * std::f64::consts::PI);
            let want = num(&p[table][key]);
            // Printed to 3 decimals; the C-with-ball entry (0.673) is ours 0.67352, half a unit
            // of the last digit off (truncated rather than rounded), so allow one unit.
            assert!((hz - want).abs() <= 1e-3, "{key} {table}: {hz} vs {want}");
        }
    }
    // The continuum: EB root (no ball) and the tip-mass root at R = M/(μL) = 0.227 (ball).
    let stick = StickParams { dissipation: Dissipation::None, ..StickParams::default() };
    let scale = stick.frequency_scale() / (2.0 * std::f64::consts::PI);
    let eb = nums(&f["euler_bernoulli"]["omega"])[0];
    assert!((eb * scale - num(&p["f1_continuum_bare"])).abs() < 5e-4);
    let r = num(&p["ball_mass"]) / (num(&p["mu"]) * num(&p["length"]));
    assert!((r - num(&p["r"])).abs() < 5e-4);
    // Defaults are the notes' steel strip: EI, μ, λ, α.
    assert!((stick.ei - num(&p["ei"])).abs() < 5e-4);
    assert!((stick.mu - num(&p["mu"])).abs() < 5e-5);
    let g = num(&p["gravity"]);
    let lambda = stick.mu * g * stick.length.powi(3) / stick.ei;
    let alpha = num(&p["ball_mass"]) * g * stick.length.powi(2) / stick.ei;
    assert!((lambda - num(&p["lambda"])).abs() < 5e-4);
    assert!((alpha - num(&p["alpha"])).abs() < 5e-4);
    // The continuum with the ball, from a fine C2k chain extrapolated.
    let spec = |n| {
        ChainSpec::new(
            StickParams { segments: n, variant: Variant::C2k, ..stick },
            num(&p["ball_mass"]),
            0.0,
        )
        .unwrap()
    };
    let w = |n| thrower_flex::linear::modes(&spec(n), &vec![0.0; n], true, false).unwrap().omega[0];
    let x = (4.0 * w(64) - w(32)) / 3.0 / (2.0 * std::f64::consts::PI);
    assert!((x - num(&p["f1_continuum_ball"])).abs() < 5e-4, "{x}");
}

#[test]
fn faer_qz_agrees_with_the_cholesky_reduction() {
    // Two faer routes to the same pencil: Cholesky + self-adjoint EVD, and the general QZ.
    let spec = ChainSpec::new(
        StickParams {
            segments: 6,
            variant: Variant::C2k,
            dissipation: Dissipation::None,
            ..StickParams::default()
        },
        0.0577,
        9.81,
    )
    .unwrap();
    let theta = [-0.1, -0.25, -0.4, -0.5, -0.6, -0.65];
    let m = spec.mass_matrix(&theta, true);
    let k = spec.potential_hessian(&theta, true);
    let ours = generalized_symmetric(&k, &m).unwrap();
    let qz = k.generalized_eigen(&m).unwrap();
    let mut lam: Vec<f64> = (0..6)
        .map(|i| {
            let (a, b) = (qz.S_a()[i], qz.S_b()[i]);
            (a / b).re
        })
        .collect();
    lam.sort_by(f64::total_cmp);
    for (a, b) in ours.values.iter().zip(&lam) {
        assert!(rel(*a, *b) < 1e-10, "{a} vs {b}");
    }
    // M-orthonormal eigenvectors.
    let v = &ours.vectors;
    let vtmv = v.transpose() * &m * v;
    for i in 0..6 {
        for j in 0..6 {
            let want = if i == j { 1.0 } else { 0.0 };
            assert!((vtmv[(i, j)] - want).abs() < 1e-10);
        }
    }
}
