//! The `gfi` command-line tool: bad arguments give a message and a non-zero exit; a run
//! interrupted and resumed saves the same bytes as an uninterrupted one; evaluate reads it.

use std::path::PathBuf;
use std::process::Command;

fn gfi() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gfi"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gfi-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn bad_arguments_fail_cleanly() {
    for args in [
        vec!["run", "--task", "3d"],
        vec!["run", "--task", "1d-5k", "--learner", "magic"],
        vec!["run", "--task", "1d-5k", "--trials", "-4"],
        vec!["evaluate"],
        vec!["frobnicate"],
    ] {
        let out = gfi().args(&args).output().unwrap();
        assert!(!out.status.success(), "{args:?} succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("error"), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    }
    let d = tmp("bad");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("junk.gfi"), b"not a learner").unwrap();
    let out = gfi().args(["evaluate", "--state"]).arg(d.join("junk.gfi")).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad magic"));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn resumed_run_saves_the_same_state_as_an_uninterrupted_one() {
    let (a, b) = (tmp("a"), tmp("b"));
    let ok = |c: &mut Command| assert!(c.output().unwrap().status.success());
    ok(gfi().args(["run", "--task", "1d-2.5k", "--trials", "60", "--seed", "9", "--out"]).arg(&a));
    ok(gfi().args(["resume", "--trials", "120", "--state"]).arg(a.join("learner.gfi")));
    ok(gfi().args(["run", "--task", "1d-2.5k", "--trials", "120", "--seed", "9", "--out"]).arg(&b));
    assert_eq!(
        std::fs::read(a.join("learner.gfi")).unwrap(),
        std::fs::read(b.join("learner.gfi")).unwrap()
    );
    let out = gfi().args(["evaluate", "--state"]).arg(b.join("learner.gfi")).output().unwrap();
    assert!(
        String::from_utf8_lossy(&out.stdout).starts_with("iterations 120 entries 120 performance")
    );
    for d in [a, b] {
        std::fs::remove_dir_all(d).unwrap();
    }
}
