//! Saved learner state: a run killed mid-way and resumed from its last checkpoint continues bit
//! for bit like an uninterrupted run; truncated, corrupted, future-version and foreign bytes give
//! typed errors and load nothing.

mod common;

use common::Linear;
use gfi_core::{
    FORMAT_VERSION, GfiConfig, GfiError, GoalChoice, Learner, LearnerConfig, MAGIC, Method,
    MooreConfig, OLDEST_FORMAT_VERSION, Plant, Region, RfiConfig, StateView,
};

fn fresh(method: Method) -> (Learner<1, 12>, Linear<1, 12>) {
    let plant = Linear::<1, 12>::new(100.0, 6.0);
    let mut cfg = LearnerConfig::new(method, Region::new(vec![0.0], vec![2500.0]), 42);
    cfg.goal = GoalChoice::RangeExpansion { axis: 0, step_fraction: 0.1 };
    let mut l = Learner::new(cfg, plant.bounds()).unwrap();
    let mut p = plant.clone();
    let mut s = [0.0; 12];
    s[0] = 1.0;
    l.seed(&mut p, &[s]).unwrap();
    (l, plant)
}

#[test]
fn killed_and_resumed_runs_continue_bit_identically() {
    for method in [
        Method::Gfi(GfiConfig::paper()),
        Method::Moore(MooreConfig::default()),
        Method::Rfi(RfiConfig { sampling: Linear::<1, 12>::new(100.0, 6.0).bounds() }),
    ] {
        // Uninterrupted: 120 iterations.
        let (mut a, mut pa) = fresh(method.clone());
        a.run(&mut pa, 120).unwrap();
        let reference = a.to_bytes().unwrap();

        // Checkpoint every 25 iterations; "killed" after 87 (state after the last checkpoint lost).
        let (mut b, mut pb) = fresh(method.clone());
        let mut checkpoint = b.to_bytes().unwrap();
        for i in 1..=87 {
            b.step(&mut pb).unwrap();
            if i % 25 == 0 {
                checkpoint = b.to_bytes().unwrap();
            }
        }
        drop(b);
        let mut resumed = Learner::<1, 12>::from_bytes(&checkpoint).unwrap();
        assert_eq!(resumed.iteration(), 76); // 1 seed + 75 steps
        let remaining = 121 - resumed.iteration();
        resumed.run(&mut pb, remaining).unwrap();
        assert_eq!(resumed.to_bytes().unwrap(), reference, "{method:?}: resumed run diverged");
        // The rebuilt table carries the same goodness as the original.
        for (x, y) in resumed.table().entries().iter().zip(a.table().entries()) {
            assert_eq!(x.goodness.to_bits(), y.goodness.to_bits());
        }
    }
}

#[test]
fn damaged_bytes_are_rejected_with_typed_errors() {
    let (mut l, mut p) = fresh(Method::Gfi(GfiConfig::paper()));
    l.run(&mut p, 30).unwrap();
    let good = l.to_bytes().unwrap();
    assert_eq!(&good[..8], &MAGIC);
    assert!(Learner::<1, 12>::from_bytes(&good).is_ok());

    // Truncated anywhere.
    for cut in [0, 5, 12, 19, 20, good.len() / 2, good.len() - 1] {
        let e = Learner::<1, 12>::from_bytes(&good[..cut]).unwrap_err();
        assert!(matches!(e, GfiError::Truncated { .. } | GfiError::BadMagic), "cut {cut}: {e:?}");
    }
    // Every single flipped bit in the payload or checksum is caught.
    for byte in (20..good.len()).step_by(7) {
        let mut bad = good.clone();
        bad[byte] ^= 0x10;
        let e = Learner::<1, 12>::from_bytes(&bad).unwrap_err();
        assert!(matches!(e, GfiError::ChecksumMismatch { .. }), "byte {byte}: {e:?}");
    }
    // A future version.
    let mut future = good.clone();
    future[8..12].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
    assert_eq!(
        Learner::<1, 12>::from_bytes(&future).unwrap_err(),
        GfiError::UnsupportedVersion { found: FORMAT_VERSION + 1, supported: FORMAT_VERSION }
    );
    // A version before the oldest readable one is refused, not misread: a genuine version-6
    // file, whose payload is this one's (no proposal pending: version 8's empty list of
    // pending proposals is version 7's `None`, one zero byte) without the metadata that
    // version 7 appended (here `None`, one zero byte), framed with its own length and
    // checksum. Version 7 itself is read (`tests/batches.rs`).
    assert_eq!((OLDEST_FORMAT_VERSION, FORMAT_VERSION), (7, 8));
    let payload = &good[20..good.len() - 4];
    assert_eq!(payload.last(), Some(&0), "the metadata (None) closes the payload");
    let v6 = &payload[..payload.len() - 1];
    let mut past = Vec::new();
    past.extend_from_slice(&MAGIC);
    past.extend_from_slice(&6u32.to_le_bytes());
    past.extend_from_slice(&(v6.len() as u64).to_le_bytes());
    past.extend_from_slice(v6);
    let crc = crc32fast::hash(&past);
    past.extend_from_slice(&crc.to_le_bytes());
    let refusal = GfiError::UnsupportedVersion { found: 6, supported: FORMAT_VERSION };
    assert_eq!(Learner::<1, 12>::from_bytes(&past).unwrap_err(), refusal);
    assert_eq!(StateView::from_bytes(&past).unwrap_err(), refusal);
    // Foreign bytes.
    assert_eq!(
        Learner::<1, 12>::from_bytes(b"not a learner at all").unwrap_err(),
        GfiError::BadMagic
    );
    // A length field that lies.
    let mut long = good.clone();
    long[12..20].copy_from_slice(&u64::MAX.to_le_bytes());
    assert!(matches!(Learner::<1, 12>::from_bytes(&long).unwrap_err(), GfiError::Truncated { .. }));
    // Trailing garbage.
    let mut trailing = good.clone();
    trailing.push(0);
    assert!(matches!(
        Learner::<1, 12>::from_bytes(&trailing).unwrap_err(),
        GfiError::Decode { .. }
    ));
    // The right bytes for the wrong shape.
    assert!(matches!(
        Learner::<1, 6>::from_bytes(&good).unwrap_err(),
        GfiError::DimensionMismatch { what: "action dimension", expected: 6, got: 12 }
    ));
    assert!(matches!(
        Learner::<2, 12>::from_bytes(&good).unwrap_err(),
        GfiError::DimensionMismatch { .. }
    ));
}

/// Past 1087 entries the nearest-action search is budgeted, and its answers depend on the
/// index's trees; the trees are rebuilt from the entries in insertion order, so a resumed run
/// still continues bit for bit.
#[test]
fn resumed_runs_continue_bit_identically_with_the_budgeted_search() {
    let (mut a, mut pa) = fresh(Method::Gfi(GfiConfig::paper()));
    a.run(&mut pa, 1299).unwrap();
    let checkpoint = a.to_bytes().unwrap();
    a.run(&mut pa, 150).unwrap();
    assert!(a.table().len() > 1087);
    let mut resumed = Learner::<1, 12>::from_bytes(&checkpoint).unwrap();
    let mut pb = Linear::<1, 12>::new(100.0, 6.0);
    resumed.run(&mut pb, 150).unwrap();
    assert_eq!(resumed.to_bytes().unwrap(), a.to_bytes().unwrap());
}
