//! The stiff test problems, written exactly as the Fortran driver behind
//! `fixtures/radau5_oracle.json` writes them (squares as products, Fortran's evaluation order).

use gfi_ode::JacobianMut;

/// Van der Pol in Hairer's scaling: y1' = y2, y2' = ((1 − y1²) y2 − y1)/ε.
pub fn vdp(eps: f64, y: &[f64], f: &mut [f64]) {
    f[0] = y[1];
    f[1] = ((1.0 - y[0] * y[0]) * y[1] - y[0]) / eps;
}

pub fn vdp_jac(eps: f64, y: &[f64], j: &mut JacobianMut<'_>) {
    j.set(0, 0, 0.0);
    j.set(0, 1, 1.0);
    j.set(1, 0, (-2.0 * y[0] * y[1] - 1.0) / eps);
    j.set(1, 1, (1.0 - y[0] * y[0]) / eps);
}

/// Robertson's chemical kinetics.
pub fn robertson(y: &[f64], f: &mut [f64]) {
    f[0] = -0.04 * y[0] + 1.0e4 * y[1] * y[2];
    f[1] = 0.04 * y[0] - 1.0e4 * y[1] * y[2] - 3.0e7 * (y[1] * y[1]);
    f[2] = 3.0e7 * (y[1] * y[1]);
}

pub fn robertson_jac(y: &[f64], j: &mut JacobianMut<'_>) {
    j.set(0, 0, -0.04);
    j.set(0, 1, 1.0e4 * y[2]);
    j.set(0, 2, 1.0e4 * y[1]);
    j.set(1, 0, 0.04);
    j.set(1, 1, -1.0e4 * y[2] - 6.0e7 * y[1]);
    j.set(1, 2, -1.0e4 * y[1]);
    j.set(2, 0, 0.0);
    j.set(2, 1, 6.0e7 * y[1]);
    j.set(2, 2, 0.0);
}

/// HIRES (Schäfer 1975; Hairer & Wanner's test set), f8 written out as in stiff_oracle.py.
pub fn hires(y: &[f64], f: &mut [f64]) {
    f[0] = -1.71 * y[0] + 0.43 * y[1] + 8.32 * y[2] + 0.0007;
    f[1] = 1.71 * y[0] - 8.75 * y[1];
    f[2] = -10.03 * y[2] + 0.43 * y[3] + 0.035 * y[4];
    f[3] = 8.32 * y[1] + 1.71 * y[2] - 1.12 * y[3];
    f[4] = -1.745 * y[4] + 0.43 * y[5] + 0.43 * y[6];
    f[5] = -280.0 * y[5] * y[7] + 0.69 * y[3] + 1.71 * y[4] - 0.43 * y[5] + 0.69 * y[6];
    f[6] = 280.0 * y[5] * y[7] - 1.81 * y[6];
    f[7] = -280.0 * y[5] * y[7] + 1.81 * y[6];
}

pub const HIRES_Y0: [f64; 8] = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0057];
pub const HIRES_T: f64 = 321.8122;

/// m masses between a driven end q_0 = sin t and a fixed end q_{m+1} = 0, springs k = 1e6 and
/// dampers c = 1e3; state (q_1..q_m, v_1..v_m).
pub fn chain(t: f64, y: &[f64], f: &mut [f64]) {
    let m = y.len() / 2;
    let (q, v) = y.split_at(m);
    let (dq, dv) = f.split_at_mut(m);
    dq.copy_from_slice(v);
    let (q0, v0) = (t.sin(), t.cos());
    for i in 0..m {
        let (ql, vl) = if i == 0 { (q0, v0) } else { (q[i - 1], v[i - 1]) };
        let (qr, vr) = if i + 1 == m { (0.0, 0.0) } else { (q[i + 1], v[i + 1]) };
        dv[i] = 1.0e6 * (ql - 2.0 * q[i] + qr) + 1.0e3 * (vl - 2.0 * v[i] + vr);
    }
}

pub fn chain_jac(m: usize, j: &mut JacobianMut<'_>) {
    for i in 0..m {
        j.set(i, m + i, 1.0);
        j.set(m + i, i, -2.0e6);
        j.set(m + i, m + i, -2.0e3);
        if i > 0 {
            j.set(m + i, i - 1, 1.0e6);
            j.set(m + i, m + i - 1, 1.0e3);
        }
        if i + 1 < m {
            j.set(m + i, i + 1, 1.0e6);
            j.set(m + i, m + i + 1, 1.0e3);
        }
    }
}
