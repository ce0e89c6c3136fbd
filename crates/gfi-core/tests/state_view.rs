//! Every state is readable without its shape as types: `StateView::from_bytes` reads states of
//! shapes (1, 2), (2, 18), (3, 5) and (1, 64) written by GFI, Moore and RFI learners (and a
//! 4000-entry (2, 3) table whose index holds levels of trees), with the entries,
//! configuration, bounds, iteration, pending proposal and metadata the learner holds; its
//! best-entry performance and lookups equal `query::performance` / `query::best_entry` on
//! the learner's table to the bit; it refuses damaged and senseless states with exactly the
//! errors `Learner::from_bytes` gives. The metadata round-trips and is bounded.

mod common;

use common::Linear;
use gfi_core::rng::{stream, uniform};
use gfi_core::{
    ActionBounds, FORMAT_VERSION, GfiConfig, GfiError, Learner, LearnerConfig, MAGIC, Method,
    MooreConfig, OLDEST_FORMAT_VERSION, Outcome, Penalty, Plant, PlantFailure, Region, RfiConfig,
    StateView, limits, peek_header, query,
};

/// A nonlinear plant of any shape that fails for a[0] > 0.85 (so states hold failures):
/// result_k = Σ_j w_kj (a_j + 0.1 sin 3a_j), effort = Σ_j (1 + j mod 3) a_j².
struct Swing<const N: usize, const M: usize>;

impl<const N: usize, const M: usize> Swing<N, M> {
    fn effort(a: &[f64; M]) -> f64 {
        a.iter().enumerate().map(|(j, v)| (1 + j % 3) as f64 * v * v).sum()
    }
}

impl<const N: usize, const M: usize> Plant<N, M> for Swing<N, M> {
    fn bounds(&self) -> ActionBounds {
        ActionBounds::uniform(M, -1.0, 1.0).unwrap()
    }
    fn execute(&mut self, a: &[f64; M]) -> Result<Outcome<N>, PlantFailure> {
        if a[0] > 0.85 {
            return Err(PlantFailure { reason: "out of reach".into() });
        }
        let result = std::array::from_fn(|k| {
            a.iter()
                .enumerate()
                .map(|(j, v)| {
                    (1.0 + ((k * 5 + j * 3) % 7) as f64 / 7.0) * (v + 0.1 * (3.0 * v).sin())
                })
                .sum()
        });
        Ok(Outcome { result, effort: Self::effort(a) })
    }
    fn predicted_effort(&self, a: &[f64; M]) -> Option<f64> {
        Some(Self::effort(a))
    }
}

/// A learner of shape (N, M) with `method` over the box [-w, w]^N, seeded with a success and a
/// failure.
fn learner<const N: usize, const M: usize>(method: Method, w: f64) -> Learner<N, M> {
    let cfg = LearnerConfig::new(method, Region::new(vec![-w; N], vec![w; N]), 7);
    let mut l = Learner::<N, M>::new(cfg, Swing::<N, M>.bounds()).unwrap();
    let mut fail = [0.0; M];
    fail[0] = 0.9;
    let mut near = [0.0; M];
    near[M - 1] = 0.3;
    l.seed(&mut Swing::<N, M>, &[[0.1; M], fail, near]).unwrap();
    l
}

/// The bits of a performance, to compare exactly.
fn bits(p: &query::Performance) -> [u64; 3] {
    [p.penalty.to_bits(), p.error.to_bits(), p.effort.to_bits()]
}

/// Penalties to evaluate with: the default, other weights, effort alone.
fn penalties() -> [Penalty; 3] {
    [
        Penalty::default(),
        Penalty { error_weight: 7.5, effort_weight: 0.03 },
        Penalty { error_weight: 0.0, effort_weight: 2.0 },
    ]
}

