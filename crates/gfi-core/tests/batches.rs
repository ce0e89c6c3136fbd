//! Batches in the learner: several proposals pending at once ([`Learner::propose_batch`]),
//! recorded in any order. One at a time it is the learner of `step`, bit for bit; the same
//! seed and the same order of answers give the same bits; a table filled by an order-free plant
//! does not depend on the order the answers come in; the proposals of a batch aim at different
//! goals from different sources; pending proposals survive a save, and version-7 states (one
//! proposal at most) still load; every bad input is a typed error that changes nothing; and
//! random answer orders always leave a valid state (proptest).
#![allow(clippy::float_cmp)] // bit-identical actions are the point here.

mod common;

use common::Linear;
use gfi_core::rng::{GfiRng, stream, uniform01};
use gfi_core::{
    ActionBounds, Entry, GfiConfig, GfiError, GoalChoice, Learner, LearnerConfig, Method,
    MooreConfig, Outcome, Plant, PlantFailure, Proposal, Region, RfiConfig, StateView, limits,
    peek_header, query,
};
use proptest::prelude::*;

/// The ask/tell tests' learner: `Linear<1, 12>`, the region [0, 2500], one seed.
fn fresh_with(method: Method, goal: GoalChoice) -> (Learner<1, 12>, Linear<1, 12>) {
    let plant = Linear::<1, 12>::new(100.0, 6.0);
    let mut cfg = LearnerConfig::new(method, Region::new(vec![0.0], vec![2500.0]), 42);
    cfg.goal = goal;
    let mut l = Learner::new(cfg, plant.bounds()).unwrap();
    let mut p = plant.clone();
    let mut s = [0.0; 12];
    s[0] = 1.0;
    l.seed(&mut p, &[s]).unwrap();
    (l, plant)
}

/// [`fresh_with`] on the range-expansion frontier of `tests/ask_tell.rs` (the fixtures' run).
fn fresh(method: Method) -> (Learner<1, 12>, Linear<1, 12>) {
    fresh_with(method, GoalChoice::Frontier { axis: 0, step_fraction: 0.1 })
}

fn methods() -> Vec<Method> {
    vec![
        Method::Gfi(GfiConfig::default()),
        Method::Gfi(GfiConfig::paper()),
        Method::Moore(MooreConfig::default()),
        Method::Rfi(RfiConfig { sampling: Linear::<1, 12>::new(100.0, 6.0).bounds() }),
    ]
}

/// Which pending proposal a simulated worker answers next.
#[derive(Clone, Copy, Debug)]
enum Order {
    /// The oldest (id order).
    Oldest,
    /// The newest.
    Newest,
    /// One drawn from the stream.
    Random,
}

fn pick(order: Order, pending: &[Proposal<1, 12>], rng: &mut GfiRng) -> Proposal<1, 12> {
    match order {
        Order::Oldest => pending[0],
        Order::Newest => pending[pending.len() - 1],
        Order::Random => {
            let i = (uniform01(rng) * pending.len() as f64) as usize;
            pending[i.min(pending.len() - 1)]
        }
    }
}

/// k simulated workers: k proposals pending until `total` executions, answered in `order`.
fn run_workers(
    l: &mut Learner<1, 12>,
    plant: &Linear<1, 12>,
    k: usize,
    total: u64,
    order: Order,
    answers: u64,
) {
    let mut outside = plant.clone();
    let mut rng = stream(7, "answers", answers);
    while l.iteration() < total {
        let room = (total - l.iteration()) as usize;
        let want = k.min(room);
        if l.pending_count() < want {
            let made = l.propose_batch(plant, want - l.pending_count()).unwrap();
            assert!(made.windows(2).all(|w| w[1].id == w[0].id + 1), "consecutive ids");
        }
        let p = pick(order, &l.pending_proposals(), &mut rng);
        let r = l.record(p.id, outside.execute(&p.action)).unwrap();
        assert_eq!((r.id, r.action, r.goal), (p.id, p.action, p.goal));
    }
    assert_eq!(l.pending_count(), 0);
}

/// The bits of an entry, to compare tables as multisets.
fn entry_bits(e: &Entry<1, 12>) -> (Vec<u64>, Option<u64>, u64, bool) {
    (
        e.action.iter().map(|v| v.to_bits()).collect(),
        e.result.map(|r| r[0].to_bits()),
        e.effort.to_bits(),
        e.in_range,
    )
}

