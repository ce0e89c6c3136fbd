//! Bad settings and bad input give typed errors, never a wrap, a panic or an allocation abort:
//! zero dimensions, counts near `usize::MAX`, invalid bounds, grids and reservations too large
//! to allocate, negative efforts. And the decoder, fed mutated valid states that still pass
//! the checksum, refuses or loads — it never panics, and what it loads runs.

// Exact comparisons of clipped values and of error payloads are the point of these tests.
#![allow(clippy::float_cmp)]

mod common;

use common::Linear;
use gfi_core::{
    ActionBounds, ActionSearch, FORMAT_VERSION, GfiConfig, GfiError, GoalChoice, Learner,
    LearnerConfig, MAGIC, Method, MooreConfig, Outcome, Penalty, Plant, PlantFailure, Region,
    RfiConfig, ScreenConfig, limits, query,
};
use proptest::prelude::*;

fn gfi(g: GfiConfig) -> LearnerConfig {
    LearnerConfig::new(Method::Gfi(g), Region::new(vec![0.0], vec![10.0]), 1)
}

fn bounds(m: usize) -> ActionBounds {
    ActionBounds::uniform(m, -1.0, 1.0).unwrap()
}

#[test]
fn zero_task_or_action_dimensions_are_refused() {
    let e = Learner::<1, 0>::new(gfi(GfiConfig::default()), bounds(1)).unwrap_err();
    assert!(matches!(e, GfiError::DimensionMismatch { expected: 0, got: 1, .. }), "{e:?}");
    let e = ActionBounds::uniform(0, -1.0, 1.0).unwrap_err();
    assert!(matches!(e, GfiError::InvalidConfig { name: "action dimension", .. }), "{e:?}");
    // With bounds of the right (empty) length impossible, check the config's own test too.
    let e = gfi(GfiConfig::default()).validate(1, 0).unwrap_err();
    assert!(matches!(e, GfiError::InvalidConfig { name: "action dimension", .. }), "{e:?}");
    let cfg = LearnerConfig::new(Method::Gfi(GfiConfig::default()), Region::new(vec![], vec![]), 1);
    let e = Learner::<0, 3>::new(cfg, bounds(3)).unwrap_err();
    assert!(matches!(e, GfiError::InvalidConfig { name: "task dimension", .. }), "{e:?}");
}

#[test]
fn candidate_counts_near_the_top_of_usize_are_refused_not_wrapped() {
    for (local, comb) in [(usize::MAX, 1), (1, usize::MAX), (usize::MAX, usize::MAX)] {
        let g = GfiConfig {
            local_candidates: local,
            combination_candidates: comb,
            ..GfiConfig::paper()
        };
        let e = Learner::<1, 3>::new(gfi(g), bounds(3)).unwrap_err();
        assert!(matches!(e, GfiError::TooLarge { what: "candidates per iteration", .. }), "{e:?}");
    }
    // 10^11 candidates is refused, not attempted.
    let g = GfiConfig { local_candidates: 100_000_000_000, ..GfiConfig::paper() };
    assert!(matches!(
        Learner::<1, 3>::new(gfi(g), bounds(3)),
        Err(GfiError::TooLarge { requested: 100_000_000_005, .. })
    ));
    // The documented bound itself is accepted.
    let g = GfiConfig { local_candidates: limits::MAX_CANDIDATES - 5, ..GfiConfig::paper() };
    assert!(Learner::<1, 3>::new(gfi(g), bounds(3)).is_ok());
    let m = MooreConfig { uniform_candidates: usize::MAX, ..MooreConfig::default() };
    let cfg = LearnerConfig::new(Method::Moore(m), Region::new(vec![0.0], vec![1.0]), 1);
    assert!(matches!(Learner::<1, 3>::new(cfg, bounds(3)), Err(GfiError::TooLarge { .. })));
    let g = GfiConfig { combination_pool: usize::MAX, ..GfiConfig::paper() };
    assert!(matches!(Learner::<1, 3>::new(gfi(g), bounds(3)), Err(GfiError::TooLarge { .. })));
    let mut c = gfi(GfiConfig::default());
    c.goodness_k = usize::MAX;
    assert!(matches!(
        Learner::<1, 3>::new(c, bounds(3)),
        Err(GfiError::TooLarge { what: "goodness_k", .. })
    ));
    let g = GfiConfig {
        screen: ScreenConfig {
            action_search: ActionSearch::Budgeted { leaves: usize::MAX },
            ..ScreenConfig::default()
        },
        ..GfiConfig::paper()
    };
    assert!(matches!(Learner::<1, 3>::new(gfi(g), bounds(3)), Err(GfiError::TooLarge { .. })));
}