/// Everything a view of `l`'s state must agree on with `l`, plus the typed errors of damaged
/// bytes, for a learner of shape (N, M) and an evaluation grid of `counts`.
fn check_view<const N: usize, const M: usize>(l: &Learner<N, M>, counts: [usize; N]) {
    let bytes = l.to_bytes().unwrap();
    let v = StateView::from_bytes(&bytes).unwrap();
    let h = peek_header(&bytes).unwrap();
    assert_eq!((v.task_dim(), v.action_dim()), (N, M));
    assert_eq!((h.task_dim, h.action_dim), (N, M));
    assert_eq!(v.config(), l.config());
    assert_eq!(v.bounds(), l.bounds());
    assert_eq!(v.iteration(), l.iteration());
    assert_eq!(v.pending_id(), l.pending().map(|p| p.id));
    assert_eq!(v.metadata(), l.metadata());
    let entries = l.table().entries();
    assert_eq!(v.entries().len(), entries.len());
    assert_eq!(v.successes(), l.table().successes());
    for (x, y) in v.entries().iter().zip(entries) {
        let x_action: Vec<u64> = x.action.iter().map(|c| c.to_bits()).collect();
        let y_action: Vec<u64> = y.action.iter().map(|c| c.to_bits()).collect();
        assert_eq!(x_action, y_action);
        let x_result = x.result.as_ref().map(|r| r.iter().map(|c| c.to_bits()).collect::<Vec<_>>());
        let y_result = y.result.map(|r| r.iter().map(|c| c.to_bits()).collect::<Vec<_>>());
        assert_eq!(x_result, y_result);
        assert_eq!(x.effort.to_bits(), y.effort.to_bits());
        assert_eq!((x.in_range, x.origin), (y.in_range, y.origin));
    }
    assert!(entries.iter().any(|e| e.result.is_none()), "the fixture has a failure");

    // The grid of a runtime dimension is the typed grid.
    let grid = query::grid(&l.config().region, counts).unwrap();
    let dyn_grid = v.grid(&counts).unwrap();
    assert_eq!(dyn_grid.len(), grid.len());
    for (a, b) in dyn_grid.iter().zip(&grid) {
        assert_eq!(a.iter().map(|c| c.to_bits()).collect::<Vec<_>>(), b.map(f64::to_bits));
    }
    // Goals beyond the region too (the table's results spread wider than it).
    let mut rng = stream(5, "state-view-test", (N * 100 + M) as u64);
    let w = l.config().region.upper[0];
    let wide: Vec<[f64; N]> =
        (0..60).map(|_| std::array::from_fn(|_| uniform(&mut rng, -3.0 * w, 3.0 * w))).collect();
    let wide_dyn: Vec<Vec<f64>> = wide.iter().map(|g| g.to_vec()).collect();
    for penalty in penalties() {
        let typed = query::performance(l.table(), &grid, &penalty).unwrap();
        let viewed = v.performance(&dyn_grid, &penalty).unwrap();
        assert_eq!(bits(&viewed), bits(&typed), "{penalty:?}: {viewed:?} vs {typed:?}");
        // Fixed-size goals are accepted as they are.
        assert_eq!(bits(&v.performance(&grid, &penalty).unwrap()), bits(&typed));
        let typed = query::performance(l.table(), &wide, &penalty).unwrap();
        assert_eq!(bits(&v.performance(&wide_dyn, &penalty).unwrap()), bits(&typed));
        for g in &wide {
            let t = query::best_entry(l.table(), g, &penalty).unwrap();
            let s = v.best_entry(g, &penalty).unwrap();
            assert_eq!(s.index, t.index);
            assert_eq!(
                (s.penalty.to_bits(), s.error.to_bits()),
                (t.penalty.to_bits(), t.error.to_bits())
            );
        }
    }

    // Damaged bytes: the same error as the typed decoder, of the expected kind.
    let same = |bad: &[u8]| {
        let e = StateView::from_bytes(bad).unwrap_err();
        assert_eq!(
            format!("{e:?}"),
            format!("{:?}", Learner::<N, M>::from_bytes(bad).unwrap_err())
        );
        e
    };
    for cut in [0, 7, 12, 19, 20, bytes.len() / 2, bytes.len() - 1] {
        let e = same(&bytes[..cut]);
        assert!(matches!(e, GfiError::Truncated { .. } | GfiError::BadMagic), "cut {cut}: {e:?}");
    }
    for byte in (20..bytes.len()).step_by(bytes.len() / 40 + 1) {
        let mut bad = bytes.clone();
        bad[byte] ^= 0x04;
        let e = same(&bad);
        assert!(matches!(e, GfiError::ChecksumMismatch { .. }), "byte {byte}: {e:?}");
    }
    for version in [OLDEST_FORMAT_VERSION - 1, FORMAT_VERSION + 1, 0] {
        let mut bad = bytes.clone();
        bad[8..12].copy_from_slice(&version.to_le_bytes());
        let e = same(&bad);
        assert_eq!(e, GfiError::UnsupportedVersion { found: version, supported: FORMAT_VERSION });
    }
    let mut bad = bytes.clone();
    bad[0] ^= 1;
    assert_eq!(same(&bad), GfiError::BadMagic);
}

