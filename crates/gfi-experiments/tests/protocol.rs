//! The plant protocol against real processes (python3 is on every machine of this project):
//! the documented Python example learns; every fault of the outside world is a typed error
//! that stores nothing and loses nothing; a run killed at any point resumes to the same final
//! table as an uninterrupted run; the learners run against a protocol plant unchanged.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use gfi_core::{GfiConfig, Learner, LearnerConfig, Method, Plant};
use gfi_experiments::ExperimentError;
use gfi_experiments::protocol::{ProtocolPlant, RawPlant, drive, seed};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn toy() -> String {
    root().join("examples/plant-protocol/toy_plant.py").to_string_lossy().into_owned()
}

fn fault_args(fault: &str, k: u64) -> Vec<String> {
    vec![
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/plants/fault_plant.py")
            .to_string_lossy()
            .into_owned(),
        toy(),
        fault.to_owned(),
        k.to_string(),
    ]
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gfi-protocol-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn gfi() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gfi"))
}

const TIMEOUT: Duration = Duration::from_secs(2);

fn learner(plant: &ProtocolPlant<1, 4>) -> Learner<1, 4> {
    let cfg =
        LearnerConfig::new(Method::Gfi(GfiConfig::default()), plant.goal_region().unwrap(), 5);
    Learner::new(cfg, plant.bounds()).unwrap()
}

/// The uninterrupted reference: 40 trials on the toy plant.
fn reference(dir: &Path) -> Vec<u8> {
    let state = dir.join("reference.gfi");
    let mut plant = ProtocolPlant::<1, 4>::spawn("python3", &[toy()], TIMEOUT).unwrap();
    let mut l = learner(&plant);
    seed(&mut l, &mut plant, 0, &state).unwrap();
    drive(&mut l, &mut plant, 40, &state).unwrap();
    std::fs::read(&state).unwrap()
}