#[test]
fn action_bounds_are_validated_on_construction_so_clip_cannot_panic() {
    assert_eq!(
        ActionBounds::new(vec![0.0, 2.0], vec![1.0, 1.0]).unwrap_err(),
        GfiError::InvalidBounds { index: 1, lower: 2.0, upper: 1.0 }
    );
    assert!(matches!(
        ActionBounds::new(vec![0.0, f64::NAN], vec![1.0, 1.0]),
        Err(GfiError::NonFinite { what: "lower action bound", index: 1, .. })
    ));
    assert!(matches!(
        ActionBounds::new(vec![0.0], vec![1.0, f64::INFINITY]),
        Err(GfiError::DimensionMismatch { expected: 1, got: 2, .. })
    ));
    assert!(matches!(ActionBounds::uniform(3, 1.0, -1.0), Err(GfiError::InvalidBounds { .. })));
    let b = ActionBounds::new(vec![-1.0, 0.0, 2.0], vec![1.0, 0.0, 3.0]).unwrap();
    let mut a = [5.0, f64::NAN, -7.0];
    b.clip(&mut a).unwrap();
    assert_eq!(a, [1.0, 0.0, 2.0]);
    let mut wrong = [0.0; 4];
    assert!(matches!(
        b.clip(&mut wrong),
        Err(GfiError::DimensionMismatch { expected: 4, got: 3, .. })
    ));
    assert!(b.contains(&[0.0, 0.0, 2.5]) && !b.contains(&[0.0, 0.1, 2.5]) && !b.contains(&[0.0]));
    // Deserialising checks as well.
    assert!(decode_raw_bounds(vec![2.0], vec![1.0]).is_err());
    assert!(decode_raw_bounds(vec![f64::NAN], vec![1.0]).is_err());
    assert_eq!(decode_raw_bounds(vec![0.0], vec![1.0]).unwrap().upper(), &[1.0]);
    // A learner refuses bounds of the wrong dimension.
    assert!(matches!(
        Learner::<1, 4>::new(gfi(GfiConfig::default()), bounds(3)),
        Err(GfiError::DimensionMismatch { expected: 4, got: 3, .. })
    ));
    // RFI's sampling box of the wrong dimension too.
    let cfg = LearnerConfig::new(
        Method::Rfi(RfiConfig { sampling: bounds(2) }),
        Region::new(vec![0.0], vec![1.0]),
        0,
    );
    assert!(matches!(
        Learner::<1, 3>::new(cfg, bounds(3)),
        Err(GfiError::DimensionMismatch { .. })
    ));
}

/// Bounds through serde: a raw pair of lists encoded, then decoded as `ActionBounds`.
fn decode_raw_bounds(lower: Vec<f64>, upper: Vec<f64>) -> Result<ActionBounds, postcard::Error> {
    #[derive(serde::Serialize)]
    struct Raw {
        lower: Vec<f64>,
        upper: Vec<f64>,
    }
    let bytes = postcard::to_allocvec(&Raw { lower, upper }).unwrap();
    postcard::from_bytes(&bytes)
}