#[test]
fn states_of_every_shape_are_read_as_the_learner_holds_them() {
    // (1, 2): GFI (ours).
    let mut l = learner::<1, 2>(Method::Gfi(GfiConfig::default()), 1.0);
    l.run(&mut Swing, 80).unwrap();
    check_view(&l, [41]);

    // (2, 18): the paper's GFI on the linear plant of the acceptance tests.
    let plant = Linear::<2, 18>::new(1.0, 1.0);
    let cfg = LearnerConfig::new(
        Method::Gfi(GfiConfig::paper()),
        Region::new(vec![-3.0, -3.0], vec![3.0, 3.0]),
        3,
    );
    let mut l = Learner::<2, 18>::new(cfg, plant.bounds()).unwrap();
    let mut p = plant.clone();
    l.seed(&mut p, &[[0.05; 18], [-0.05; 18]]).unwrap();
    l.run(&mut p, 60).unwrap();
    // Linear never fails: record one failure through ask/tell.
    let prop = l.propose(&plant).unwrap();
    l.record(prop.id, Err(PlantFailure { reason: "dropped".into() })).unwrap();
    l.run(&mut p, 5).unwrap();
    check_view(&l, [9, 7]);

    // (3, 5): Moore, saved with a pending proposal.
    let mut l = learner::<3, 5>(Method::Moore(MooreConfig::default()), 2.0);
    l.run(&mut Swing, 50).unwrap();
    let prop = l.propose(&Swing::<3, 5>).unwrap();
    check_view(&l, [4, 3, 5]);
    assert_eq!(StateView::from_bytes(&l.to_bytes().unwrap()).unwrap().pending_id(), Some(prop.id));

    // (1, 64): random fill-in, and GFI.
    let sampling = Swing::<1, 64>.bounds();
    let mut l = learner::<1, 64>(Method::Rfi(RfiConfig { sampling }), 8.0);
    l.run(&mut Swing, 60).unwrap();
    check_view(&l, [33]);
    let mut l = learner::<1, 64>(Method::Gfi(GfiConfig::default()), 8.0);
    l.run(&mut Swing, 40).unwrap();
    check_view(&l, [33]);

    // A large table, whose result index holds levels of pruned trees: the scan still gives
    // the index's answers.
    let sampling = Swing::<2, 3>.bounds();
    let mut l = learner::<2, 3>(Method::Rfi(RfiConfig { sampling }), 1.5);
    l.run(&mut Swing, 4000).unwrap();
    check_view(&l, [26, 13]);
}

#[test]
fn a_state_of_another_shape_is_refused_by_a_typed_learner_and_read_by_a_view() {
    let mut l = learner::<1, 2>(Method::Gfi(GfiConfig::default()), 1.0);
    l.run(&mut Swing, 10).unwrap();
    let bytes = l.to_bytes().unwrap();
    let e = Learner::<2, 18>::from_bytes(&bytes).unwrap_err();
    assert!(matches!(e, GfiError::DimensionMismatch { what: "task dimension", .. }), "{e:?}");
    let v = StateView::from_bytes(&bytes).unwrap();
    assert_eq!((v.task_dim(), v.action_dim(), v.entries().len()), (1, 2, 13));
}

#[test]
fn metadata_round_trips_bit_identically_and_changes_no_decision() {
    let hello = r#"{"hello":"toy-plant","task_dim":1,"region":[[-1.0],[1.0]],"units":{"result":"m","effort":"rad²/s⁴"}}"#;
    let mut plain = learner::<1, 2>(Method::Gfi(GfiConfig::default()), 1.0);
    let mut tagged = plain.clone();
    assert_eq!(tagged.metadata(), None);
    tagged.set_metadata(Some(hello.to_owned())).unwrap();
    assert_eq!(tagged.metadata(), Some(hello));
    plain.run(&mut Swing, 30).unwrap();
    tagged.run(&mut Swing, 30).unwrap();
    assert_eq!(tagged.table().entries(), plain.table().entries());

    let bytes = tagged.to_bytes().unwrap();
    let back = Learner::<1, 2>::from_bytes(&bytes).unwrap();
    assert_eq!(back.metadata(), Some(hello));
    assert_eq!(back.to_bytes().unwrap(), bytes, "a state with metadata re-saves bit-identically");
    let v = StateView::from_bytes(&bytes).unwrap();
    assert_eq!(v.metadata(), Some(hello));
    check_view(&tagged, [21]);

    // The empty text is metadata too; None removes it.
    tagged.set_metadata(Some(String::new())).unwrap();
    let b = tagged.to_bytes().unwrap();
    assert_eq!(StateView::from_bytes(&b).unwrap().metadata(), Some(""));
    assert_eq!(Learner::<1, 2>::from_bytes(&b).unwrap().to_bytes().unwrap(), b);
    tagged.set_metadata(None).unwrap();
    assert_eq!(tagged.to_bytes().unwrap(), plain.to_bytes().unwrap());
}

