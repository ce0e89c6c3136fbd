//! Criterion benches of large-N throws, with the peers in the same run:
//!
//! - one whip throw (the forward–back–forward command of `throw.rs`) and one ramp at 0.6 of
//!   the limits, variant C2k, by the explicit Dormand–Prince at N = 3 (variant P, the paper's
//!   model), 6 and 12 (its stiffness test off: at N = 12 it would stop) and by Radau IIA at
//!   N = 6, 12, 16, 32, 64 at the converged preset's tolerance, with the chain's analytic
//!   Jacobian (the default) and, beside it in the same run, with Hairer's finite differences
//!   (rows `Radau5fd_…`);
//! - the same whip thrown by the project's MuJoCo reality (`realities/mujoco/`, 16 segments)
//!   through the plant protocol, when `GFI_MUJOCO_PYTHON` names a Python with its requirements
//!   (for example `/tmp/mjvenv/bin/python`); skipped with a note otherwise.
//!
//! Run with `cargo bench -p thrower-flex --bench stiff`. The work counters of each throw
//! (right-hand sides, steps, Jacobians, factorisations) go to stderr.
#![allow(clippy::print_stderr)]

use std::hint::black_box;
use std::io::{BufRead, BufReader, Write};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use gfi_ode::StiffnessMode;
use thrower_flex::{ACTION_DIM, AnyFlexThrower, FlexConfig, Integrator, JacobianKind, Variant};

fn limits() -> [f64; 2] {
    FlexConfig::default().velocity_limits
}

fn whip() -> [f64; ACTION_DIM] {
    let v = limits();
    let shape = [0.9, 0.9, -0.6, -0.6, 1.0, 1.0];
    std::array::from_fn(|i| shape[i % 6] * v[i / 6])
}

fn ramp() -> [f64; ACTION_DIM] {
    let v = limits();
    std::array::from_fn(|i| 0.6 * v[i / 6] * ((i % 6) + 1) as f64 / 6.0)
}

fn model(n: usize, variant: Variant, integrator: Integrator, jac: JacobianKind) -> AnyFlexThrower {
    let mut c = FlexConfig::converged();
    c.jacobian = jac;
    c.stick.segments = n;
    c.stick.variant = variant;
    c.integrator = integrator;
    if integrator == Integrator::Dopri5 {
        c.tolerance = 1e-6;
        c.stiffness = StiffnessMode::Off;
        c.max_steps = 10_000_000;
    }
    AnyFlexThrower::new(c).expect("a valid model")
}

fn bench_models(c: &mut Criterion) {
    let (an, fd) = (JacobianKind::Analytic, JacobianKind::FiniteDifference);
    let mut cases = vec![
        (3, Variant::P, Integrator::Dopri5, an),
        (6, Variant::C2k, Integrator::Dopri5, an),
        (12, Variant::C2k, Integrator::Dopri5, an),
    ];
    for n in [6, 12, 16, 32, 64] {
        cases.push((n, Variant::C2k, Integrator::Radau5, an));
        cases.push((n, Variant::C2k, Integrator::Radau5, fd));
    }
    for (label, a) in [("whip", whip()), ("ramp", ramp())] {
        let mut g = c.benchmark_group(format!("stiff_{label}"));
        for &(n, variant, integrator, jac) in &cases {
            let name = match (integrator, jac) {
                (Integrator::Radau5, JacobianKind::FiniteDifference) => "Radau5fd".to_string(),
                _ => format!("{integrator:?}"),
            };
            let mut t = model(n, variant, integrator, jac);
            let r = t.throw(&a).expect("the bench commands land");
            eprintln!(
                "{label} N = {n} {variant:?} {name}: {:.4} mm, {} rhs, {} steps, {} Jacobians, {} LU",
                r.landing_mm,
                r.stats.rhs_evals,
                r.stats.accepted + r.stats.rejected,
                r.stats.jacobians,
                r.stats.factorisations
            );
            if n >= 32 {
                g.sample_size(10);
            }
            g.bench_function(format!("{name}_n{n}_{variant:?}"), |b| {
                b.iter(|| t.throw(black_box(&a)).unwrap())
            });
        }
        g.finish();
    }
}

/// The MuJoCo reality behind the protocol, one process for the whole bench.
struct Mujoco {
    child: Child,
    input: ChildStdin,
    output: BufReader<ChildStdout>,
    id: u64,
}

impl Mujoco {
    fn start() -> Option<Self> {
        let python = std::env::var("GFI_MUJOCO_PYTHON").ok()?;
        let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../realities/mujoco");
        let mut child = Command::new(python)
            .arg(format!("{root}/gfi_mujoco_reality.py"))
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .ok()?;
        let input = child.stdin.take()?;
        let mut output = BufReader::new(child.stdout.take()?);
        let mut hello = String::new();
        output.read_line(&mut hello).ok()?;
        Some(Self { child, input, output, id: 0 })
    }

    fn throw(&mut self, a: &[f64; ACTION_DIM]) -> String {
        self.id += 1;
        let msg = serde_json::json!({ "id": self.id, "action": a.to_vec() });
        writeln!(self.input, "{msg}").and_then(|()| self.input.flush()).expect("write");
        let mut line = String::new();
        self.output.read_line(&mut line).expect("read");
        line
    }
}

impl Drop for Mujoco {
    fn drop(&mut self) {
        let _ = writeln!(self.input, r#"{{"shutdown": true}}"#);
        let _ = self.child.wait();
    }
}

fn bench_mujoco(c: &mut Criterion) {
    let Some(mut mj) = Mujoco::start() else {
        eprintln!(
            "MuJoCo peer skipped: set GFI_MUJOCO_PYTHON to a Python with realities/mujoco/requirements.txt"
        );
        return;
    };
    let a = whip();
    eprintln!("MuJoCo whip: {}", mj.throw(&a).trim());
    let mut g = c.benchmark_group("stiff_whip");
    g.sample_size(10);
    g.bench_function("mujoco_n16_protocol", |b| b.iter(|| mj.throw(black_box(&a))));
    g.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
}

criterion_group! { name = benches; config = config(); targets = bench_models, bench_mujoco }
criterion_main!(benches);
