//! Checkpoint files: atomic replacement, round trip, and typed errors for truncated, corrupted
//! and missing files.

use gfi_core::{
    ActionBounds, GfiError, Learner, LearnerConfig, Method, Outcome, Plant, PlantFailure, Region,
    RfiConfig,
};
use gfi_experiments::ExperimentError;
use gfi_experiments::persist::{load_learner, save_learner, write_atomic};
use std::path::PathBuf;

struct Sum;
impl Plant<1, 3> for Sum {
    fn bounds(&self) -> ActionBounds {
        ActionBounds::uniform(3, -1.0, 1.0).unwrap()
    }
    fn execute(&mut self, a: &[f64; 3]) -> Result<Outcome<1>, PlantFailure> {
        Ok(Outcome { result: [a.iter().sum()], effort: a.iter().map(|v| v * v).sum() })
    }
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gfi-persist-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn learner(iters: u64) -> Learner<1, 3> {
    let cfg = LearnerConfig::new(
        Method::Rfi(RfiConfig { sampling: Sum.bounds() }),
        Region::new(vec![-1.0], vec![1.0]),
        3,
    );
    let mut l = Learner::new(cfg, Sum.bounds()).unwrap();
    l.run(&mut Sum, iters).unwrap();
    l
}

#[test]
fn save_load_round_trip_and_atomic_replacement() {
    let d = dir("roundtrip");
    let path = d.join("learner.gfi");
    let a = learner(50);
    save_learner(&a, &path).unwrap();
    let b: Learner<1, 3> = load_learner(&path).unwrap();
    assert_eq!(a.to_bytes().unwrap(), b.to_bytes().unwrap());
    // Replace with a longer run; no temporary file is left behind.
    let c = learner(80);
    save_learner(&c, &path).unwrap();
    let names: Vec<_> = std::fs::read_dir(&d).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names.len(), 1, "{names:?}");
    let back: Learner<1, 3> = load_learner(&path).unwrap();
    assert_eq!(back.iteration(), 80);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn damaged_files_load_nothing() {
    let d = dir("damaged");
    let path = d.join("learner.gfi");
    save_learner(&learner(40), &path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    write_atomic(&path, &bytes[..bytes.len() - 10]).unwrap();
    assert!(matches!(
        load_learner::<1, 3>(&path),
        Err(ExperimentError::Gfi(GfiError::Truncated { .. }))
    ));
    let mut flipped = bytes.clone();
    flipped[bytes.len() / 2] ^= 1;
    write_atomic(&path, &flipped).unwrap();
    assert!(matches!(
        load_learner::<1, 3>(&path),
        Err(ExperimentError::Gfi(GfiError::ChecksumMismatch { .. }))
    ));
    assert!(matches!(
        load_learner::<1, 3>(&d.join("missing.gfi")),
        Err(ExperimentError::Io { op: "read", .. })
    ));
    // Writing into a directory that does not exist is an I/O error, not a panic.
    assert!(matches!(
        write_atomic(&d.join("no/such/dir/file"), b"x"),
        Err(ExperimentError::Io { op: "create", .. })
    ));
    std::fs::remove_dir_all(&d).unwrap();
}