fn sorted_entries(l: &Learner<1, 12>) -> Vec<(Vec<u64>, Option<u64>, u64, bool)> {
    let mut v: Vec<_> = l.table().entries().iter().map(entry_bits).collect();
    v.sort();
    v
}

#[test]
fn batches_of_one_are_the_learner_of_step_bit_for_bit() {
    for method in methods() {
        let (mut a, mut pa) = fresh(method.clone());
        a.run(&mut pa, 80).unwrap();
        // One proposal at a time through the batch API.
        let (mut b, pb) = fresh(method.clone());
        let mut outside = pb.clone();
        for _ in 0..80 {
            let [p] = b.propose_batch(&pb, 1).unwrap()[..] else { panic!("one proposal") };
            assert_eq!(b.pending(), Some(p));
            let r = b.record(p.id, outside.execute(&p.action)).unwrap();
            assert_eq!((r.iteration, r.id), (p.id, p.id));
        }
        assert_eq!(a.to_bytes().unwrap(), b.to_bytes().unwrap(), "{method:?}");
        // k = 1 simulated workers, whatever the order rule.
        for order in [Order::Oldest, Order::Random] {
            let (mut c, pc) = fresh(method.clone());
            run_workers(&mut c, &pc, 1, 81, order, 0);
            assert_eq!(a.to_bytes().unwrap(), c.to_bytes().unwrap(), "{method:?} {order:?}");
        }
    }
}

#[test]
fn propose_with_a_batch_pending_returns_the_oldest() {
    let (mut l, plant) = fresh(Method::Gfi(GfiConfig::default()));
    let batch = l.propose_batch(&plant, 3).unwrap();
    assert_eq!(batch.iter().map(|p| p.id).collect::<Vec<_>>(), [2, 3, 4]);
    assert_eq!(l.propose(&plant).unwrap(), batch[0]);
    assert_eq!(l.propose_blind().unwrap(), batch[0]);
    assert_eq!(l.pending(), Some(batch[0]));
    assert_eq!(l.pending_proposals(), batch);
    assert_eq!(l.pending_count(), 3);
    assert_eq!(l.pending_proposal(3), Some(batch[1]));
    assert_eq!(l.pending_proposal(5), None);
    // `step` executes the oldest pending proposal.
    let mut outside = plant.clone();
    let r = l.step(&mut outside).unwrap();
    assert_eq!((r.id, r.action, r.iteration), (2, batch[0].action, 2));
    assert_eq!(l.pending_proposals(), batch[1..]);
    // More can be asked while some are pending; ids go on from the last issued.
    let more = l.propose_batch_blind(2).unwrap();
    assert_eq!(more.iter().map(|p| p.id).collect::<Vec<_>>(), [5, 6]);
}

#[test]
fn the_same_answer_order_gives_the_same_bits() {
    for method in methods() {
        for (k, order) in [(3, Order::Oldest), (4, Order::Newest), (6, Order::Random)] {
            let run = || {
                let (mut l, plant) = fresh(method.clone());
                run_workers(&mut l, &plant, k, 90, order, 3);
                l.to_bytes().unwrap()
            };
            assert_eq!(run(), run(), "{method:?} k = {k} {order:?}");
        }
        // Another order of the answers is another run (the learner sees other tables).
        let (mut a, plant) = fresh(method.clone());
        run_workers(&mut a, &plant, 4, 90, Order::Random, 3);
        let (mut b, plant) = fresh(method.clone());
        run_workers(&mut b, &plant, 4, 90, Order::Random, 4);
        assert_ne!(a.to_bytes().unwrap(), b.to_bytes().unwrap(), "{method:?}");
    }
}

