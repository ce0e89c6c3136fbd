//! Fuzz target: the learner-state decoder. Two modes, chosen by the first input byte:
//!
//! - raw: the rest of the input is handed to `Learner::from_bytes` as it is (accidents:
//!   truncation, bad magic, wrong checksums);
//! - structured (the default, since raw inputs almost never pass the checksum): the input is a
//!   list of patches (offset, byte) applied to the payload of a valid state built once here,
//!   which is then framed again with the right length and checksum, so that every mutation
//!   reaches the decoder and its sense checks.
//!
//! Whatever decodes must be a working learner: a few steps run, the performance over a grid
//! is a number (not NaN; it may be +∞ for a region so wide that squared distances overflow),
//! and it saves again to bytes that decode. The shape-free reader, `StateView::from_bytes`,
//! must agree: it loads what the learner loads (with the same performance, to the bit) and
//! refuses what the learner refuses with the same error, unless the mutation changed the
//! shape (which only the typed learner refuses); whatever it loads evaluates without panic.
#![no_main]

use std::sync::OnceLock;

use gfi_core::{
    ActionBounds, FORMAT_VERSION, GfiConfig, GfiError, GoalChoice, Learner, LearnerConfig, MAGIC,
    Method, MooreConfig, Outcome, Penalty, Plant, PlantFailure, Region, RfiConfig, StateView,
    query,
};
use libfuzzer_sys::fuzz_target;

/// result = Σ a, effort = Σ a²; fails for a[0] > 0.9 (so states hold failures too).
struct Sum;
impl Plant<1, 4> for Sum {
    fn bounds(&self) -> ActionBounds {
        ActionBounds::uniform(4, -1.0, 1.0).expect("constant bounds")
    }
    fn execute(&mut self, a: &[f64; 4]) -> Result<Outcome<1>, PlantFailure> {
        if a[0] > 0.9 {
            return Err(PlantFailure { reason: "out of reach".into() });
        }
        Ok(Outcome { result: [a.iter().sum()], effort: a.iter().map(|v| v * v).sum() })
    }
}

fn states() -> &'static [Vec<u8>] {
    static STATES: OnceLock<Vec<Vec<u8>>> = OnceLock::new();
    STATES.get_or_init(|| {
        let region = Region::new(vec![-2.0], vec![2.0]);
        [
            Method::Gfi(GfiConfig::default()),
            Method::Moore(MooreConfig::default()),
            Method::Rfi(RfiConfig { sampling: Sum.bounds() }),
        ]
        .into_iter()
        .map(|method| {
            let mut cfg = LearnerConfig::new(method, region.clone(), 3);
            cfg.goal = GoalChoice::RangeExpansion { axis: 0, step_fraction: 0.2 };
            let mut l = Learner::<1, 4>::new(cfg, Sum.bounds()).expect("valid config");
            l.seed(&mut Sum, &[[0.2, 0.0, 0.0, 0.0], [0.95, 0.0, 0.1, 0.0]]).expect("seeds");
            l.run(&mut Sum, 20).expect("run");
            // The Moore state carries a pending ask/tell proposal.
            if matches!(l.config().method, Method::Moore(_)) {
                l.propose(&Sum).expect("propose");
            }
            l.to_bytes().expect("encode")
        })
        .collect()
    })
}

fn frame(payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(payload.len() + 24);
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(payload);
    let crc = crc32(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

/// CRC-32 (IEEE), bitwise: the fuzz crate keeps its dependencies to the crate under test.
fn crc32(data: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in data {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 == 1 { (crc >> 1) ^ 0xEDB8_8320 } else { crc >> 1 };
        }
    }
    !crc
}

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else { return };
    let bytes = if mode == 0 {
        rest.to_vec()
    } else {
        let base = &states()[usize::from(mode) % 3];
        let mut payload = base[20..base.len() - 4].to_vec();
        // Patches of three bytes: offset (two bytes), then the new value; an offset past the
        // end appends, so lengths can grow.
        for p in rest.chunks_exact(3) {
            let at = usize::from(u16::from_le_bytes([p[0], p[1]]));
            if at < payload.len() {
                payload[at] = p[2];
            } else if at % 7 == 0 && !payload.is_empty() {
                payload.truncate(at % payload.len());
            } else {
                payload.push(p[2]);
            }
        }
        frame(&payload)
    };
    let view = StateView::from_bytes(&bytes);
    let typed = Learner::<1, 4>::from_bytes(&bytes);
    match (&typed, &view) {
        (Ok(_), Err(e)) => panic!("the view refuses a state the learner loads: {e:?}"),
        (Err(GfiError::DimensionMismatch { what, .. }), _)
            if *what == "task dimension" || *what == "action dimension" => {}
        // As text: an error may carry a NaN, which equals nothing.
        (Err(e), Err(f)) => assert_eq!(format!("{e:?}"), format!("{f:?}"), "refusals differ"),
        (Err(e), Ok(_)) => panic!("the view loads a state the learner refuses: {e:?}"),
        (Ok(_), Ok(_)) => {}
    }
    if let Ok(v) = &view {
        // Any shape: a small grid (if the shape allows one) evaluates without panic.
        if v.task_dim() <= 3 {
            if let Ok(grid) = v.grid(&vec![3; v.task_dim()]) {
                if let Ok(p) = v.performance(&grid, &Penalty::default()) {
                    assert!(!p.penalty.is_nan(), "view performance {p:?}");
                }
            }
        }
    }
    if let Ok(mut l) = typed {
        if let (Ok(grid), Ok(v)) = (query::grid(&l.config().region, [9]), &view) {
            let typed = query::performance(l.table(), &grid, &Penalty::default());
            let viewed = v.performance(&grid, &Penalty::default());
            match (typed, viewed) {
                (Ok(a), Ok(b)) => assert!(
                    [a.penalty, a.error, a.effort].map(f64::to_bits)
                        == [b.penalty, b.error, b.effort].map(f64::to_bits),
                    "performance {a:?} (learner) vs {b:?} (view)"
                ),
                (a, b) => assert_eq!(format!("{a:?}"), format!("{b:?}"), "performance errors"),
            }
        }
        for _ in 0..5 {
            let _ = l.step(&mut Sum);
        }
        for e in l.table().entries() {
            assert!(e.action.iter().all(|v| v.is_finite()), "non-finite action loaded");
            assert!(e.effort >= 0.0, "negative or NaN effort loaded");
        }
        if let Ok(grid) = query::grid(&l.config().region, [9]) {
            if let Ok(p) = query::performance(l.table(), &grid, &Penalty::default()) {
                assert!(!p.penalty.is_nan() && p.penalty >= 0.0, "performance {p:?}");
            }
        }
        let again = l.to_bytes().expect("a loaded learner encodes");
        assert!(Learner::<1, 4>::from_bytes(&again).is_ok(), "a re-saved state is refused");
    }
});
