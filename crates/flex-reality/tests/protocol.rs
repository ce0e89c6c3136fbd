//! `gfi-reality` speaks the plant protocol: a valid hello whose teacher seeds land where they
//! are meant to; answers that repeat for the same trial id and differ across seeds by the
//! camera noise, whose spread is the one asked for; a shutdown ends it.

use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Stdio};

use serde_json::{Value, json};

struct Session {
    child: std::process::Child,
    input: std::process::ChildStdin,
    output: BufReader<std::process::ChildStdout>,
}

impl Session {
    fn start(args: &[&str]) -> (Self, Value) {
        let mut child = Command::new(env!("CARGO_BIN_EXE_gfi-reality"))
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        let input = child.stdin.take().unwrap();
        let mut output = BufReader::new(child.stdout.take().unwrap());
        let mut line = String::new();
        output.read_line(&mut line).unwrap();
        (Self { child, input, output }, serde_json::from_str(&line).unwrap())
    }

    fn trial(&mut self, id: u64, action: &[f64]) -> Value {
        writeln!(self.input, "{}", json!({ "id": id, "action": action })).unwrap();
        self.input.flush().unwrap();
        let mut line = String::new();
        self.output.read_line(&mut line).unwrap();
        serde_json::from_str(&line).unwrap()
    }

    fn finish(mut self) {
        writeln!(self.input, "{}", json!({ "shutdown": true })).unwrap();
        self.input.flush().unwrap();
        assert!(self.child.wait().unwrap().success());
    }
}

fn landing(v: &Value) -> f64 {
    v["result"][0].as_f64().unwrap()
}

#[test]
fn a_valid_hello_with_teachers_that_land_where_meant() {
    let (mut s, hello) = Session::start(&["--noise-mm", "0"]);
    assert_eq!(hello["protocol"], 1);
    assert_eq!((hello["task_dim"].as_u64(), hello["action_dim"].as_u64()), (Some(1), Some(12)));
    let seeds = hello["seeds"].as_array().unwrap();
    assert_eq!(seeds.len(), 3);
    let (lo, hi) =
        (hello["action_lower"].as_array().unwrap(), hello["action_upper"].as_array().unwrap());
    for (k, (seed, want)) in seeds.iter().zip([1430.0, 1530.0, 1640.0]).enumerate() {
        let a: Vec<f64> = seed.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        for i in 0..12 {
            assert!(a[i] >= lo[i].as_f64().unwrap() && a[i] <= hi[i].as_f64().unwrap());
        }
        // Smooth forward ramps on both joints: setpoints rising step by step.
        for j in 0..2 {
            assert!(a[j * 6..j * 6 + 6].windows(2).all(|w| w[1] > w[0] && w[0] > 0.0));
        }
        let got = landing(&s.trial(k as u64 + 1, &a));
        assert!((got - want).abs() < 0.5, "teacher {k}: {got} mm, meant {want}");
    }
    s.finish();
}

#[test]
fn the_camera_noise_is_seeded_by_the_trial_id_and_has_the_spread_asked_for() {
    let (mut quiet, hello) = Session::start(&["--noise-mm", "0"]);
    let a: Vec<f64> =
        hello["seeds"][2].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let truth = landing(&quiet.trial(1, &a));
    quiet.finish();
    let (mut noisy, _) = Session::start(&["--seed", "4", "--noise-mm", "10"]);
    let (mut other, _) = Session::start(&["--seed", "5", "--noise-mm", "10"]);
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for id in 1..=120 {
        x.push(landing(&noisy.trial(id, &a)) - truth);
        y.push(landing(&other.trial(id, &a)) - truth);
    }
    // The same id again: the same measurement (a resumed run sees the same world).
    assert_eq!((landing(&noisy.trial(7, &a)) - truth).to_bits(), x[6].to_bits());
    assert_ne!(x, y, "another seed, another camera");
    let sd = (x.iter().map(|e| e * e).sum::<f64>() / x.len() as f64).sqrt();
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    // 120 draws of N(0, 10²): the sample spread within about 3 standard errors.
    assert!((sd - 10.0).abs() < 2.0, "spread {sd} mm");
    assert!(mean.abs() < 3.0, "bias {mean} mm");
    noisy.finish();
    other.finish();
}

#[test]
fn a_command_outside_the_limits_is_the_plants_own_failure() {
    let (mut s, hello) = Session::start(&[]);
    let hi: Vec<f64> =
        hello["action_upper"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let over: Vec<f64> = hi.iter().map(|v| v * 1.5).collect();
    let r = s.trial(1, &over);
    assert_eq!(r["id"], 1);
    assert!(r["error"].as_str().is_some(), "{r}");
    let r = s.trial(2, &[0.0; 3]);
    assert!(r["error"].as_str().unwrap().contains("12 numbers"), "{r}");
    s.finish();
}

#[test]
fn another_block_is_another_world_with_its_own_teachers() {
    // The same command lands elsewhere on a softer, more damped block, and the teachers are
    // found again on it: they land at the paper's 143, 153 and 164 cm there too.
    let (mut own, own_hello) = Session::start(&["--noise-mm", "0"]);
    let (mut soft, soft_hello) =
        Session::start(&["--noise-mm", "0", "--clamp-stiffness", "12", "--clamp-damping", "0.012"]);
    assert!(soft_hello["name"].as_str().unwrap().contains("block 12 N·m/rad, 0.012 N·m·s/rad"));
    assert_ne!(own_hello["seeds"], soft_hello["seeds"]);
    let seed = |h: &Value, k: usize| -> Vec<f64> {
        h["seeds"][k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
    };
    for (k, want) in [1430.0, 1530.0, 1640.0].into_iter().enumerate() {
        let got = landing(&soft.trial(k as u64 + 1, &seed(&soft_hello, k)));
        assert!((got - want).abs() < 1.0, "teacher {k} lands at {got} mm on the soft block");
    }
    let a = seed(&own_hello, 2);
    let (on_own, on_soft) = (landing(&own.trial(9, &a)), landing(&soft.trial(9, &a)));
    assert!((on_own - 1640.0).abs() < 1.0);
    assert!((on_own - on_soft).abs() > 5.0, "{on_own} vs {on_soft}: the block changes nothing");
    own.finish();
    soft.finish();
}

#[test]
fn a_block_that_cannot_be_is_refused() {
    for bad in [["--clamp-stiffness", "0"], ["--clamp-stiffness", "nan"], ["--clamp-damping", "-1"]]
    {
        let out = Command::new(env!("CARGO_BIN_EXE_gfi-reality")).args(bad).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{bad:?}");
    }
}
