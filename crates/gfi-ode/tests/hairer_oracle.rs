//! Acceptance against Hairer's DOPRI5 as run by SciPy 1.17.1 (`fixtures/ode_oracle.json`) and
//! against the values printed by Hairer's own driver `dr_dop5.f`.
// Bitwise comparisons against oracle values are the point of these tests.
#![allow(clippy::float_cmp, clippy::excessive_precision)]

mod common;

use common::*;
use gfi_ode::{Dopri5, Dopri5Options, OdeError, OutputAt, StiffnessMode};

/// Whether `got` rounds to `printed`, a value Fortran printed as 0.dddddddddd E±ee.
fn within_printed_digits(got: f64, printed: f64) -> bool {
    if printed == 0.0 {
        return got.abs() < 5e-11;
    }
    let e = printed.abs().log10().floor() + 1.0;
    (got - printed).abs() <= 0.5e-10 * 10f64.powf(e) * (1.0 + 1e-6)
}

type Rhs = fn(f64, &[f64], &mut [f64]);
type Problem = (Box<dyn Fn(f64, &[f64], &mut [f64])>, f64, f64, Vec<f64>);

fn problem(name: &str) -> Problem {
    match name {
        "arenstorf" => (Box::new(arenstorf as Rhs), 0.0, ARENSTORF_T, ARENSTORF_Y0.to_vec()),
        "vdp_mu1" => (Box::new(vdp(1.0)), 0.0, 20.0, vec![2.0, 0.0]),
        "sho" => (Box::new(sho as Rhs), 0.0, 10.0, vec![1.0, 0.0]),
        other => panic!("unknown problem {other}"),
    }
}

fn counts(v: &serde_json::Value) -> [u64; 4] {
    ["nfcn", "nstep", "naccpt", "nrejct"].map(|k| v[k].as_u64().unwrap())
}

fn hex_vec(v: &serde_json::Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|s| from_hex(s.as_str().unwrap())).collect()
}

/// Runs the runtime-sized path (the fixed-size path is compared with it bit for bit below).
fn run(name: &str, tol: f64) -> (Vec<f64>, gfi_ode::Stats) {
    let (f, t0, t1, y0) = problem(name);
    let mut solver = Dopri5::new(Dopri5Options::with_tolerance(tol), &y0).unwrap();
    let mut y = y0.clone();
    let mut rhs = |t: f64, y: &Vec<f64>, dy: &mut Vec<f64>| f(t, y, dy);
    let out = solver.integrate(&mut rhs, t0, &mut y, t1).unwrap();
    assert!(out.reached_end);
    assert_eq!(out.t, t1, "must arrive exactly at t_end");
    (y, out.stats)
}

#[test]
fn arenstorf_1e7_matches_hairers_published_counts() {
    let (y, s) = run("arenstorf", 1e-7);
    assert_eq!((s.nfcn, s.nstep, s.naccpt, s.nrejct), (1442, 240, 216, 22));
    assert_eq!(s.rhs_evals, 1442);
    // dr_dop5.f prints y(XEND) = 0.9940021016E+00 0.8911185692E-05. The first matches to all
    // printed digits; the second, a difference of two O(1) numbers, differs from SciPy's (and
    // our) 8.911185472e-6 by 2.2e-13 absolute, i.e. at the 1e-13 level of the O(1) state: the
    // published run was made with another Fortran compiler. The bitwise comparison against
    // SciPy's C translation is in `every_oracle_row_has_identical_counts_and_bitwise_final_state`.
    assert!(within_printed_digits(y[0], 0.9940021016));
    assert!((y[1] - 0.8911185692e-5).abs() < 3e-13);
    // Hairer's WORK(7) on return.
    let h_next = fixture("ode_oracle.json")["hairer_extra_anchors"]["h_next_returned_tol_1e-7"]
        .as_f64()
        .unwrap();
    assert_eq!(s.h_next, h_next);
}

#[test]
fn every_oracle_row_has_identical_counts_and_bitwise_final_state() {
    let oracle = fixture("ode_oracle.json");
    let rows = oracle["results"].as_array().unwrap();
    assert_eq!(rows.len(), 12);
    for row in rows {
        let name = row["problem"].as_str().unwrap();
        let tol = row["tol"].as_f64().unwrap();
        let scipy = &row["scipy_dopri5"];
        let (y, s) = run(name, tol);
        assert_eq!([s.nfcn, s.nstep, s.naccpt, s.nrejct], counts(scipy), "{name} tol {tol}");
        assert_eq!(s.rhs_evals, scipy["nfev_counted"].as_u64().unwrap(), "{name} tol {tol}");
        let expected = hex_vec(&scipy["y_final_hex"]);
        assert_eq!(y, expected, "{name} tol {tol}: final state not bitwise equal");
    }
}