#[test]
fn grids_and_reservations_too_large_to_allocate_are_refused() {
    let r = Region::new(vec![0.0, 0.0], vec![1.0, 1.0]);
    let e = query::grid(&r, [usize::MAX, 2]).unwrap_err();
    assert!(matches!(e, GfiError::TooLarge { what: "grid size", .. }), "{e:?}");
    let e = query::grid(&r, [1 << 15, 1 << 14]).unwrap_err();
    assert_eq!(
        e,
        GfiError::TooLarge {
            what: "grid size",
            requested: 1 << 29,
            limit: limits::MAX_GRID_POINTS as u128
        }
    );
    assert_eq!(query::grid(&r, [3, 2]).unwrap().len(), 6);
    // A region whose width overflows is refused (its uniform goals would be ∞ or NaN).
    let wide = Region::new(vec![-1e308], vec![1e308]);
    assert!(matches!(wide.validate(1), Err(GfiError::InvalidConfig { name: "region width", .. })));

    let plant = Linear::<1, 4>::new(1.0, 1.0);
    let mut l = Learner::<1, 4>::new(gfi(GfiConfig::default()), plant.bounds()).unwrap();
    for n in [usize::MAX, limits::MAX_ENTRIES + 1] {
        let e = l.reserve(n).unwrap_err();
        assert!(matches!(e, GfiError::TooLarge { what: "entries to reserve", .. }), "{n}: {e:?}");
    }
    assert!(l.reserve(1000).is_ok());
}

struct Negative;
impl Plant<1, 2> for Negative {
    fn bounds(&self) -> ActionBounds {
        ActionBounds::uniform(2, -1.0, 1.0).unwrap()
    }
    fn execute(&mut self, a: &[f64; 2]) -> Result<Outcome<1>, PlantFailure> {
        Ok(Outcome { result: [a[0]], effort: a[1] })
    }
}

#[test]
fn a_negative_effort_from_the_plant_is_refused_and_not_stored() {
    let cfg = LearnerConfig::new(
        Method::Gfi(GfiConfig::default()),
        Region::new(vec![-1.0], vec![1.0]),
        2,
    );
    let mut l = Learner::<1, 2>::new(cfg, Negative.bounds()).unwrap();
    l.seed(&mut Negative, &[[0.5, 0.25]]).unwrap();
    assert_eq!(
        l.seed(&mut Negative, &[[0.5, -0.25]]).unwrap_err(),
        GfiError::NegativeEffort { value: -0.25 }
    );
    assert_eq!(l.table().len(), 1);
    assert_eq!(l.iteration(), 1);
    // -0.0 is zero effort, accepted.
    l.seed(&mut Negative, &[[0.1, -0.0]]).unwrap();
}

/// A valid state of every learner kind, to mutate.
fn valid_states() -> Vec<Vec<u8>> {
    let plant = Linear::<1, 4>::new(10.0, 3.0);
    let region = Region::new(vec![0.0], vec![60.0]);
    let mut out = Vec::new();
    for method in [
        Method::Gfi(GfiConfig::default()),
        Method::Moore(MooreConfig::default()),
        Method::Rfi(RfiConfig { sampling: plant.bounds() }),
    ] {
        let mut cfg = LearnerConfig::new(method, region.clone(), 11);
        cfg.goal = GoalChoice::RangeExpansion { axis: 0, step_fraction: 0.2 };
        let mut l = Learner::<1, 4>::new(cfg, plant.bounds()).unwrap();
        let mut p = plant.clone();
        l.seed(&mut p, &[[0.5, 0.0, 0.0, 0.0], [0.0, 0.7, 0.1, 0.0]]).unwrap();
        l.run(&mut p, 25).unwrap();
        // One state with a pending proposal of ask/tell learning, one without.
        if out.len() == 1 {
            l.propose(&plant).unwrap();
        }
        out.push(l.to_bytes().unwrap());
    }
    out
}