/// A state's payload re-framed with the right length and checksum.
fn reframe(payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(payload);
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

#[test]
fn metadata_beyond_its_limit_is_refused_when_set_and_when_decoded() {
    let mut l = learner::<1, 2>(Method::Gfi(GfiConfig::default()), 1.0);
    l.set_metadata(Some("kept".into())).unwrap();
    let long = "x".repeat(limits::MAX_METADATA_BYTES + 1);
    let e = l.set_metadata(Some(long.clone())).unwrap_err();
    let refusal = GfiError::TooLarge {
        what: "metadata bytes",
        requested: limits::MAX_METADATA_BYTES as u128 + 1,
        limit: limits::MAX_METADATA_BYTES as u128,
    };
    assert_eq!(e, refusal);
    assert_eq!(l.metadata(), Some("kept"), "a refused text leaves the metadata as it was");
    // The limit itself is accepted and round-trips.
    let full = "é".repeat(limits::MAX_METADATA_BYTES / 2);
    l.set_metadata(Some(full.clone())).unwrap();
    let bytes = l.to_bytes().unwrap();
    assert_eq!(StateView::from_bytes(&bytes).unwrap().metadata(), Some(full.as_str()));
    assert_eq!(Learner::<1, 2>::from_bytes(&bytes).unwrap().to_bytes().unwrap(), bytes);

    // A crafted state carrying the over-long text (it ends the payload: Some, varint length,
    // bytes) is refused by both decoders alike.
    l.set_metadata(None).unwrap();
    let good = l.to_bytes().unwrap();
    let mut payload = good[20..good.len() - 4].to_vec();
    assert_eq!(payload.pop(), Some(0));
    payload.push(1);
    let mut len = long.len();
    while len >= 0x80 {
        payload.push((len as u8 & 0x7f) | 0x80);
        len >>= 7;
    }
    payload.push(len as u8);
    payload.extend_from_slice(long.as_bytes());
    let bad = reframe(&payload);
    assert_eq!(StateView::from_bytes(&bad).unwrap_err(), refusal);
    assert_eq!(Learner::<1, 2>::from_bytes(&bad).unwrap_err(), refusal);
}

#[test]
fn mutated_states_are_refused_or_loaded_alike_by_both_decoders() {
    // Mutations re-framed with a valid checksum reach the sense checks: whatever the typed
    // decoder refuses (but for the shape), the view refuses with the same error, and what it
    // loads the view loads as the learner holds it.
    let mut a = learner::<1, 2>(Method::Gfi(GfiConfig::default()), 1.0);
    a.run(&mut Swing, 25).unwrap();
    let mut b = learner::<3, 5>(Method::Moore(MooreConfig::default()), 2.0);
    b.run(&mut Swing, 25).unwrap();
    b.propose(&Swing::<3, 5>).unwrap();
    let specials = [f64::NAN, -1.0, f64::INFINITY, 1e300, 5.0];
    let (mut loaded, mut refused) = (0, 0);
    for (which, good) in [a.to_bytes().unwrap(), b.to_bytes().unwrap()].iter().enumerate() {
        let payload = &good[20..good.len() - 4];
        let mut rng = stream(9, "state-view-mutations", which as u64);
        for round in 0..400 {
            let mut p = payload.to_vec();
            let at = (uniform(&mut rng, 0.0, p.len() as f64) as usize).min(p.len() - 1);
            if round % 2 == 0 {
                p[at] ^= 1 << (round % 8);
            } else {
                let v = specials[round % specials.len()].to_le_bytes();
                let end = (at + 8).min(p.len());
                p[at..end].copy_from_slice(&v[..end - at]);
            }
            let bytes = reframe(&p);
            let view = StateView::from_bytes(&bytes);
            let typed = match which {
                0 => Learner::<1, 2>::from_bytes(&bytes).map(|l| l.to_bytes().unwrap()),
                _ => Learner::<3, 5>::from_bytes(&bytes).map(|l| l.to_bytes().unwrap()),
            };
            match (typed, view) {
                (Ok(saved), Ok(v)) => {
                    loaded += 1;
                    assert_eq!(StateView::from_bytes(&saved).unwrap(), v, "round {round}");
                }
                (Err(GfiError::DimensionMismatch { what, .. }), _)
                    if what == "task dimension" || what == "action dimension" => {}
                (Err(e), Err(f)) => {
                    refused += 1;
                    // As text: an error may carry a NaN, which equals nothing.
                    assert_eq!(format!("{e:?}"), format!("{f:?}"), "round {round}");
                }
                (t, v) => panic!("round {round}: typed {:?}, view {:?}", t.map(|_| ()), v),
            }
        }
    }
    assert!(loaded > 50 && refused > 100, "loaded {loaded}, refused {refused}");
}

#[test]
fn bad_goals_empty_tables_and_bad_penalties_are_typed_errors() {
    let mut l = learner::<1, 2>(Method::Gfi(GfiConfig::default()), 1.0);
    l.run(&mut Swing, 5).unwrap();
    let v = StateView::from_bytes(&l.to_bytes().unwrap()).unwrap();
    let pen = Penalty::default();
    assert_eq!(
        v.performance(&[vec![0.0], vec![0.0, 1.0]], &pen).unwrap_err(),
        GfiError::DimensionMismatch { what: "goal", expected: 1, got: 2 }
    );
    let e = v.performance(&[vec![f64::NAN]], &pen).unwrap_err();
    assert!(matches!(e, GfiError::NonFinite { what: "goal", index: 0, .. }), "{e:?}");
    let e = v.best_entry(&[f64::INFINITY], &pen).unwrap_err();
    assert!(matches!(e, GfiError::NonFinite { what: "goal", index: 0, .. }), "{e:?}");
    let e = v.best_entry(&[], &pen).unwrap_err();
    assert_eq!(e, GfiError::DimensionMismatch { what: "goal", expected: 1, got: 0 });
    let none: [Vec<f64>; 0] = [];
    let e = v.performance(&none, &pen).unwrap_err();
    assert!(matches!(e, GfiError::InvalidConfig { name: "grid size", .. }), "{e:?}");
    for bad in [
        Penalty { error_weight: -1.0, effort_weight: 1.0 },
        Penalty { error_weight: f64::NAN, effort_weight: 1.0 },
        Penalty { error_weight: 1.0, effort_weight: 0.0 },
    ] {
        let e = v.performance(&[vec![0.0]], &bad).unwrap_err();
        assert!(matches!(e, GfiError::InvalidConfig { .. }), "{bad:?}: {e:?}");
    }
    let e = v.grid(&[3, 3]).unwrap_err();
    assert_eq!(e, GfiError::DimensionMismatch { what: "grid counts", expected: 1, got: 2 });
    let e = v.grid(&[0]).unwrap_err();
    assert!(matches!(e, GfiError::InvalidConfig { name: "grid count", .. }), "{e:?}");
    let e = v.grid(&[1 << 30]).unwrap_err();
    assert!(matches!(e, GfiError::TooLarge { what: "grid size", .. }), "{e:?}");

    // No entry at all, and failures only: no best entry, as on the typed table.
    let cfg = LearnerConfig::new(
        Method::Gfi(GfiConfig::default()),
        Region::new(vec![-1.0, -1.0], vec![1.0, 1.0]),
        1,
    );
    let mut empty = Learner::<2, 3>::new(cfg, Swing::<2, 3>.bounds()).unwrap();
    for round in 0..2 {
        let v = StateView::from_bytes(&empty.to_bytes().unwrap()).unwrap();
        assert_eq!(v.successes(), 0);
        assert_eq!(v.entries().len(), round);
        let grid = query::grid(&empty.config().region, [3, 3]).unwrap();
        assert_eq!(
            query::performance(empty.table(), &grid, &pen).unwrap_err(),
            GfiError::EmptyTable
        );
        assert_eq!(
            v.performance(&v.grid(&[3, 3]).unwrap(), &pen).unwrap_err(),
            GfiError::EmptyTable
        );
        assert_eq!(v.best_entry(&[0.0, 0.0], &pen).unwrap_err(), GfiError::EmptyTable);
        empty.seed(&mut Swing, &[[0.95, 0.0, 0.0]]).unwrap();
    }
}