#[test]
fn backward_sho_rows_are_bitwise_equal() {
    let oracle = fixture("ode_oracle.json");
    for (key, tol) in [("1e-06", 1e-6), ("1e-09", 1e-9)] {
        let scipy = &oracle["backward_sho"]["results"][key]["scipy_dopri5"];
        let mut y = vec![10.0_f64.cos(), -(10.0_f64.sin())];
        let mut solver = Dopri5::new(Dopri5Options::with_tolerance(tol), &y).unwrap();
        let mut rhs = |t: f64, y: &Vec<f64>, dy: &mut Vec<f64>| sho(t, y, dy);
        let out = solver.integrate(&mut rhs, 10.0, &mut y, 0.0).unwrap();
        assert_eq!(out.t, 0.0);
        let s = out.stats;
        assert_eq!([s.nfcn, s.nstep, s.naccpt, s.nrejct], counts(scipy), "backward {tol}");
        assert_eq!(y, hex_vec(&scipy["y_final_hex"]), "backward {tol}");
    }
}

#[test]
fn dense_output_replays_dr_dop5() {
    let oracle = fixture("ode_oracle.json");
    let replay = &oracle["hairer_dr_dop5_replay"];
    let published = replay["published"]["dense"].as_array().unwrap();
    let dense = replay["dense"].as_array().unwrap();
    let times: Vec<f64> = (0..=8).map(|i| 2.0 * i as f64).collect();
    let mut got: Vec<(f64, [f64; 4])> = Vec::new();
    let mut solver = Dopri5::new(Dopri5Options::with_tolerance(1e-7), &[0.0; 4]).unwrap();
    let template = [0.0; 4];
    let mut naccpt_at: Vec<u64> = Vec::new();
    {
        let mut obs =
            OutputAt::new(&times, true, &template, |t, y: &[f64; 4]| got.push((t, *y))).unwrap();
        let mut y = ARENSTORF_Y0;
        // Count accepted steps at each print point with a second observer.
        struct Acc<'a>(&'a [f64], usize, &'a mut Vec<u64>);
        impl gfi_ode::Observer<[f64; 4]> for Acc<'_> {
            fn start(&mut self, t0: f64, _y: &[f64; 4]) -> gfi_ode::Control {
                while self.1 < self.0.len() && self.0[self.1] <= t0 {
                    self.2.push(0);
                    self.1 += 1;
                }
                gfi_ode::Control::Continue
            }
            fn step(&mut self, s: &gfi_ode::Step<'_, [f64; 4]>) -> gfi_ode::Control {
                while self.1 < self.0.len() && self.0[self.1] <= s.t {
                    self.2.push(s.naccpt);
                    self.1 += 1;
                }
                gfi_ode::Control::Continue
            }
        }
        let mut both = (&mut obs, Acc(&times, 0, &mut naccpt_at));
        let mut rhs = |t: f64, y: &[f64; 4], dy: &mut [f64; 4]| arenstorf(t, y, dy);
        let out = solver.solve(&mut rhs, 0.0, &mut y, ARENSTORF_T, &mut both).unwrap();
        let s = out.stats;
        assert_eq!((s.nfcn, s.nstep, s.naccpt, s.nrejct), (1442, 240, 216, 22));
    }
    assert_eq!(got.len(), 9);
    for (i, (t, y)) in got.iter().enumerate() {
        let p = published[i].as_array().unwrap();
        assert_eq!(*t, p[0].as_f64().unwrap());
        // Hairer prints 10 significant digits.
        for c in 0..2 {
            let want = p[1 + c].as_f64().unwrap();
            assert!(within_printed_digits(y[c], want), "x={t} y{c}: {} vs {want}", y[c]);
        }
        assert_eq!(naccpt_at[i], p[3].as_u64().unwrap(), "NSTEP at x = {t}");
        // The oracle's full-precision replay of CONTD5.
        let full: Vec<f64> =
            dense[i]["y"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        for c in 0..4 {
            assert!((y[c] - full[c]).abs() <= 1e-15 * full[c].abs().max(1.0), "x={t} y{c}");
        }
    }
}

#[test]
fn fixed_size_path_is_bitwise_equal_to_runtime_path() {
    for tol in [1e-3, 1e-6, 1e-7, 1e-9] {
        let (yv, sv) = run("arenstorf", tol);
        let mut solver = Dopri5::new(Dopri5Options::with_tolerance(tol), &[0.0; 4]).unwrap();
        let mut y = ARENSTORF_Y0;
        let mut rhs = |t: f64, y: &[f64; 4], dy: &mut [f64; 4]| arenstorf(t, y, dy);
        let out = solver.integrate(&mut rhs, 0.0, &mut y, ARENSTORF_T).unwrap();
        assert_eq!(out.stats, sv);
        assert_eq!(y.to_vec(), yv);
    }
}