/// Re-frames a payload with the right length and checksum, so the mutation reaches the decoder.
fn reframe(payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(payload.len() + 24);
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(payload);
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

#[derive(Debug, Clone)]
enum Mutation {
    /// XOR a byte.
    Flip(usize, u8),
    /// Overwrite 8 bytes with a special double (NaN, −1, ∞, 1e300, −0, a huge count).
    Special(usize, u64),
    /// Insert a byte.
    Insert(usize, u8),
    /// Remove a run of bytes.
    Remove(usize, usize),
    /// Set a byte to a varint continuation (a huge length or count).
    Huge(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let specials = prop::sample::select(vec![
        f64::NAN.to_bits(),
        (-1.0f64).to_bits(),
        f64::INFINITY.to_bits(),
        f64::NEG_INFINITY.to_bits(),
        1e300f64.to_bits(),
        (-0.0f64).to_bits(),
        u64::MAX,
        0x00ff_ffff_ffff_ffff,
    ]);
    prop_oneof![
        (any::<usize>(), 1u8..=255).prop_map(|(i, x)| Mutation::Flip(i, x)),
        (any::<usize>(), specials).prop_map(|(i, b)| Mutation::Special(i, b)),
        (any::<usize>(), any::<u8>()).prop_map(|(i, x)| Mutation::Insert(i, x)),
        (any::<usize>(), 1usize..16).prop_map(|(i, n)| Mutation::Remove(i, n)),
        any::<usize>().prop_map(Mutation::Huge),
    ]
}

fn apply(payload: &mut Vec<u8>, m: &Mutation) {
    let n = payload.len();
    match *m {
        Mutation::Flip(i, x) => payload[i % n] ^= x,
        Mutation::Special(i, bits) => {
            let at = i % n.saturating_sub(8).max(1);
            let end = (at + 8).min(n);
            payload[at..end].copy_from_slice(&bits.to_le_bytes()[..end - at]);
        }
        Mutation::Insert(i, x) => payload.insert(i % (n + 1), x),
        Mutation::Remove(i, k) => {
            let at = i % n;
            payload.drain(at..(at + k).min(n));
        }
        Mutation::Huge(i) => payload[i % n] = 0xff,
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 384, ..ProptestConfig::default() })]

    /// Mutated valid states that pass the checksum: the decoder never panics; whatever it
    /// accepts is a learner that runs, evaluates to finite numbers and saves again.
    #[test]
    fn mutated_states_are_refused_or_load_into_a_working_learner(
        which in 0usize..3,
        mutations in prop::collection::vec(mutation(), 1..4),
    ) {
        let states = valid_states();
        let header = 20;
        let bytes = &states[which];
        let mut payload = bytes[header..bytes.len() - 4].to_vec();
        for m in &mutations {
            if payload.is_empty() {
                break;
            }
            apply(&mut payload, m);
        }
        let framed = reframe(&payload);
        if let Ok(mut l) = Learner::<1, 4>::from_bytes(&framed) {
            let mut p = Linear::<1, 4>::new(10.0, 3.0);
            // A few steps: each is Ok or a typed error, in bounded time.
            for _ in 0..5 {
                let _ = l.step(&mut p);
            }
            for e in l.table().entries() {
                prop_assert!(e.action.iter().all(|v| v.is_finite()));
                prop_assert!(e.effort >= 0.0 && !e.effort.is_nan());
            }
            let grid = query::grid(&l.config().region, [11]).unwrap();
            if let Ok(perf) = query::performance(l.table(), &grid, &Penalty::default()) {
                // +∞ is possible (a region so wide that squared distances overflow), NaN not.
                prop_assert!(!perf.penalty.is_nan() && perf.penalty >= 0.0, "{perf:?}");
            }
            let again = l.to_bytes().unwrap();
            prop_assert!(Learner::<1, 4>::from_bytes(&again).is_ok());
        }
    }
}