#[test]
fn the_documented_example_plant_learns_through_the_cli() {
    let d = tmp("cli");
    let run = |learner: &str, out: &str| {
        let o = gfi()
            .args(["plant", "--command", "python3", "--arg"])
            .arg(toy())
            .args(["--trials", "150", "--learner", learner, "--out"])
            .arg(d.join(out))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = String::from_utf8_lossy(&o.stdout).into_owned();
        let perf: f64 =
            text.split("performance ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
        (text, perf)
    };
    let (text, guided) = run("gfi", "gfi");
    assert!(text.starts_with("toy thrower: iterations 150"), "{text}");
    let (_, random) = run("rfi", "rfi");
    // Guided fill-in beats random fill-in on the toy too (measured: 1.37 against 2.61).
    assert!(guided < 0.7 * random, "GFI {guided} vs RFI {random}");
    // Running it again resumes (and with more trials, continues).
    let o = gfi()
        .args(["plant", "--command", "python3", "--arg"])
        .arg(toy())
        .args(["--trials", "160", "--out"])
        .arg(d.join("gfi"))
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("resumed"));
    assert!(String::from_utf8_lossy(&o.stdout).contains("iterations 160"));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn every_fault_is_a_typed_error_and_the_run_resumes_to_the_same_table() {
    let d = tmp("faults");
    let want = reference(&d);
    type Expect = fn(&ExperimentError) -> bool;
    let cases: [(&str, Expect); 7] = [
        ("crash", |e| matches!(e, ExperimentError::PlantExited { .. })),
        ("hang", |e| matches!(e, ExperimentError::PlantTimeout { id: Some(_), .. })),
        ("garbage", |e| matches!(e, ExperimentError::PlantGarbage { .. })),
        ("wrong-id", |e| matches!(e, ExperimentError::PlantWrongId { .. })),
        ("nan", |e| matches!(e, ExperimentError::PlantGarbage { .. })),
        ("null", |e| matches!(e, ExperimentError::PlantGarbage { .. })),
        ("long-line", |e| matches!(e, ExperimentError::PlantGarbage { .. })),
    ];
    for (fault, is) in cases {
        let state = d.join(format!("{fault}.gfi"));
        // The fault strikes at trial 25 (after the 3 seeds and 21 guided trials).
        let mut plant =
            ProtocolPlant::<1, 4>::spawn("python3", &fault_args(fault, 25), TIMEOUT).unwrap();
        let mut l = learner(&plant);
        seed(&mut l, &mut plant, 0, &state).unwrap();
        let e = drive(&mut l, &mut plant, 40, &state).unwrap_err();
        assert!(is(&e), "{fault}: {e:?}");
        drop(plant);
        // Nothing was stored for the faulty trial, and the saved state holds it pending.
        let saved = Learner::<1, 4>::from_bytes(&std::fs::read(&state).unwrap()).unwrap();
        assert_eq!(saved.iteration(), 24, "{fault}");
        assert_eq!(saved.pending().map(|p| p.id), Some(25), "{fault}");
        // A working plant takes over: the same final table as the uninterrupted run.
        let mut good = ProtocolPlant::<1, 4>::spawn("python3", &[toy()], TIMEOUT).unwrap();
        let mut resumed = saved;
        seed(&mut resumed, &mut good, 0, &state).unwrap();
        drive(&mut resumed, &mut good, 40, &state).unwrap();
        assert_eq!(std::fs::read(&state).unwrap(), want, "{fault}: resumed run diverged");
    }
    // The plant's own failure is a valid answer: stored as a failed entry, the run goes on.
    let state = d.join("error.gfi");
    let mut plant =
        ProtocolPlant::<1, 4>::spawn("python3", &fault_args("error", 25), TIMEOUT).unwrap();
    let mut l = learner(&plant);
    seed(&mut l, &mut plant, 0, &state).unwrap();
    drive(&mut l, &mut plant, 40, &state).unwrap();
    let e = &l.table().entries()[24];
    assert!(e.result.is_none() && e.effort == f64::INFINITY);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bad_hellos_are_refused() {
    for (fault, want) in [
        ("bad-hello", "protocol version 99"),
        ("no-hello", "exited"),
        ("silent-hello", "did not answer"),
    ] {
        let e = RawPlant::spawn("python3", &fault_args(fault, 1), Duration::from_millis(800))
            .unwrap_err();
        assert!(e.to_string().contains(want), "{fault}: {e}");
    }
    // A hello of another shape than the learner's.
    let raw = RawPlant::spawn("python3", &[toy()], TIMEOUT).unwrap();
    let e = ProtocolPlant::<2, 4>::from_raw(raw).unwrap_err();
    assert!(e.to_string().contains("a 1-d task with 4-d actions"), "{e}");
    let e = RawPlant::spawn("/no/such/plant", &[], TIMEOUT).unwrap_err();
    assert!(matches!(e, ExperimentError::PlantStart { .. }));
}

#[test]
fn the_learners_run_against_a_protocol_plant_unchanged() {
    let mut plant = ProtocolPlant::<1, 4>::spawn("python3", &[toy()], TIMEOUT).unwrap();
    let mut l = learner(&plant);
    let seeds = plant.seeds();
    l.seed(&mut plant, &seeds).unwrap();
    l.run(&mut plant, 30).unwrap();
    assert_eq!(l.iteration(), 33);
    assert!(l.table().entries().iter().all(|e| e.result.is_some()));
    // A crash through the plain `Plant` interface becomes stored failures naming it.
    let mut bad =
        ProtocolPlant::<1, 4>::spawn("python3", &fault_args("crash", 2), TIMEOUT).unwrap();
    let mut l = learner(&bad);
    let seeds = bad.seeds();
    l.seed(&mut bad, &seeds).unwrap();
    let last = &l.table().entries()[1];
    assert!(last.result.is_none());
}

#[test]
fn a_run_killed_at_any_point_resumes_to_the_same_final_table() {
    let d = tmp("kill");
    let run = |out: &Path| {
        gfi()
            .args(["plant", "--command", "python3", "--arg"])
            .arg(toy())
            .args(["--trials", "60", "--seed", "3", "--out"])
            .arg(out)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap()
    };
    let whole = d.join("whole");
    assert!(run(&whole).wait().unwrap().success());
    let want = std::fs::read(whole.join("learner.gfi")).unwrap();
    let killed = d.join("killed");
    // Kill it again and again at different moments until a run finishes by itself.
    let mut kills = 0;
    for delay_ms in [40u64, 90, 140, 60, 200, 110, 30, 170].iter().cycle().take(40) {
        let mut child = run(&killed);
        std::thread::sleep(Duration::from_millis(*delay_ms));
        match child.try_wait().unwrap() {
            Some(status) => {
                assert!(status.success());
                break;
            }
            None => {
                child.kill().unwrap(); // SIGKILL: no clean-up of any kind
                child.wait().unwrap();
                kills += 1;
            }
        }
    }
    // Finish if the last attempt was killed.
    assert!(run(&killed).wait().unwrap().success());
    assert!(kills >= 2, "the run was killed only {kills} times; lengthen it");
    assert_eq!(std::fs::read(killed.join("learner.gfi")).unwrap(), want);
    std::fs::remove_dir_all(&d).unwrap();
}
