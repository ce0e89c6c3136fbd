//! Ask/tell learning: `propose` → execute elsewhere → `record` is the same learner as `step`,
//! bit for bit; a pending proposal survives a save and a crash; ids are checked.

mod common;

use common::Linear;
use gfi_core::{
    GfiConfig, GfiError, GoalChoice, Learner, LearnerConfig, Method, MooreConfig, Outcome, Plant,
    PlantFailure, Region, RfiConfig,
};

fn fresh(method: Method) -> (Learner<1, 12>, Linear<1, 12>) {
    let plant = Linear::<1, 12>::new(100.0, 6.0);
    let mut cfg = LearnerConfig::new(method, Region::new(vec![0.0], vec![2500.0]), 42);
    cfg.goal = GoalChoice::Frontier { axis: 0, step_fraction: 0.1 };
    let mut l = Learner::new(cfg, plant.bounds()).unwrap();
    let mut p = plant.clone();
    let mut s = [0.0; 12];
    s[0] = 1.0;
    l.seed(&mut p, &[s]).unwrap();
    (l, plant)
}

fn methods() -> Vec<Method> {
    vec![
        Method::Gfi(GfiConfig::default()),
        Method::Gfi(GfiConfig::paper()),
        Method::Moore(MooreConfig::default()),
        Method::Rfi(RfiConfig { sampling: Linear::<1, 12>::new(100.0, 6.0).bounds() }),
    ]
}

#[test]
fn propose_execute_record_is_step_bit_for_bit() {
    for method in methods() {
        let (mut a, mut pa) = fresh(method.clone());
        a.run(&mut pa, 80).unwrap();
        let (mut b, pb) = fresh(method.clone());
        let mut outside = pb.clone(); // the plant the caller owns
        for _ in 0..80 {
            let p = b.propose(&pb).unwrap();
            assert_eq!(b.pending(), Some(p));
            let r = b.record(p.id, outside.execute(&p.action)).unwrap();
            assert_eq!(r.iteration, p.id);
            assert!(b.pending().is_none());
        }
        assert_eq!(a.to_bytes().unwrap(), b.to_bytes().unwrap(), "{method:?}");
    }
}

#[test]
fn a_pending_proposal_survives_a_save_and_a_crash() {
    for method in methods() {
        let (mut a, mut pa) = fresh(method.clone());
        a.run(&mut pa, 60).unwrap();
        let reference = a.to_bytes().unwrap();

        let (mut b, pb) = fresh(method.clone());
        let mut outside = pb.clone();
        b.run(&mut outside, 30).unwrap();
        let p = b.propose(&pb).unwrap();
        // Saved between propose and record, then the process dies before recording.
        let saved = b.to_bytes().unwrap();
        drop(b);
        let mut c = Learner::<1, 12>::from_bytes(&saved).unwrap();
        // Asking again gives the same trial: nothing lost, nothing duplicated.
        assert_eq!(c.pending(), Some(p));
        assert_eq!(c.propose(&pb).unwrap(), p);
        c.record(p.id, outside.execute(&p.action)).unwrap();
        c.run(&mut outside, 60 - 31).unwrap();
        assert_eq!(c.to_bytes().unwrap(), reference, "{method:?}");
    }
}

#[test]
fn unknown_stale_and_repeated_ids_are_typed_errors() {
    let (mut l, plant) = fresh(Method::Gfi(GfiConfig::default()));
    let mut outside = plant.clone();
    assert_eq!(
        l.record(7, Ok(Outcome { result: [1.0], effort: 1.0 })),
        Err(GfiError::UnknownProposal { id: 7, pending: None })
    );
    let p = l.propose(&plant).unwrap();
    assert_eq!(p.id, 2); // one seed so far
    let out = outside.execute(&p.action);
    assert_eq!(
        l.record(3, out.clone()),
        Err(GfiError::UnknownProposal { id: 3, pending: Some(2) })
    );
    assert_eq!(l.record(1, out.clone()), Err(GfiError::AlreadyRecorded { id: 1 })); // the seed
    assert_eq!(l.record(0, out.clone()), Err(GfiError::StaleProposal { id: 0, pending: 2 }));
    // Nothing was stored by the refusals.
    assert_eq!(l.iteration(), 1);
    l.record(2, out.clone()).unwrap();
    assert_eq!(l.record(2, out), Err(GfiError::AlreadyRecorded { id: 2 }));
    // While a proposal is pending, calls that run their own trials refuse.
    let p = l.propose(&plant).unwrap();
    assert_eq!(l.seed(&mut outside, &[[0.0; 12]]), Err(GfiError::ProposalPending { id: p.id }));
    assert!(matches!(l.step_towards(&mut outside, [100.0]), Err(GfiError::ProposalPending { .. })));
    // `step` executes the pending proposal itself.
    let r = l.step(&mut outside).unwrap();
    assert_eq!((r.iteration, r.action), (p.id, p.action));
}

#[test]
fn a_nan_outcome_is_refused_and_the_proposal_stays_pending() {
    let (mut l, plant) = fresh(Method::Gfi(GfiConfig::default()));
    let p = l.propose(&plant).unwrap();
    let nan = Ok(Outcome { result: [f64::NAN], effort: 1.0 });
    assert!(matches!(l.record(p.id, nan), Err(GfiError::NonFiniteOutcome { what: "result", .. })));
    assert_eq!(l.pending(), Some(p));
    // The caller records a failure instead: stored as a failed entry.
    let r = l.record(p.id, Err(PlantFailure { reason: "camera lost the ball".into() })).unwrap();
    assert!(r.outcome.is_none());
    let last = l.table().entries().last().unwrap();
    assert!(last.result.is_none() && last.effort == f64::INFINITY);
    assert_eq!(l.iteration(), 2);
}

#[test]
fn proposals_without_an_effort_model_learn_too() {
    let (mut l, plant) = fresh(Method::Gfi(GfiConfig::default()));
    let mut outside = plant.clone();
    for _ in 0..60 {
        let p = l.propose_blind().unwrap();
        l.record(p.id, outside.execute(&p.action)).unwrap();
    }
    assert_eq!(l.iteration(), 61);
    assert!(l.table().entries().iter().any(|e| e.origin == gfi_core::Origin::LocalLinear));
}
