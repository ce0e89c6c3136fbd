//! Acceptance of `Radau5` against Hairer's own RADAU5 (`fixtures/radau5_oracle.json`: his
//! `radau5.f` compiled with gfortran, counts, final states and CONTR5 dense output bit for bit)
//! and against reference solutions of the classic stiff problems (`fixtures/stiff_oracle.json`:
//! SciPy's Radau at rtol 1e-12, checked against LSODA), with Dopri5's cost beside.
// Bitwise comparisons against oracle values are the point of these tests.
#![allow(clippy::float_cmp, clippy::excessive_precision)]

mod common;

use common::stiff::*;
use common::{fixture, from_hex};
use gfi_ode::{
    Dopri5, Dopri5Options, JacobianMut, OdeError, OutputAt, Radau5, Radau5Options, Radau5Stats,
    SecondOrder, StiffSystem, StiffnessMode, Tolerance, WithJacobian,
};
use nalgebra::SVector;

/// A problem of the oracle files, on runtime-sized states.
struct Problem {
    y0: Vec<f64>,
    t_end: f64,
    eps: f64,
    kind: &'static str,
    analytic: bool,
}

impl StiffSystem<Vec<f64>> for Problem {
    fn rhs(&mut self, _t: f64, y: &Vec<f64>, f: &mut Vec<f64>) {
        match self.kind {
            "vdp" => vdp(self.eps, y, f),
            "robertson" => robertson(y, f),
            "chain" => chain(_t, y, f),
            _ => hires(y, f),
        }
    }
    fn jacobian(&mut self, _t: f64, y: &Vec<f64>, j: &mut JacobianMut<'_>) -> bool {
        if !self.analytic {
            return false;
        }
        match self.kind {
            "vdp" => vdp_jac(self.eps, y, j),
            "robertson" => robertson_jac(y, j),
            "chain" => chain_jac(y.len() / 2, j),
            _ => return false,
        }
        true
    }
}

fn problem(name: &str, analytic: bool) -> Problem {
    match name {
        "van_der_pol_eps1e-6" => {
            Problem { y0: vec![2.0, -2.0 / 3.0], t_end: 2.0, eps: 1e-6, kind: "vdp", analytic }
        }
        "van_der_pol_eps1e-3" => {
            Problem { y0: vec![2.0, 0.0], t_end: 2.0, eps: 1e-3, kind: "vdp", analytic }
        }
        "robertson" => {
            Problem { y0: vec![1.0, 0.0, 0.0], t_end: 4.0e6, eps: 0.0, kind: "robertson", analytic }
        }
        "hires" => {
            Problem { y0: HIRES_Y0.to_vec(), t_end: HIRES_T, eps: 0.0, kind: "hires", analytic }
        }
        "chain4" => Problem { y0: vec![0.0; 8], t_end: 10.0, eps: 0.0, kind: "chain", analytic },
        other => panic!("unknown problem {other}"),
    }
}

fn hex_vec(v: &serde_json::Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|s| from_hex(s.as_str().unwrap())).collect()
}

fn counts(s: &Radau5Stats) -> [u64; 7] {
    [s.nfcn, s.njac, s.nstep, s.naccpt, s.nrejct, s.ndec, s.nsol]
}

#[test]
fn every_radau5_oracle_row_has_hairers_counts_and_bits() {
    let oracle = fixture("radau5_oracle.json");
    let rows = oracle["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 20);
    for row in rows {
        let name = row["problem"].as_str().unwrap();
        let analytic = row["jacobian"] == "analytic";
        let (rtol, atol) = (row["rtol"].as_f64().unwrap(), row["atol"].as_f64().unwrap());
        let (m1, m2) = (row["m1"].as_u64().unwrap() as usize, row["m2"].as_u64().unwrap() as usize);
        let label = format!("{name} {} rtol {rtol:e} m1 {m1} m2 {m2}", row["jacobian"]);
        let mut p = problem(name, analytic);
        let dense = row["dense"].as_array().unwrap();
        let times: Vec<f64> = dense.iter().map(|d| d["t"].as_f64().unwrap()).collect();
        let mut got: Vec<(f64, Vec<f64>, u64)> = Vec::new();
        let mut y = p.y0.clone();
        let opts = Radau5Options {
            second_order: (m1 > 0).then_some(SecondOrder { m1, m2 }),
            ..Radau5Options::with_tolerances(rtol, atol)
        };
        let mut solver = Radau5::new(opts, &y).unwrap();
        // Output at the oracle's times, with the accepted-step count at each (a second observer).
        let naccpt = std::cell::Cell::new(0u64);
        struct Count<'a>(&'a std::cell::Cell<u64>);
        impl gfi_ode::Observer<Vec<f64>> for Count<'_> {
            fn step(&mut self, s: &gfi_ode::Step<'_, Vec<f64>>) -> gfi_ode::Control {
                self.0.set(s.naccpt);
                gfi_ode::Control::Continue
            }
        }
        let out = {
            let tpl = y.clone();
            let mut obs = OutputAt::new(&times, true, &tpl, |t, v: &Vec<f64>| {
                got.push((t, v.clone(), naccpt.get()))
            })
            .unwrap();
            let mut both = (Count(&naccpt), &mut obs);
            let t_end = p.t_end;
            solver.solve(&mut p, 0.0, &mut y, t_end, &mut both).unwrap()
        };
        assert!(out.reached_end && out.t == p.t_end, "{label}");
        let want: Vec<u64> = ["nfcn", "njac", "nstep", "naccpt", "nrejct", "ndec", "nsol"]
            .iter()
            .map(|k| row[k].as_u64().unwrap())
            .collect();
        assert_eq!(counts(&out.stats).to_vec(), want, "{label}: counts");
        assert_eq!(y, hex_vec(&row["y_final_hex"]), "{label}: final state");
        assert_eq!(out.stats.h_next, from_hex(row["h_final_hex"].as_str().unwrap()), "{label}: H");
        assert_eq!(got.len(), dense.len(), "{label}");
        for ((t, v, acc), d) in got.iter().zip(dense) {
            assert_eq!(*t, d["t"].as_f64().unwrap());
            assert_eq!(*acc, d["naccpt"].as_u64().unwrap(), "{label}: steps before t = {t}");
            assert_eq!(*v, hex_vec(&d["y_hex"]), "{label}: dense output at t = {t}");
        }
    }
}

