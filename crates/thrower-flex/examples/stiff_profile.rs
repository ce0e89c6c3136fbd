//! Repeats one whip throw of the stiff bench (variant C2k, Radau5 at the converged preset's
//! tolerance) for profiling: `cargo run --release -p thrower-flex --example stiff_profile --
//! N SECONDS`, e.g. under `perf record`. Prints the work counters and the mean time a throw.
#![allow(clippy::print_stdout)]

use std::time::Instant;

use thrower_flex::{ACTION_DIM, AnyFlexThrower, FlexConfig, Variant};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().map_or(Ok(16), |s| s.parse())?;
    let seconds: f64 = args.next().map_or(Ok(3.0), |s| s.parse())?;
    let mut c = FlexConfig::converged();
    c.stick.segments = n;
    c.stick.variant = Variant::C2k;
    let v = c.velocity_limits;
    let shape = [0.9, 0.9, -0.6, -0.6, 1.0, 1.0];
    let whip: [f64; ACTION_DIM] = std::array::from_fn(|i| shape[i % 6] * v[i / 6]);
    let mut t = AnyFlexThrower::new(c)?;
    let r = t.throw(&whip)?;
    println!(
        "N = {n}: {:.6} mm, {} rhs, {} steps, {} Jacobians, {} LU",
        r.landing_mm,
        r.stats.rhs_evals,
        r.stats.accepted + r.stats.rejected,
        r.stats.jacobians,
        r.stats.factorisations
    );
    let start = Instant::now();
    let mut count = 0u32;
    while start.elapsed().as_secs_f64() < seconds {
        std::hint::black_box(t.throw(std::hint::black_box(&whip))?);
        count += 1;
    }
    println!(
        "{count} throws, {:.3} ms a throw",
        1e3 * start.elapsed().as_secs_f64() / f64::from(count)
    );
    Ok(())
}