#[test]
fn given_first_step_reproduces_dopri5f_with_h0() {
    let anchor = &fixture("ode_oracle.json")["hairer_extra_anchors"]["given_h0_1e-4"];
    let opts = Dopri5Options { h0: Some(1e-4), ..Dopri5Options::with_tolerance(1e-7) };
    let mut solver = Dopri5::new(opts, &[0.0; 4]).unwrap();
    let mut y = ARENSTORF_Y0;
    let mut rhs = |t: f64, y: &[f64; 4], dy: &mut [f64; 4]| arenstorf(t, y, dy);
    let s = solver.integrate(&mut rhs, 0.0, &mut y, ARENSTORF_T).unwrap().stats;
    assert_eq!([s.nfcn, s.nstep, s.naccpt, s.nrejct], counts(&anchor["counts"]));
    assert_eq!(s.rhs_evals, 1429, "Hairer's NFCN over-counts the real calls by one here");
    let want: Vec<f64> =
        anchor["y"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    for c in 0..4 {
        // russell_ode quotes dopri5.f to 16 significant digits.
        assert!((y[c] - want[c]).abs() <= 2e-15 * want[c].abs().max(1e-3), "y{c}");
    }
    assert!((s.h_next - anchor["h_next"].as_f64().unwrap()).abs() < 1e-18);
}

#[test]
fn tolerance_1e17_matches_published_counts() {
    let anchor = &fixture("ode_oracle.json")["hairer_extra_anchors"]["tol_1e-17"];
    let mut solver = Dopri5::new(Dopri5Options::with_tolerance(1e-17), &[0.0; 4]).unwrap();
    let mut y = ARENSTORF_Y0;
    let mut rhs = |t: f64, y: &[f64; 4], dy: &mut [f64; 4]| arenstorf(t, y, dy);
    let s = solver.integrate(&mut rhs, 0.0, &mut y, ARENSTORF_T).unwrap().stats;
    assert_eq!([s.nfcn, s.nstep, s.naccpt, s.nrejct], counts(&anchor["counts"]));
    assert_eq!((s.nfcn, s.nstep, s.naccpt, s.nrejct), (126836, 21139, 21137, 0));
}

#[test]
fn van_der_pol_mu_1000_stops_as_stiff_at_the_recorded_point() {
    let anchor = &fixture("ode_oracle.json")["stiffness_detection"];
    let mut solver = Dopri5::new(Dopri5Options::with_tolerance(1e-6), &[0.0; 2]).unwrap();
    let mut y = [2.0, 0.0];
    let mut rhs = |t: f64, y: &[f64; 2], dy: &mut [f64; 2]| vdp(1000.0)(t, y, dy);
    let err = solver.integrate(&mut rhs, 0.0, &mut y, 3000.0).unwrap_err();
    let OdeError::Stiff { t, h_lambda } = err else { panic!("expected Stiff, got {err:?}") };
    assert_eq!(t, anchor["scipy_t_stop"].as_f64().unwrap());
    assert!(h_lambda > 3.25);
    let s = solver.stats();
    assert_eq!([s.nfcn, s.nstep, s.naccpt, s.nrejct], counts(&anchor["scipy_counts"]));
    let want: Vec<f64> =
        anchor["scipy_y"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(y.to_vec(), want, "state at the stiffness stop");
}

#[test]
fn stiffness_warn_mode_records_and_continues() {
    let opts =
        Dopri5Options { stiffness: StiffnessMode::Warn, ..Dopri5Options::with_tolerance(1e-6) };
    let mut solver = Dopri5::new(opts, &[0.0; 2]).unwrap();
    let mut y = [2.0, 0.0];
    let mut rhs = |t: f64, y: &[f64; 2], dy: &mut [f64; 2]| vdp(1000.0)(t, y, dy);
    let out = solver.integrate(&mut rhs, 0.0, &mut y, 5.0).unwrap();
    assert!(out.reached_end);
    assert!(out.stats.stiffness_warnings >= 1);
    assert_eq!(out.stats.first_stiff_t, Some(1.1130205668753292));
}

#[test]
fn one_step_of_exponential_dense_value_at_half() {
    // y' = y, y(0) = 1, one step h = 1 (max_step = h0 = 1 to the end time 1).
    let opts = Dopri5Options {
        h0: Some(1.0),
        rtol: gfi_ode::Tolerance::Scalar(1.0),
        atol: gfi_ode::Tolerance::Scalar(1.0),
        ..Default::default()
    };
    let mut solver = Dopri5::new(opts, &[0.0; 1]).unwrap();
    let mut y = [1.0];
    let mut vals = Vec::new();
    let times = [0.5];
    let template = [0.0];
    let mut obs =
        OutputAt::new(&times, true, &template, |_t, y: &[f64; 1]| vals.push(y[0])).unwrap();
    let out = solver
        .solve(
            &mut |_t: f64, y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = y[0],
            0.0,
            &mut y,
            1.0,
            &mut obs,
        )
        .unwrap();
    assert_eq!(out.stats.naccpt, 1);
    assert_eq!(out.stats.nstep, 1);
    // Hairer's CONTD5 value (dopri5-notes §1.6); the cubic-only bug gives 1.644375.
    let hairer: f64 = 1.64864782380629205;
    assert_eq!(vals.len(), 1);
    let ulp = hairer.to_bits().abs_diff(vals[0].to_bits());
    assert!(ulp <= 1, "dense value {} is {ulp} ulp from Hairer's {hairer}", vals[0]);
}