/// Max over the oracle's output times and components of |y − y_ref| / (atol + rtol·|y_ref|),
/// the error in units of the requested tolerance (values below 1e-10 count absolutely, as the
/// oracle's note says).
fn scaled_error(name: &str, rtol: f64, atol: f64) -> (f64, Radau5Stats) {
    let oracle = fixture("stiff_oracle.json");
    let case = oracle["cases"].as_array().unwrap().iter().find(|c| c["name"] == name).unwrap();
    let times: Vec<f64> =
        case["t"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    let refs: Vec<Vec<f64>> = case["y"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect())
        .collect();
    let mut p = problem(name, true);
    let mut y = p.y0.clone();
    let y0: Vec<f64> = case["y0"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(y, y0);
    let mut solver = Radau5::new(Radau5Options::with_tolerances(rtol, atol), &y).unwrap();
    let mut worst: f64 = 0.0;
    let mut k = 0;
    let tpl = y.clone();
    let out = {
        let mut obs = OutputAt::new(&times, true, &tpl, |_t, v: &Vec<f64>| {
            for (a, b) in v.iter().zip(&refs[k]) {
                worst = worst.max((a - b).abs() / (atol + rtol * b.abs()));
            }
            k += 1;
        })
        .unwrap();
        let t_end = p.t_end;
        solver.solve(&mut p, 0.0, &mut y, t_end, &mut obs).unwrap()
    };
    assert_eq!(k, times.len());
    (worst, out.stats)
}

#[test]
fn accuracy_against_the_stiff_reference_shrinks_with_the_tolerance() {
    // (problem, atol / rtol, the bound on the scaled error). Radau5's internal tolerance is
    // 0.1·rtol^(2/3), so the global error in units of rtol is O(1)–O(100); the bounds are the
    // measured maxima rounded up (see docs/gfi-ode.md).
    let cases = [
        ("van_der_pol_eps1e-6", 1.0, 30.0),
        ("van_der_pol_eps1e-3", 1.0, 30.0),
        ("robertson", 1e-6, 30.0),
        ("hires", 1e-4, 30.0),
    ];
    for (name, atol_ratio, bound) in cases {
        let mut errs = Vec::new();
        for tol in [1e-4, 1e-6, 1e-8] {
            let (e, s) = scaled_error(name, tol, tol * atol_ratio);
            let abs_err = e * tol;
            errs.push(abs_err);
            assert!(e <= bound, "{name} at {tol:e}: scaled error {e}");
            // A stiff solver: a few hundred steps, not hundreds of thousands.
            assert!(s.naccpt < 1200 && s.nfcn < 10_000, "{name} at {tol:e}: {s:?}");
        }
        assert!(errs[1] < errs[0] && errs[2] < errs[1], "{name}: errors {errs:?} do not shrink");
    }
}

#[test]
fn dopri5_needs_far_more_work_or_stops_as_stiff() {
    // Van der Pol ε = 1e-3 at 1e-6: Dopri5 (stiffness test off) against Radau5.
    let mut y = [2.0, 0.0];
    let mut d = Dopri5::new(
        Dopri5Options { stiffness: StiffnessMode::Off, ..Dopri5Options::with_tolerance(1e-6) },
        &y,
    )
    .unwrap();
    let ds = d
        .integrate(&mut |_t, y: &[f64; 2], f: &mut [f64; 2]| vdp(1e-3, y, f), 0.0, &mut y, 2.0)
        .unwrap()
        .stats;
    let mut yr = [2.0, 0.0];
    let mut r = Radau5::new(Radau5Options::with_tolerance(1e-6), &yr).unwrap();
    let rs = r
        .integrate(
            &mut WithJacobian(
                |_t, y: &[f64; 2], f: &mut [f64; 2]| vdp(1e-3, y, f),
                |_t, y: &[f64; 2], j: &mut JacobianMut<'_>| vdp_jac(1e-3, y, j),
            ),
            0.0,
            &mut yr,
            2.0,
        )
        .unwrap()
        .stats;
    assert!((y[0] - yr[0]).abs() < 1e-4, "{y:?} vs {yr:?}");
    // Measured: Dopri5 8732 evaluations and 1426 steps, Radau5 2352 and 291 (ε = 1e-3 is only
    // mildly stiff on [0, 2]).
    assert!(ds.nfcn > 3 * rs.nfcn, "dopri5 {ds:?} vs radau5 {rs:?}");
    assert!(ds.naccpt > 4 * rs.naccpt, "dopri5 {ds:?} vs radau5 {rs:?}");

    // ε = 1e-6: Dopri5's stiffness test stops it early; without the test it spends its whole
    // budget of 100 000 steps before t = 0.5 (Radau5: 469 steps to t = 2).
    let vdp6 = |_t, y: &[f64; 2], f: &mut [f64; 2]| vdp(1e-6, y, f);
    let mut y = [2.0, -2.0 / 3.0];
    let mut d = Dopri5::new(Dopri5Options::with_tolerance(1e-6), &y).unwrap();
    let e = d.integrate(&mut { vdp6 }, 0.0, &mut y, 2.0).unwrap_err();
    assert!(matches!(e, OdeError::Stiff { t, .. } if t < 0.01), "{e:?}");
    let mut y = [2.0, -2.0 / 3.0];
    let mut d = Dopri5::new(
        Dopri5Options { stiffness: StiffnessMode::Off, ..Dopri5Options::with_tolerance(1e-6) },
        &y,
    )
    .unwrap();
    let e = d.integrate(&mut { vdp6 }, 0.0, &mut y, 2.0).unwrap_err();
    assert!(matches!(e, OdeError::TooManySteps { t, .. } if t < 0.5), "{e:?}");
    // Robertson: stiff at once.
    let mut y = [1.0, 0.0, 0.0];
    let mut d = Dopri5::new(
        Dopri5Options { atol: Tolerance::Scalar(1e-12), ..Dopri5Options::with_tolerance(1e-6) },
        &y,
    )
    .unwrap();
    let e = d
        .integrate(&mut |_t, y: &[f64; 3], f: &mut [f64; 3]| robertson(y, f), 0.0, &mut y, 4e6)
        .unwrap_err();
    assert!(matches!(e, OdeError::Stiff { .. }), "{e:?}");
}

#[test]
fn fixed_size_paths_agree_with_the_runtime_path_bit_for_bit() {
    let opts = Radau5Options::with_tolerances(1e-6, 1e-12);
    // Vec<f64> (analytic Jacobian).
    let mut p = problem("robertson", true);
    let mut yv = p.y0.clone();
    let sv = Radau5::new(opts.clone(), &yv).unwrap().integrate(&mut p, 0.0, &mut yv, 4e6).unwrap();
    // [f64; 3].
    let mut ya = [1.0, 0.0, 0.0];
    let sa = Radau5::new(opts.clone(), &ya)
        .unwrap()
        .integrate(
            &mut WithJacobian(
                |_t, y: &[f64; 3], f: &mut [f64; 3]| robertson(y, f),
                |_t, y: &[f64; 3], j: &mut JacobianMut<'_>| robertson_jac(y, j),
            ),
            0.0,
            &mut ya,
            4e6,
        )
        .unwrap();
    // SVector and DVector.
    let mut ys = SVector::<f64, 3>::new(1.0, 0.0, 0.0);
    let ss = Radau5::new(opts.clone(), &ys)
        .unwrap()
        .integrate(
            &mut WithJacobian(
                |_t, y: &SVector<f64, 3>, f: &mut SVector<f64, 3>| {
                    robertson(y.as_slice(), f.as_mut_slice())
                },
                |_t, y: &SVector<f64, 3>, j: &mut JacobianMut<'_>| robertson_jac(y.as_slice(), j),
            ),
            0.0,
            &mut ys,
            4e6,
        )
        .unwrap();
    let mut yd = nalgebra::DVector::from_vec(vec![1.0, 0.0, 0.0]);
    let sd = Radau5::new(opts, &yd)
        .unwrap()
        .integrate(
            &mut WithJacobian(
                |_t, y: &nalgebra::DVector<f64>, f: &mut nalgebra::DVector<f64>| {
                    robertson(y.as_slice(), f.as_mut_slice())
                },
                |_t, y: &nalgebra::DVector<f64>, j: &mut JacobianMut<'_>| {
                    robertson_jac(y.as_slice(), j)
                },
            ),
            0.0,
            &mut yd,
            4e6,
        )
        .unwrap();
    assert_eq!(sv.stats, sa.stats);
    assert_eq!(sv.stats, ss.stats);
    assert_eq!(sv.stats, sd.stats);
    assert_eq!(yv, ya.to_vec());
    assert_eq!(yv, ys.as_slice().to_vec());
    assert_eq!(yv, yd.as_slice().to_vec());
}