#[test]
fn any_answer_order_fills_the_same_table_for_an_order_free_plant() {
    // Rounds of k proposals, each round answered in full before the next is asked: the
    // outcomes of a linear plant do not depend on the order they are told in, so neither do
    // the table's entries (as a multiset), the medians, the next round's proposals, and so on.
    for method in [Method::Gfi(GfiConfig::default()), Method::Gfi(GfiConfig::paper())] {
        for k in [2, 5, 8] {
            let (mut a, plant) = fresh_with(method.clone(), GoalChoice::Uniform);
            let (mut b, _) = fresh_with(method.clone(), GoalChoice::Uniform);
            let mut outside = plant.clone();
            let mut rng = stream(11, "permutation", k as u64);
            for round in 0..12 {
                let pa = a.propose_batch(&plant, k).unwrap();
                let pb = b.propose_batch(&plant, k).unwrap();
                // The same proposals, built around the same entries (stored at other indices).
                let same = |l: &Learner<1, 12>, p: &Proposal<1, 12>| {
                    let source = p.source.map(|i| entry_bits(&l.table().entries()[i]));
                    (Proposal { source: None, ..*p }, source)
                };
                for (p, q) in pa.iter().zip(&pb) {
                    assert_eq!(same(&a, p), same(&b, q), "{method:?} k = {k} round {round}");
                }
                for p in &pa {
                    a.record(p.id, outside.execute(&p.action)).unwrap();
                }
                // A random permutation for b.
                let mut order: Vec<Proposal<1, 12>> = pb.clone();
                for i in (1..order.len()).rev() {
                    let j = ((uniform01(&mut rng) * (i + 1) as f64) as usize).min(i);
                    order.swap(i, j);
                }
                for p in &order {
                    b.record(p.id, outside.execute(&p.action)).unwrap();
                }
                assert_eq!(sorted_entries(&a), sorted_entries(&b), "{method:?} k = {k}");
                assert_eq!(a.sensitivities(), b.sensitivities());
            }
            let grid = query::grid(&a.config().region, [41]).unwrap();
            let pen = a.config().penalty;
            let (qa, qb) = (
                query::performance(a.table(), &grid, &pen).unwrap(),
                query::performance(b.table(), &grid, &pen).unwrap(),
            );
            assert_eq!(qa.penalty.to_bits(), qb.penalty.to_bits());
        }
    }
}

#[test]
fn the_proposals_of_a_batch_aim_at_different_goals_from_different_sources() {
    for method in [Method::Gfi(GfiConfig::default()), Method::Gfi(GfiConfig::paper())] {
        let (mut l, mut plant) = fresh_with(method.clone(), GoalChoice::Uniform);
        l.run(&mut plant, 60).unwrap();
        for k in [2, 8, 32] {
            let before = l.to_bytes().unwrap();
            let batch = l.propose_batch(&plant, k).unwrap();
            for (i, p) in batch.iter().enumerate() {
                for q in &batch[..i] {
                    assert_ne!(p.goal, q.goal, "{method:?} k = {k}: the same goal twice");
                    assert_ne!(p.source, q.source, "{method:?} k = {k}: the same source twice");
                }
                let src = p.source.expect("GFI proposals have a source");
                assert!(l.table().entries()[src].result.is_some());
            }
            // The first is what `propose` would have made; the others differ from it.
            let mut alone = Learner::<1, 12>::from_bytes(&before).unwrap();
            assert_eq!(alone.propose(&plant).unwrap(), batch[0]);
            // Answer them (in reverse) and go on.
            for p in batch.iter().rev() {
                l.record(p.id, plant.execute(&p.action)).unwrap();
            }
        }
        // With more pending than the pool has entries, sources repeat only then: 40 pending
        // with a pool of 32 leave at most 8 on an entry already in flight.
        let batch = l.propose_batch(&plant, 40).unwrap();
        let mut sources: Vec<usize> = batch.iter().filter_map(|p| p.source).collect();
        sources.sort_unstable();
        sources.dedup();
        assert!(sources.len() >= 32, "{method:?}: {} distinct sources", sources.len());
    }
}

#[test]
fn a_goal_next_to_one_in_flight_is_not_the_hardest() {
    // The hardest of 64 goals: alone, a proposal aims at the goal the table serves worst;
    // six made one after the other without answers would all aim about there. In a batch the
    // goal of each pending proposal counts as reached with its predicted effort, so the batch
    // spreads over the hard part of the region instead (measured: smallest gap between the six
    // goals 105 mm; 2 mm, all six but one within 20 mm, with that belief removed).
    let g = GfiConfig { goal_candidates: 64, ..GfiConfig::default() };
    let (mut l, mut plant) = fresh_with(Method::Gfi(g), GoalChoice::Uniform);
    l.run(&mut plant, 20).unwrap();
    let batch = l.propose_batch(&plant, 6).unwrap();
    let mut goals: Vec<f64> = batch.iter().map(|p| p.goal.unwrap()[0]).collect();
    goals.sort_by(f64::total_cmp);
    let gap = goals.windows(2).map(|w| w[1] - w[0]).fold(f64::INFINITY, f64::min);
    assert!(gap > 50.0, "batch goals {goals:?} pile up (smallest gap {gap} mm)");
}

