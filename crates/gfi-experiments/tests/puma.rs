//! The flexible-PUMA experiment: bit-identical at one and two threads on a tiny configuration
//! (outputs written, figures readable); the strategy classes on constructed commands; the
//! learned-range definition on constructed landings; the teachers land where they were aimed;
//! the references and the study keep their stated invariants.

// Commands and curve points are compared bit for bit: they are pure functions of the inputs.
#![allow(clippy::float_cmp)]

use gfi_experiments::puma::{
    PumaConfig, PumaLearner, Strategy, Thrower, classify, ramp, run, teachers,
};
use gfi_experiments::stats::learned_range;
use thrower_flex::{ACTION_DIM, FlexConfig};

/// Everything small: 1 run of 6 iterations per learner, tiny searches, one damping value.
fn tiny() -> PumaConfig {
    let mut c = PumaConfig::quick();
    c.runs = 1;
    c.iterations = 6;
    c.checkpoint_every = 3;
    c.random_search = 60;
    c.monotone.samples = 40;
    c.monotone.starts = 1;
    c.monotone.max_throws = 30;
    c.damping = vec![0.02];
    c.timing_trials = 5;
    c
}

fn in_pool(threads: usize, cfg: &PumaConfig) -> gfi_experiments::puma::Puma {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
    pool.install(|| run(cfg)).expect("run")
}

/// The results without the wall-clock section, as JSON.
fn bits(p: &gfi_experiments::puma::Puma) -> String {
    let mut v = serde_json::to_value(p).expect("json");
    v.as_object_mut().expect("object").remove("timing");
    serde_json::to_string(&v).expect("json")
}

