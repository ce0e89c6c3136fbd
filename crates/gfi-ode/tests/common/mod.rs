//! Test problems written exactly as the oracle script writes them (squares as products, r³ as
//! r²·√r²), and the fixture loader.
#![allow(dead_code, unreachable_pub, clippy::excessive_precision)]

pub mod stiff;

use std::path::PathBuf;

pub const AMU: f64 = 0.012277471;
pub const AMUP: f64 = 1.0 - AMU;
pub const ARENSTORF_Y0: [f64; 4] = [0.994, 0.0, 0.0, -2.00158510637908252240537862224];
pub const ARENSTORF_T: f64 = 17.0652165601579625588917206249;

/// Hairer's FAREN (dr_dop5.f).
pub fn arenstorf(_t: f64, y: &[f64], dy: &mut [f64]) {
    let a = y[0] + AMU;
    let b = y[0] - AMUP;
    let mut r1 = a * a + y[1] * y[1];
    r1 = r1 * r1.sqrt();
    let mut r2 = b * b + y[1] * y[1];
    r2 = r2 * r2.sqrt();
    dy[0] = y[2];
    dy[1] = y[3];
    dy[2] = y[0] + 2.0 * y[3] - AMUP * (y[0] + AMU) / r1 - AMU * (y[0] - AMUP) / r2;
    dy[3] = y[1] - 2.0 * y[2] - AMUP * y[1] / r1 - AMU * y[1] / r2;
}

pub fn vdp(mu: f64) -> impl Fn(f64, &[f64], &mut [f64]) {
    move |_t, y, dy| {
        dy[0] = y[1];
        dy[1] = mu * (1.0 - y[0] * y[0]) * y[1] - y[0];
    }
}

pub fn sho(_t: f64, y: &[f64], dy: &mut [f64]) {
    dy[0] = y[1];
    dy[1] = -y[0];
}

pub fn fixture(name: &str) -> serde_json::Value {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures").join(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).expect("valid JSON")
}

/// Parses Python's `float.hex()` form, e.g. `-0x1.408cbe19a403ap-6`.
pub fn from_hex(s: &str) -> f64 {
    let (neg, s) = match s.strip_prefix('-') {
        Some(r) => (true, r),
        None => (false, s),
    };
    let s = s.strip_prefix("0x").expect("0x prefix");
    let (mant, exp) = s.split_once('p').expect("exponent");
    let (int, frac) = mant.split_once('.').unwrap_or((mant, ""));
    let mut bits: u64 = u64::from_str_radix(int, 16).unwrap();
    for c in frac.chars() {
        bits = bits * 16 + c.to_digit(16).unwrap() as u64;
    }
    let e: i32 = exp.parse().unwrap();
    let v = bits as f64 * 2f64.powi(e - 4 * frac.len() as i32);
    if neg { -v } else { v }
}