#[test]
fn pending_proposals_survive_a_save_in_any_order() {
    for method in methods() {
        // Reference: never saved.
        let (mut a, plant) = fresh(method.clone());
        let mut outside = plant.clone();
        a.run(&mut outside.clone(), 20).unwrap();
        let batch = a.propose_batch(&plant, 5).unwrap();
        let saved = a.to_bytes().unwrap();
        let order = [3, 0, 4, 2, 1];
        for &i in &order[..2] {
            a.record(batch[i].id, outside.execute(&batch[i].action)).unwrap();
        }
        let half = a.to_bytes().unwrap();
        for &i in &order[2..] {
            a.record(batch[i].id, outside.execute(&batch[i].action)).unwrap();
        }
        a.run(&mut outside, 10).unwrap();
        let reference = a.to_bytes().unwrap();

        // Saved with five pending, reloaded, the same answers in the same order.
        let mut b = Learner::<1, 12>::from_bytes(&saved).unwrap();
        assert_eq!(b.pending_proposals(), batch, "{method:?}");
        let view = StateView::from_bytes(&saved).unwrap();
        assert_eq!(view.pending_ids(), batch.iter().map(|p| p.id).collect::<Vec<_>>());
        assert_eq!(view.pending_id(), Some(batch[0].id));
        assert_eq!(b.to_bytes().unwrap(), saved, "a reloaded state re-saves to the same bytes");
        for &i in &order[..2] {
            b.record(batch[i].id, outside.execute(&batch[i].action)).unwrap();
        }
        // Saved again with three pending, out of id order.
        assert_eq!(b.to_bytes().unwrap(), half);
        let mut c = Learner::<1, 12>::from_bytes(&half).unwrap();
        assert_eq!(c.pending_proposals().len(), 3);
        for &i in &order[2..] {
            c.record(batch[i].id, outside.execute(&batch[i].action)).unwrap();
        }
        c.run(&mut outside, 10).unwrap();
        assert_eq!(c.to_bytes().unwrap(), reference, "{method:?}");
    }
}

/// The version-7 states in `tests/fixtures/`, written by gfi-core before batches (format
/// version 7, at most one pending proposal) from the learners [`fresh`] builds, 24 steps in:
/// GFI (ours) with a proposal pending, and Moore's learner with metadata.
const V7_GFI_PENDING: &[u8] = include_bytes!("fixtures/v7_gfi_pending.state");
const V7_MOORE: &[u8] = include_bytes!("fixtures/v7_moore.state");

#[test]
fn version_7_states_still_load_and_go_on_as_they_would_have() {
    assert_eq!(peek_header(V7_GFI_PENDING).unwrap().version, 7);
    assert_eq!(peek_header(V7_MOORE).unwrap().version, 7);

    // GFI with a proposal pending: the same proposal as this build makes on the same run,
    // without the source (version 7 kept none), and the same learner once it is recorded.
    let mut old = Learner::<1, 12>::from_bytes(V7_GFI_PENDING).unwrap();
    let (mut now, mut plant) = fresh(Method::Gfi(GfiConfig::default()));
    now.run(&mut plant, 24).unwrap();
    let p = now.propose(&plant).unwrap();
    let q = old.pending().unwrap();
    assert_eq!(Proposal { source: None, ..p }, q);
    assert!(p.source.is_some());
    assert_eq!((q.id, old.pending_count()), (26, 1));
    assert_eq!(StateView::from_bytes(V7_GFI_PENDING).unwrap().pending_ids(), [26]);
    let mut outside = plant.clone();
    let outcome = outside.execute(&p.action);
    now.record(p.id, outcome.clone()).unwrap();
    old.record(q.id, outcome).unwrap();
    assert_eq!(old.to_bytes().unwrap(), now.to_bytes().unwrap());
    old.run(&mut outside.clone(), 20).unwrap();
    now.run(&mut outside, 20).unwrap();
    assert_eq!(old.to_bytes().unwrap(), now.to_bytes().unwrap());

    // Moore's learner with metadata: the same state, written now as version 8.
    let old = Learner::<1, 12>::from_bytes(V7_MOORE).unwrap();
    let (mut now, mut plant) = fresh(Method::Moore(MooreConfig::default()));
    now.run(&mut plant, 24).unwrap();
    now.set_metadata(Some("{\"written by\": \"gfi-core at format version 7\"}".into())).unwrap();
    assert_eq!(old.metadata(), now.metadata());
    assert_eq!(old.to_bytes().unwrap(), now.to_bytes().unwrap());
    assert_eq!(peek_header(&now.to_bytes().unwrap()).unwrap().version, 8);
    assert!(old.pending().is_none());
}

