//! `gfi-reality`: a stand-in for the real PUMA 760 with its meter stick, for the
//! simulation-and-reality experiments. It speaks gfi's plant protocol (JSON lines on standard
//! input and output, `docs/plant-protocol.md`), so a learner sees it exactly as it would see a
//! robot driver: through the hello and one answer per trial, nothing else.
//!
//! It is the crude model's physics at higher fidelity, differing from it the way the paper
//! suspects the real set-up differed from its simulation (§4.1–4.2): more segments (N = 6
//! instead of 3); every segment free, with the stick bolted to a compliant rubber block (a
//! torsional spring and damper in series with the clamp) instead of the first segment imposed
//! (variant C2k + `Clamp::Block` instead of P); the momentum-consistent (plastic) recapture
//! instead of the paper's reset; another damping (ζ₁ = 0.035 instead of 0.02); a slightly
//! thicker stick (1.25 mm instead of 1.2) and a heavier ball (58.5 g instead of 57.7); and a
//! camera that measures the landing point with Gaussian noise (σ = 3 mm by default: the
//! paper's robot "consistently hits a 2 cm screw", so its camera and its own scatter together
//! stay well under 1 cm), seeded by the master seed and the trial's id — the same trial
//! measured again gives the same number, so a resumed run sees the same world. The parameters are its own; only this file knows them.
//!
//! Its teacher throws (the hello's seeds) are the three smooth forward ramps on both joints
//! that land at 143, 153 and 164 cm on it, found by bisection on the ramp amplitude — the
//! paper's "three sample actions that resulted in throws ranging from 143 cm to 164 cm".
//!
//! `--clamp-stiffness K --clamp-damping C` bolt the stick to another block (N·m/rad, N·m·s/rad;
//! the defaults 30 and 0.004 are the stand-in's own): the same world with another attachment,
//! so that sim-to-real settings are not tuned to one clamp. The teachers are found again on it.
//!
//! usage: `gfi-reality [--seed S] [--noise-mm SIGMA] [--clamp-stiffness K] [--clamp-damping C]`
#![allow(clippy::print_stdout, clippy::print_stderr)]

use std::io::{self, BufRead, Write};
use std::process::ExitCode;

use gfi_core::rng::{standard_normal, stream};
use serde_json::{Value, json};
use thrower_flex::{
    ACTION_DIM, Clamp, CupParams, Dissipation, FlexConfig, FlexThrower, RecaptureRule, StickParams,
    Variant,
};

/// Segments of the stand-in's stick.
const SEGMENTS: usize = 6;

/// Where the teacher throws land (mm): the paper's 143, 153 and 164 cm.
const TEACHER_TARGETS: [f64; 3] = [1430.0, 1530.0, 1640.0];

/// The stand-in's block: stiffness (N·m/rad) and damping (N·m·s/rad).
const BLOCK: (f64, f64) = (30.0, 0.004);

/// The stand-in's model (see the module docs for how and why it differs from the crude one),
/// on a block of `block` = (stiffness, damping).
fn reality_config(block: (f64, f64)) -> FlexConfig {
    let mut stick = StickParams::steel_strip(0.9, 0.030, 0.00125, SEGMENTS);
    stick.variant = Variant::C2k;
    stick.dissipation = Dissipation::FirstModeRatio { zeta: 0.035 };
    // The block: 30 N·m/rad in series with the stick's clamp spring 2k (k = N·EI/L ≈ 6.5
    // N·m/rad here, so 2k ≈ 13), which softens the clamp from 13 to 9.1 N·m/rad. Chosen so that the uncalibrated crude
    // model misses this plant's smooth ramps by about 33 cm on average (measured 33.0 cm on 20
    // ramps at 0.40–0.78 of the limit; 61 cm on random forward commands), the paper's
    // uncalibrated error on its five calibration throws. A softer block (6 N·m/rad) made it
    // 45 cm, no block 25 cm: the free first segment alone differs from the paper's imposed one.
    stick.clamp = Clamp::Block { stiffness: block.0, damping: block.1 };
    FlexConfig {
        stick,
        ball_mass: 0.0585,
        cup: CupParams { recapture: RecaptureRule::Plastic, ..CupParams::default() },
        // The damper ∝ N makes the finer chain's fastest modes decay fast enough to trip
        // DOPRI5's stiffness test; the explicit integration stays accurate, only slower, so
        // it records the warning and goes on.
        stiffness: gfi_ode::StiffnessMode::Warn,
        // Slow throws released late from 3 m up land after the paper's 2 s.
        horizon: 3.0,
        ..FlexConfig::default()
    }
}

/// The ramp of amplitude `f` (fraction of each joint's velocity limit): v_k = f·v_max(k+1)/6.
fn ramp(v_max: [f64; 2], f: f64) -> [f64; ACTION_DIM] {
    std::array::from_fn(|i| f * v_max[i / 6] * ((i % 6) + 1) as f64 / 6.0)
}