#[test]
fn one_thread_and_two_threads_give_identical_bits_and_complete_outputs() {
    let cfg = tiny();
    let (a, b) = (in_pool(1, &cfg), in_pool(2, &cfg));
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.timing.threads, 1);
    assert_eq!(b.timing.threads, 2);
    // Every learner ran, with a curve point at 0, 3 and 6 iterations.
    assert_eq!(a.learners.len(), 5);
    for r in &a.learners {
        assert_eq!(r.runs.len(), 1);
        let its: Vec<u64> = r.runs[0].curve.iter().map(|c| c.0).collect();
        assert_eq!(its, vec![0, 3, 6]);
        // Teachers plus one entry per iteration.
        assert_eq!(r.runs[0].entries.len(), 3 + 6);
        assert!(r.runs[0].entries[..3].iter().all(|e| e.iteration == 0));
        assert_eq!(r.runs[0].entries[8].iteration, 6);
    }
    // With the teachers alone the range reaches the longest teacher plus the accuracy: every
    // goal from 1430 to 1650 mm on the 10 mm grid is bracketed by two ramps or is within 1 cm.
    let first = &a.learners[0].runs[0].curve[0];
    assert_eq!(first.1, Some(1650.0));
    // The references: the monotone search's best is monotone; nothing beats the ceiling by
    // construction of neither, but both landed.
    assert!(a.best_monotone.best.landing > 1640.0);
    assert_eq!(a.best_monotone.best.strategy, Strategy::Monotone);
    assert!(a.random_ceiling.landed > 0 && a.random_ceiling.landed <= 60);
    // The ceiling is refined by compass searches that stay in the action box, from the random
    // search's longest throws: without them (`ceiling_starts` 0) the same stream gives the
    // longest sample itself, which the searches can only improve on.
    let v = a.velocity_limits;
    assert!(a.random_ceiling.best.action.iter().enumerate().all(|(i, x)| x.abs() <= v[i / 6]));
    assert_eq!(a.random_ceiling.searches, cfg.ceiling_starts);
    assert!(a.random_ceiling.thrown > 60, "{}", a.random_ceiling.thrown);
    let plain = in_pool(2, &PumaConfig { ceiling_starts: 0, ..cfg.clone() });
    assert_eq!((plain.random_ceiling.thrown, plain.random_ceiling.searches), (60, 0));
    assert_eq!(plain.random_ceiling.best.landing, a.random_ceiling.longest_sample);
    assert_eq!(plain.random_ceiling.landed, a.random_ceiling.landed);
    assert!(a.random_ceiling.best.landing >= a.random_ceiling.longest_sample);
    // The study: the teachers and the longest learned throw, natural release reproduced at the
    // model's own damping.
    assert_eq!(a.max_throw.len(), 4);
    for (m, t) in a.max_throw.iter().zip(&a.teachers) {
        let pt = &m.points[0];
        let natural = pt.natural.expect("the teacher lands");
        assert!((natural.landing - t.landing).abs() < 1e-9);
        // Releasing at the best 20 ms step is never worse than any other step.
        assert!(pt.curve.iter().all(|(_, d)| *d <= pt.best_landing));
    }
    let longest = a.longest.as_ref().expect("a GFI table has a longest throw");
    assert!(longest.learner.is_gfi());
    assert!(longest.ball_path.last().expect("path").1[1].abs() < 1e-9, "ends on the floor");
    assert!((longest.ball_path.last().unwrap().1[0] * 1000.0 - longest.throw.landing).abs() < 1e-6);

    let dir = std::env::temp_dir().join(format!("gfi-puma-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    gfi_experiments::puma::write_outputs(&a, &dir, "test", 1.0).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).unwrap()).unwrap();
    assert_eq!(json["learners"].as_array().unwrap().len(), 5);
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(md.contains("## Against the targets") && md.contains("Master seed 1994"));
    for stem in
        ["shape_longest", "velocity_profiles", "learned_range", "max_throw_0", "max_throw_3"]
    {
        let png = std::fs::read(dir.join(format!("{stem}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{stem}.png");
        let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.contains("<svg") && svg.contains("<text"), "{stem}.svg");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

fn command(j3: [f64; 6], j5: [f64; 6]) -> [f64; ACTION_DIM] {
    std::array::from_fn(|i| if i < 6 { j3[i] } else { j5[i - 6] })
}

#[test]
fn strategies_of_constructed_commands() {
    let v = [1.0, 2.0];
    let r = 0.1;
    let still = [0.0; 6];
    let c = |j3, j5| classify(&command(j3, j5), v, r);
    // Smooth forward ramps, constants and a step up: monotone.
    assert_eq!(
        c([0.1, 0.2, 0.3, 0.4, 0.5, 0.6], [0.2, 0.4, 0.6, 0.8, 1.0, 1.2]),
        Strategy::Monotone
    );
    assert_eq!(c([1.0; 6], [1.2; 6]), Strategy::Monotone);
    assert_eq!(c(still, still), Strategy::Monotone);
    // A dip smaller than the minimum reversal is tolerated; a larger one is not.
    assert_eq!(c([0.5, 0.45, 0.6, 0.7, 0.8, 0.9], still), Strategy::Monotone);
    assert_eq!(c([0.5, 0.3, 0.6, 0.7, 0.8, 0.9], still), Strategy::Other);
    // Forward, backward by at least r, forward again: a whip, on either joint.
    assert_eq!(c([0.4, -1.0, 1.0, 1.0, 1.0, 1.0], still), Strategy::Whip);
    assert_eq!(c(still, [0.5, 0.0, -0.3, 0.0, 1.5, 2.0]), Strategy::Whip);
    // A reversal of less than r is no reversal: a dip, "other".
    assert_eq!(c([0.4, -0.05, 1.0, 1.0, 1.0, 1.0], still), Strategy::Other);
    // Backward first, then forward: a wind-up; a whip on the other joint wins.
    assert_eq!(c([-0.5, -0.5, 1.0, 1.0, 1.0, 1.0], still), Strategy::WindUp);
    assert_eq!(
        c([-0.5, -0.5, 1.0, 1.0, 1.0, 1.0], [1.0, -1.0, 1.0, 1.0, 1.0, 1.0]),
        Strategy::Whip
    );
    // Backward, forward, backward, forward contains forward–backward–forward.
    assert_eq!(c([-0.5, 0.5, -0.5, 0.5, 0.0, 0.0], still), Strategy::Whip);
    // Backward only, or forward then backward for good: other.
    assert_eq!(c([-0.5; 6], still), Strategy::Other);
    assert_eq!(c([0.5, 0.5, 0.5, -0.5, -0.5, -0.5], still), Strategy::Other);
    // The threshold is relative to each joint's limit: −0.15 is a reversal on joint 3
    // (r = 0.1) but not on joint 5 (r = 0.2).
    assert_eq!(c([0.5, -0.15, 0.5, 0.5, 0.5, 0.5], still), Strategy::Whip);
    assert_eq!(c(still, [0.5, -0.15, 0.5, 0.5, 0.5, 0.5]), Strategy::Other);
}

#[test]
fn the_learned_range_is_the_first_miss_on_the_grid() {
    // Landings exact everywhere except a 3 cm miss at 1500 mm: the range ends at 1490.
    let lands = |g: f64| Some((if (g - 1500.0).abs() < 1e-9 { g + 30.0 } else { g + 4.0 }, 2.0));
    let r = learned_range(1430.0, 10.0, 10.0, 1000, lands);
    assert_eq!(r.end, Some(1490.0));
    assert_eq!(r.goals, 7);
    assert_eq!(r.mean_effort, Some(2.0));
    // A miss by exactly the accuracy is a hit; a failed throw is a miss.
    let r = learned_range(1430.0, 10.0, 10.0, 1000, |g| (g < 1465.0).then_some((g - 10.0, 1.0)));
    assert_eq!(r.end, Some(1460.0));
    // The first goal missed: no range at all.
    let r = learned_range(1430.0, 10.0, 10.0, 1000, |g| Some((g + 11.0, 1.0)));
    assert_eq!((r.end, r.goals, r.mean_effort), (None, 0, None));
    // The cap ends an otherwise endless range; efforts are averaged over the goals hit.
    let mut k = 0.0;
    let r = learned_range(0.0, 1.0, 0.5, 4, |g| {
        k += 1.0;
        Some((g, k))
    });
    assert_eq!((r.end, r.goals, r.mean_effort), (Some(3.0), 4, Some(2.5)));
}

#[test]
fn teachers_are_smooth_ramps_that_land_where_they_were_aimed() {
    let cfg = PumaConfig::full();
    let mut t = Thrower::new(cfg.flex()).unwrap();
    let v = t.config().velocity_limits;
    let ts = teachers(&mut t, &cfg.teacher_targets).unwrap();
    assert_eq!(ts.len(), 3);
    let mut last = 0.0;
    for (teacher, target) in ts.iter().zip([1430.0, 1530.0, 1640.0]) {
        assert!((teacher.landing - target).abs() < 1e-3, "{teacher:?}");
        // Thrown again from a fresh thrower, the same landing.
        let a: [f64; ACTION_DIM] = std::array::from_fn(|i| teacher.action[i]);
        let again = Thrower::new(cfg.flex()).unwrap().throw(&a).unwrap().landing_mm;
        assert!((again - target).abs() < 1e-3);
        assert_eq!(a, ramp(v, teacher.amplitude));
        assert_eq!(classify(&a, v, cfg.min_reversal), Strategy::Monotone);
        assert!(teacher.amplitude > last && teacher.amplitude < 1.0);
        last = teacher.amplitude;
    }
    // The paper's 2 s leaves the slowest teacher in the air: the model refuses it there.
    let mut short = Thrower::new(FlexConfig::default()).unwrap();
    let a: [f64; ACTION_DIM] = std::array::from_fn(|i| ts[0].action[i]);
    assert!(short.throw(&a).is_err());
    assert!(ts[0].landing_time > 2.0);
    // A target no ramp reaches is an error, not a panic.
    assert!(teachers(&mut t, &[50_000.0]).is_err());
}

#[test]
fn bad_settings_are_refused_before_anything_runs() {
    let base = tiny();
    let cases: &[fn(&mut PumaConfig)] = &[
        |c| c.runs = 0,
        |c| c.iterations = 0,
        |c| c.checkpoint_every = 0,
        |c| c.teacher_targets.clear(),
        |c| c.teacher_targets[0] = f64::NAN,
        |c| c.accuracy = 0.0,
        |c| c.min_reversal = 1.5,
        |c| c.monotone.starts = 0,
        |c| c.ceiling_starts = c.random_search + 1,
        |c| c.monotone.final_step = 2.0,
        |c| c.damping = vec![1.0],
        |c| c.horizon = -1.0,
        |c| c.region_upper = 100.0,
        |c| c.gfi_paper.local_sigma_fraction = 0.0,
        |c| c.in_flight = 0,
        |c| c.in_flight = gfi_core::limits::MAX_PENDING + 1,
    ];
    for (i, f) in cases.iter().enumerate() {
        let mut c = base.clone();
        f(&mut c);
        assert!(c.validate().is_err(), "case {i} accepted");
        assert!(run(&c).is_err(), "case {i} ran");
    }
    let mut c = base;
    c.gfi_diagnostic = None;
    assert!(c.validate().is_ok());
    assert!(!c.learners().contains(&PumaLearner::GfiDiagnostic));
}

/// k trials in flight: every learner still stores one entry per iteration after the teachers
/// (nothing left pending), the proposals differ from one at a time for the guided learners, and
/// k = 1 is left out of the configuration's JSON (so the regression fixture's configuration is
/// the paper loop's).
#[test]
fn trials_in_flight_store_every_iteration_and_one_is_the_paper_loop() {
    let mut c = tiny();
    c.gfi_diagnostic = None;
    let one = run(&c).unwrap();
    c.in_flight = 4;
    let four = run(&c).unwrap();
    let n = c.teacher_targets.len() + c.iterations as usize;
    for (a, b) in one.learners.iter().zip(&four.learners) {
        assert_eq!(a.learner, b.learner);
        for (ra, rb) in a.runs.iter().zip(&b.runs) {
            assert_eq!((ra.entries.len(), rb.entries.len()), (n, n));
            if a.learner.is_gfi() {
                assert_ne!(ra.entries, rb.entries, "{:?}: the batch changed nothing", a.learner);
            }
        }
    }
    let printed = serde_json::to_value(PumaConfig::full()).unwrap();
    assert!(printed.get("in_flight").is_none());
    let back: PumaConfig = serde_json::from_value(printed).unwrap();
    assert_eq!(back.in_flight, 1);
}