#[test]
fn every_bad_input_is_a_typed_error_that_changes_nothing() {
    let (mut l, plant) = fresh(Method::Gfi(GfiConfig::default()));
    let mut outside = plant.clone();
    let unchanged = |l: &Learner<1, 12>, before: &[u8]| {
        assert_eq!(l.to_bytes().unwrap(), before, "a refusal changed the learner");
    };

    // Batch sizes.
    let before = l.to_bytes().unwrap();
    assert_eq!(
        l.propose_batch(&plant, 0),
        Err(GfiError::InvalidConfig { name: "batch size", value: 0.0, reason: "must be >= 1" })
    );
    assert_eq!(l.propose_batch_blind(0).unwrap_err(), l.propose_batch(&plant, 0).unwrap_err());
    assert_eq!(
        l.propose_batch(&plant, limits::MAX_PENDING + 1),
        Err(GfiError::TooLarge {
            what: "pending proposals",
            requested: limits::MAX_PENDING as u128 + 1,
            limit: limits::MAX_PENDING as u128,
        })
    );
    assert!(matches!(l.propose_batch(&plant, usize::MAX), Err(GfiError::TooLarge { .. })));
    unchanged(&l, &before);

    // A batch on a table without a success: nothing is added, the stream has not moved.
    let cfg = l.config().clone();
    let mut empty = Learner::<1, 12>::new(cfg, plant.bounds()).unwrap();
    let empty_before = empty.to_bytes().unwrap();
    assert_eq!(empty.propose_batch(&plant, 3), Err(GfiError::EmptyTable));
    unchanged(&empty, &empty_before);

    let batch = l.propose_batch(&plant, 4).unwrap(); // ids 2..=5
    assert_eq!(batch.iter().map(|p| p.id).collect::<Vec<_>>(), [2, 3, 4, 5]);
    // Beyond the limit in all.
    assert_eq!(
        l.propose_batch(&plant, limits::MAX_PENDING - 3).unwrap_err(),
        GfiError::TooLarge {
            what: "pending proposals",
            requested: limits::MAX_PENDING as u128 + 1,
            limit: limits::MAX_PENDING as u128,
        }
    );
    let before = l.to_bytes().unwrap();
    let ok = |a: &[f64; 12]| plant.clone().execute(a);

    // Ids never issued, id 0, the seed's id.
    assert_eq!(
        l.record(6, ok(&batch[0].action)).unwrap_err(),
        GfiError::UnknownProposal { id: 6, pending: Some(2) }
    );
    assert_eq!(
        l.record(u64::MAX, ok(&batch[0].action)).unwrap_err(),
        GfiError::UnknownProposal { id: u64::MAX, pending: Some(2) }
    );
    assert_eq!(
        l.record(0, ok(&batch[0].action)).unwrap_err(),
        GfiError::StaleProposal { id: 0, pending: 2 }
    );
    assert_eq!(l.record(1, ok(&batch[0].action)).unwrap_err(), GfiError::AlreadyRecorded { id: 1 });
    // Outcomes no plant reports, for a proposal in the middle of the batch.
    let bad = [
        (Outcome { result: [f64::NAN], effort: 1.0 }, "result"),
        (Outcome { result: [f64::INFINITY], effort: 1.0 }, "result"),
        (Outcome { result: [1.0], effort: f64::INFINITY }, "effort"),
        (Outcome { result: [1.0], effort: f64::NAN }, "effort"),
    ];
    for (o, what) in bad {
        assert!(
            matches!(l.record(4, Ok(o)), Err(GfiError::NonFiniteOutcome { what: w, .. }) if w == what)
        );
    }
    assert_eq!(
        l.record(4, Ok(Outcome { result: [1.0], effort: -1.0 })).unwrap_err(),
        GfiError::NegativeEffort { value: -1.0 }
    );
    // Calls that run or store trials of their own, while a batch is pending.
    assert_eq!(l.seed(&mut outside, &[[0.0; 12]]), Err(GfiError::ProposalPending { id: 2 }));
    assert_eq!(l.seed_random(&mut outside, 2), Err(GfiError::ProposalPending { id: 2 }));
    assert_eq!(
        l.record_seed([0.0; 12], ok(&[0.0; 12])).unwrap_err(),
        GfiError::ProposalPending { id: 2 }
    );
    assert_eq!(
        l.step_towards(&mut outside, [100.0]).unwrap_err(),
        GfiError::ProposalPending { id: 2 }
    );
    unchanged(&l, &before);
    assert_eq!(l.pending_proposals(), batch);

    // Recorded out of order: 4 is stored, then refused as recorded; the others stay pending.
    l.record(4, ok(&batch[2].action)).unwrap();
    assert_eq!(l.record(4, ok(&batch[2].action)).unwrap_err(), GfiError::AlreadyRecorded { id: 4 });
    l.record(2, Err(PlantFailure { reason: "the ball was lost".into() })).unwrap();
    assert_eq!(l.record(2, ok(&batch[0].action)).unwrap_err(), GfiError::AlreadyRecorded { id: 2 });
    // The oldest pending is now 3; ids beyond the last issued are still unknown.
    assert_eq!(
        l.record(6, ok(&batch[0].action)).unwrap_err(),
        GfiError::UnknownProposal { id: 6, pending: Some(3) }
    );
    assert_eq!(
        l.record(0, ok(&batch[0].action)).unwrap_err(),
        GfiError::StaleProposal { id: 0, pending: 3 }
    );
    assert_eq!(l.pending_proposals(), [batch[1], batch[3]]);
    assert_eq!(l.iteration(), 3);
    let failed = l.table().entries().last().unwrap();
    assert!(failed.result.is_none() && failed.action == batch[0].action);
    // A new proposal gets the next id after the last issued, whatever was recorded since.
    assert_eq!(l.propose_batch(&plant, 1).unwrap()[0].id, 6);
    for id in [5, 3, 6] {
        let p = l.pending_proposal(id).unwrap();
        l.record(id, ok(&p.action)).unwrap();
    }
    assert_eq!(
        l.record(7, ok(&batch[0].action)).unwrap_err(),
        GfiError::UnknownProposal { id: 7, pending: None }
    );
    assert_eq!(
        l.record(0, ok(&batch[0].action)).unwrap_err(),
        GfiError::UnknownProposal { id: 0, pending: None }
    );
    assert_eq!(l.record(5, ok(&batch[0].action)).unwrap_err(), GfiError::AlreadyRecorded { id: 5 });
    assert_eq!(l.iteration(), 6);
}