/// The ramp amplitude that lands at `target` mm: the family rises with the amplitude up to
/// about 0.75 of the limit, so bisect on [0.1, 0.75] after checking the bracket.
fn teacher(t: &mut FlexThrower<SEGMENTS>, target: f64) -> Result<[f64; ACTION_DIM], String> {
    let v = t.config().velocity_limits;
    // A ramp too gentle to release the ball (or to land within the horizon) lands nowhere:
    // below any target.
    let mut land = |f: f64| -> Result<f64, String> {
        Ok(t.throw(&ramp(v, f)).map_or(f64::NEG_INFINITY, |r| r.landing_mm))
    };
    let (mut lo, mut hi) = (0.1, 0.75);
    let (a, b) = (land(lo)?, land(hi)?);
    if !(a < target && target < b) {
        return Err(format!("no ramp lands at {target} mm (the family spans {a:.0}–{b:.0} mm)"));
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if land(mid)? < target { lo = mid } else { hi = mid }
    }
    Ok(ramp(v, 0.5 * (lo + hi)))
}

fn answer(
    t: &mut FlexThrower<SEGMENTS>,
    msg: &Value,
    seed: u64,
    noise_mm: f64,
) -> Result<Value, String> {
    let id = msg.get("id").and_then(Value::as_u64).ok_or("a trial needs an integer id")?;
    let action = msg.get("action").and_then(Value::as_array).ok_or("a trial needs an action")?;
    let a: Vec<f64> = action.iter().filter_map(Value::as_f64).collect();
    let a: [f64; ACTION_DIM] =
        a.try_into().map_err(|_| format!("an action needs {ACTION_DIM} numbers"))?;
    Ok(match t.throw(&a) {
        Ok(r) => {
            let camera = noise_mm * standard_normal(&mut stream(seed, "camera", id));
            json!({ "id": id, "result": [r.landing_mm + camera], "effort": r.effort })
        }
        Err(e) => json!({ "id": id, "error": e.to_string() }),
    })
}

fn run(seed: u64, noise_mm: f64, block: (f64, f64)) -> Result<(), String> {
    let mut t = FlexThrower::<SEGMENTS>::new(reality_config(block)).map_err(|e| e.to_string())?;
    let seeds: Vec<Vec<f64>> = TEACHER_TARGETS
        .iter()
        .map(|&target| teacher(&mut t, target).map(|a| a.to_vec()))
        .collect::<Result<_, _>>()?;
    let b = t.action_bounds();
    let hello = json!({
        "protocol": 1,
        "task_dim": 1,
        "action_dim": ACTION_DIM,
        "action_lower": b.lower(),
        "action_upper": b.upper(),
        "goal_lower": [TEACHER_TARGETS[0]],
        "goal_upper": [6000.0],
        "seeds": seeds,
        "units": { "result": "mm", "effort": "(rad/s^2)^2", "action": "rad/s" },
        // The limits every flexible plant of the project declares (docs/plant-protocol.md).
        "limits": {
            "joints": ["PUMA joint 3", "PUMA joint 5"],
            "velocity": t.config().velocity_limits,
            "travel_lower": t.limits().q_min,
            "travel_upper": t.limits().q_max,
            "horizon_s": t.config().horizon,
            "step_s": t.config().step_time,
        },
        "name": if block == BLOCK {
            format!("reality stand-in (N = {SEGMENTS}, C2k, rubber block, plastic recapture, camera σ = {noise_mm} mm)")
        } else {
            format!(
                "reality stand-in (N = {SEGMENTS}, C2k, block {} N·m/rad, {} N·m·s/rad, plastic recapture, camera σ = {noise_mm} mm)",
                block.0, block.1
            )
        },
    });
    let stdout = io::stdout();
    let mut out = stdout.lock();
    let write = |out: &mut io::StdoutLock<'_>, v: &Value| -> Result<(), String> {
        writeln!(out, "{v}").and_then(|()| out.flush()).map_err(|e| e.to_string())
    };
    write(&mut out, &hello)?;
    for line in io::stdin().lock().lines() {
        let line = line.map_err(|e| e.to_string())?;
        let msg: Value = match serde_json::from_str(&line) {
            Ok(v) => v,
            Err(e) => {
                eprintln!("gfi-reality: ignoring a line that is not JSON ({e})");
                continue;
            }
        };
        if msg.get("shutdown").and_then(Value::as_bool) == Some(true) {
            return Ok(());
        }
        let reply = answer(&mut t, &msg, seed, noise_mm).unwrap_or_else(|reason| {
            json!({ "id": msg.get("id").and_then(Value::as_u64).unwrap_or(0), "error": reason })
        });
        write(&mut out, &reply)?;
    }
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (mut seed, mut noise, mut block) = (1u64, 3.0f64, BLOCK);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let value = it.next();
        let ok = match (a.as_str(), value) {
            ("--seed", Some(v)) => v.parse().map(|s| seed = s).is_ok(),
            ("--noise-mm", Some(v)) => v
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite() && *x >= 0.0)
                .map(|x| noise = x)
                .is_some(),
            ("--clamp-stiffness", Some(v)) => v
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite() && *x > 0.0)
                .map(|x| block.0 = x)
                .is_some(),
            ("--clamp-damping", Some(v)) => v
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite() && *x >= 0.0)
                .map(|x| block.1 = x)
                .is_some(),
            _ => false,
        };
        if !ok {
            eprintln!(
                "usage: gfi-reality [--seed S] [--noise-mm SIGMA] [--clamp-stiffness K] [--clamp-damping C]"
            );
            return ExitCode::from(2);
        }
    }
    match run(seed, noise, block) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("gfi-reality: {e}");
            ExitCode::FAILURE
        }
    }
}