#[test]
fn moore_and_random_fill_in_take_batches_too() {
    for method in
        [Method::Moore(MooreConfig::default()), Method::Rfi(RfiConfig::from_bounds(&bounds()))]
    {
        let (mut l, plant) = fresh_with(method.clone(), GoalChoice::Uniform);
        run_workers(&mut l, &plant, 5, 60, Order::Random, 1);
        assert_eq!(l.iteration(), 60);
        assert_eq!(l.table().len(), 60);
    }
}

fn bounds() -> ActionBounds {
    Linear::<1, 12>::new(100.0, 6.0).bounds()
}

/// A plant with failures on the left of the action box and a kink, so that tables hold
/// failures and the screen works: result = 100·(Σ a) + 30·|a₀|, effort = Σ a², failing for
/// a₀ < −4.
#[derive(Clone)]
struct Kinked;
impl Plant<1, 12> for Kinked {
    fn bounds(&self) -> ActionBounds {
        bounds()
    }
    fn execute(&mut self, a: &[f64; 12]) -> Result<Outcome<1>, PlantFailure> {
        if a[0] < -4.0 {
            return Err(PlantFailure { reason: "dropped".into() });
        }
        let s: f64 = a.iter().sum();
        Ok(Outcome {
            result: [100.0 * s + 30.0 * a[0].abs()],
            effort: a.iter().map(|v| v * v).sum(),
        })
    }
    fn predicted_effort(&self, a: &[f64; 12]) -> Option<f64> {
        Some(a.iter().map(|v| v * v).sum())
    }
}

/// The learner's state is valid: ids increasing, none beyond executions plus pending, the
/// iteration counter the table's length, every entry inside the bounds, the bytes re-read to
/// the same bytes by both decoders, and the table's evaluation finite.
fn check_state(l: &Learner<1, 12>) {
    let pending = l.pending_proposals();
    assert!(pending.windows(2).all(|w| w[0].id < w[1].id));
    if let Some(last) = pending.last() {
        assert!(last.id <= l.iteration() + pending.len() as u64);
        assert!(pending[0].id >= 1);
    }
    assert_eq!(l.iteration(), l.table().len() as u64);
    for e in l.table().entries() {
        assert!(l.bounds().contains(&e.action));
        assert_eq!(e.result.is_some(), e.effort.is_finite());
    }
    for p in &pending {
        assert!(l.bounds().contains(&p.action));
        if let Some(s) = p.source {
            assert!(l.table().entries()[s].result.is_some());
        }
    }
    let bytes = l.to_bytes().unwrap();
    let back = Learner::<1, 12>::from_bytes(&bytes).unwrap();
    assert_eq!(back.to_bytes().unwrap(), bytes);
    assert_eq!(back.pending_proposals(), pending);
    let view = StateView::from_bytes(&bytes).unwrap();
    assert_eq!(view.pending_ids(), pending.iter().map(|p| p.id).collect::<Vec<_>>());
    if l.table().successes() > 0 {
        let grid = query::grid(&l.config().region, [11]).unwrap();
        let perf = query::performance(l.table(), &grid, &l.config().penalty).unwrap();
        assert!(perf.penalty.is_finite());
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]

    /// Random sequences of asks (of random sizes) and answers (of random pending proposals:
    /// outcomes, failures and refused NaNs) always leave a valid state.
    #[test]
    fn random_answer_orders_always_leave_a_valid_state(
        seed in 0u64..1000,
        paper in any::<bool>(),
        ops in proptest::collection::vec((0usize..4, 0usize..64, 0u8..8), 1..70),
    ) {
        let method = if paper { GfiConfig::paper() } else { GfiConfig::default() };
        let mut cfg = LearnerConfig::new(
            Method::Gfi(method),
            Region::new(vec![-500.0], vec![2500.0]),
            seed,
        );
        cfg.goal = GoalChoice::Uniform;
        let mut l = Learner::<1, 12>::new(cfg, bounds()).unwrap();
        let mut s = [0.0; 12];
        s[0] = 1.0;
        l.seed(&mut Kinked, &[s, [0.5; 12]]).unwrap();
        for (ask, which, kind) in ops {
            if ask > 0 || l.pending_count() == 0 {
                let before = l.pending_count();
                let made = l.propose_batch(&Kinked, ask.max(1)).unwrap();
                prop_assert_eq!(l.pending_count(), before + made.len());
            } else {
                let pending = l.pending_proposals();
                let p = pending[which % pending.len()];
                let outcome = match kind {
                    0 => Err(PlantFailure { reason: "told as failed".into() }),
                    1 => Ok(Outcome { result: [f64::NAN], effort: 1.0 }),
                    _ => Kinked.execute(&p.action),
                };
                let iteration = l.iteration();
                match l.record(p.id, outcome) {
                    Ok(r) => {
                        prop_assert_eq!((r.id, r.iteration), (p.id, iteration + 1));
                        prop_assert!(l.pending_proposal(p.id).is_none());
                        prop_assert_eq!(l.record(p.id, Kinked.execute(&p.action)).unwrap_err(),
                            GfiError::AlreadyRecorded { id: p.id });
                    }
                    Err(e) => {
                        prop_assert!(matches!(e, GfiError::NonFiniteOutcome { .. }), "{e:?}");
                        prop_assert_eq!(l.pending_proposal(p.id), Some(p));
                    }
                }
            }
            check_state(&l);
        }
    }
}
