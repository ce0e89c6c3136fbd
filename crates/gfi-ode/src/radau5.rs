//! The 3-stage Radau IIA method of order 5, a transcription of E. Hairer's `radau5.f`
//! (version of July 9, 1996, latest small correction January 18, 2002) with the linear algebra
//! of his `decsol.f` (DEC, SOL, DECC, SOLC) and `dc_decsol.f` (DECOMR, DECOMC, SLVRAD, ESTRAD)
//! for the case of an explicit ODE y' = f(t, y) with a full Jacobian (Hairer's IJOB = 1).
//! Hairer & Wanner, *Solving ODEs II*, §IV.8.
//!
//! What is kept from Hairer's code, operation by operation: the transformed simplified Newton
//! iteration (one real and one complex linear system per iteration, both factorised once per
//! step-size or Jacobian change), the starting values from the last collocation polynomial,
//! the convergence control (θ, FNEWT, NIT, the step reduction when the predicted contraction
//! is too slow), the error estimate filtered through (I/(hγ0) − J)^-1 with the second filtering
//! on the first and rejected steps, Gustafsson's predictive controller, the Jacobian reuse rule
//! (THET) and the no-change band (QUOT1, QUOT2), the finite-difference Jacobian, the tolerance
//! transformation rtol ← 0.1·rtol^(2/3), the counters and the dense output CONTR5. With a
//! right-hand side written the same way the step sequence, the counters and the final state are
//! those of Hairer's code compiled with gfortran on x86-64 (`fixtures/radau5_oracle.json`).

// Step ends are compared exactly on purpose (the last step lands exactly on t_end). The
// arithmetic is written statement by statement as in Hairer's Fortran (`a = a + b`, swaps by a
// temporary), so that it can be checked against it line by line; `a += b` would round the same.
#![allow(clippy::float_cmp, clippy::assign_op_pattern, clippy::manual_swap)]

use std::ops::{Index, IndexMut};

use crate::dopri5::Tolerance;
use crate::error::OdeError;
use crate::observe::{Control, Dense, Observer, Step};
use crate::state::{Buffer, MatrixState, first_non_finite};

// Constants of RADCOR. The ones Hairer computes from cube roots are given as the bits gfortran
// 12.2 produces for his expressions (it folds `81.D0**(1.D0/3.D0)` correctly rounded); a test
// recomputes them from the formulas.
/// √6.
const SQ6: f64 = f64::from_bits(0x4003988E1409212E);
/// First Radau node (4 − √6)/10.
const C1: f64 = f64::from_bits(0x3FC3D8B64657CAEA);
/// Second Radau node (4 + √6)/10.
const C2: f64 = f64::from_bits(0x3FE4A36C0803A6DF);
const C1M1: f64 = f64::from_bits(0xBFEB09D26E6A0D46);
const C2M1: f64 = f64::from_bits(0xBFD6B927EFF8B242);
const C1MC2: f64 = f64::from_bits(0xBFDF5A7CECDB6849);
const DD1: f64 = f64::from_bits(0xC02418FD8BAFFE05);
const DD2: f64 = f64::from_bits(0x3FF61D41B2D54580);
const DD3: f64 = f64::from_bits(0xBFD5555555555555);
/// The real eigenvalue of A^-1 (Hairer's U1 after `U1 = 1/U1`).
const U1: f64 = f64::from_bits(0x400D1A48D83E731E);
/// Real part of the complex eigenvalue pair of A^-1 (Hairer's ALPH after scaling).
const ALPH: f64 = f64::from_bits(0x400572DB93E0C672);
/// Imaginary part of the complex eigenvalue pair of A^-1 (Hairer's BETA after scaling).
const BETA: f64 = f64::from_bits(0x40086747F2C3FCB5);
// The transformation T and its inverse, Hairer's literals (20 digits, correctly rounded).
#[allow(clippy::excessive_precision)]
mod tmat {
    pub(super) const T11: f64 = 9.1232394870892942792e-02;
    pub(super) const T12: f64 = -0.14125529502095420843;
    pub(super) const T13: f64 = -3.0029194105147424492e-02;
    pub(super) const T21: f64 = 0.24171793270710701896;
    pub(super) const T22: f64 = 0.20412935229379993199;
    pub(super) const T23: f64 = 0.38294211275726193779;
    pub(super) const T31: f64 = 0.96604818261509293619;
    pub(super) const TI11: f64 = 4.3255798900631553510;
    pub(super) const TI12: f64 = 0.33919925181580986954;
    pub(super) const TI13: f64 = 0.54177053993587487119;
    pub(super) const TI21: f64 = -4.1787185915519047273;
    pub(super) const TI22: f64 = -0.32768282076106238708;
    pub(super) const TI23: f64 = 0.47662355450055045196;
    pub(super) const TI31: f64 = -0.50287263494578687595;
    pub(super) const TI32: f64 = 2.5719269498556054292;
    pub(super) const TI33: f64 = -0.59603920482822492497;
}
use tmat::*;

/// Consecutive attempts with a non-finite Newton increment or error estimate (each halves the
/// step) before [`OdeError::NonFiniteErrorNorm`]. Our guard; Hairer's code has none.
const MAX_NON_FINITE_ATTEMPTS: u32 = 10;
/// Failed LU factorisations in one solve before [`OdeError::SingularIterationMatrix`]
/// (Hairer's NSING ≥ 5).
const MAX_SINGULAR: u32 = 5;

/// The constants of the method, for tests and documentation: the nodes c1, c2 (c3 = 1), the
/// eigenvalues γ = 1/U1 (real) and α ± iβ (complex pair) of the Radau IIA matrix's inverse as
/// Hairer scales them (U1, ALPH, BETA), and the error-estimate weights DD1, DD2, DD3.
pub const RADAU5_CONSTANTS: [(&str, f64); 10] = [
    ("sqrt6", SQ6),
    ("c1", C1),
    ("c2", C2),
    ("u1", U1),
    ("alph", ALPH),
    ("beta", BETA),
    ("dd1", DD1),
    ("dd2", DD2),
    ("dd3", DD3),
    ("c1mc2", C1MC2),
];

/// Options of [`Radau5`]. The defaults are Hairer's (`radau5.f`, its WORK and IWORK inputs).
#[derive(Debug, Clone, PartialEq)]
pub struct Radau5Options {
    /// Relative tolerance as the user means it (default 1e-6); like Hairer, the code works with
    /// 0.1·rtol^(2/3) internally. Must exceed 10·`uround`.
    pub rtol: Tolerance,
    /// Absolute tolerance (default 1e-6); internally scaled by the same factor as `rtol`. Must
    /// be > 0 (Hairer's rule).
    pub atol: Tolerance,
    /// First step; `None` (or |h0| ≤ 10·uround) means Hairer's 1e-6. Radau5 has no HINIT.
    pub h0: Option<f64>,
    /// Largest step; `None` means |t_end − t0| (Hairer's WORK(7)).
    pub max_step: Option<f64>,
    /// Largest number of step attempts (Hairer's NMAX, IWORK(2), default 100 000).
    pub max_steps: u64,
    /// Largest number of Newton iterations per attempt (Hairer's NIT, IWORK(3), default 7).
    pub max_newton: u32,
    /// Start every Newton iteration from zero instead of the extrapolated collocation
    /// polynomial (Hairer's STARTN, IWORK(4) ≠ 0; default `false`).
    pub zero_start: bool,
    /// Gustafsson's predictive step-size controller (Hairer's IWORK(8) = 1, default `true`);
    /// `false` is the classical controller (IWORK(8) = 2).
    pub predictive: bool,
    /// Safety factor (Hairer's WORK(2), default 0.9).
    pub safety: f64,
    /// Jacobian reuse threshold THET (Hairer's WORK(3), default 0.001): the Jacobian is kept
    /// after an accepted step whose Newton contraction θ ≤ THET. Negative: a new Jacobian after
    /// every accepted step.
    pub thet: f64,
    /// Newton stopping criterion FNEWT (Hairer's WORK(4)); `None` is Hairer's default
    /// max(10·uround/rtol', min(0.03, √rtol')) with rtol' the internal relative tolerance.
    pub fnewt: Option<f64>,
    /// Lower end of the no-change band: the step is kept when QUOT1 ≤ h_new/h ≤ QUOT2 and the
    /// Jacobian is kept (Hairer's WORK(5), default 1).
    pub quot1: f64,
    /// Upper end of the no-change band (Hairer's WORK(6), default 1.2).
    pub quot2: f64,
    /// Lower bound of h_new/h (Hairer's WORK(8), default 0.2).
    pub fac_min: f64,
    /// Upper bound of h_new/h (Hairer's WORK(9), default 8).
    pub fac_max: f64,
    /// Rounding unit (Hairer's WORK(1), default 1e-16). Must lie in (1e-19, 1).
    pub uround: f64,
    /// Consecutive attempts whose Newton iteration failed (each halving the step) before
    /// [`OdeError::NewtonFailed`] (default 30). Our guard: Hairer's code halves until the step
    /// underflows, which at t = 0 it never detects.
    pub max_newton_failures: u32,
    /// The second-order structure y_i' = y_{i+m2} for i < m1 (Hairer's IWORK(9) = M1,
    /// IWORK(10) = M2; default `None`). A mechanical system with state (q, q̇) of 2m components
    /// has m1 = m2 = m: the linear systems shrink to n − m1 unknowns (8× fewer operations per
    /// factorisation at m1 = n/2). The right-hand side must really have the structure; only the
    /// rows m1.. of the Jacobian are read.
    pub second_order: Option<SecondOrder>,
}

/// Hairer's second-order structure: y_i' = y_{i+m2} for i < m1, with m1 a multiple of m2.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SecondOrder {
    /// Number of leading components whose derivative is another component (Hairer's M1).
    pub m1: usize,
    /// The offset: y_i' = y_{i+m2} (Hairer's M2).
    pub m2: usize,
}

impl Default for Radau5Options {
    fn default() -> Self {
        Self {
            rtol: Tolerance::Scalar(1e-6),
            atol: Tolerance::Scalar(1e-6),
            h0: None,
            max_step: None,
            max_steps: 100_000,
            max_newton: 7,
            zero_start: false,
            predictive: true,
            safety: 0.9,
            thet: 0.001,
            fnewt: None,
            quot1: 1.0,
            quot2: 1.2,
            fac_min: 0.2,
            fac_max: 8.0,
            uround: 1e-16,
            max_newton_failures: 30,
            second_order: None,
        }
    }
}

/// Hairer's tolerance transformation: rtol' = 0.1·rtol^(2/3), atol' = rtol'·(atol/rtol).
fn internal_tolerances(rtol: f64, atol: f64) -> (f64, f64) {
    const EXPM: f64 = 2.0 / 3.0;
    let quot = atol / rtol;
    let r = 0.1 * rtol.powf(EXPM);
    (r, r * quot)
}

impl Radau5Options {
    /// Options with `rtol = atol = tol` and Hairer's defaults otherwise.
    pub fn with_tolerance(tol: f64) -> Self {
        Self { rtol: Tolerance::Scalar(tol), atol: Tolerance::Scalar(tol), ..Self::default() }
    }

    /// Options with the given relative and absolute tolerances and Hairer's defaults otherwise.
    pub fn with_tolerances(rtol: f64, atol: f64) -> Self {
        Self { rtol: Tolerance::Scalar(rtol), atol: Tolerance::Scalar(atol), ..Self::default() }
    }

    /// Checks every option against its valid range; `dim` is the state dimension.
    pub fn validate(&self, dim: usize) -> Result<(), OdeError> {
        let bad = |name, value, reason| Err(OdeError::InvalidOption { name, value, reason });
        if !(self.uround > 1e-19 && self.uround < 1.0) {
            return bad("uround", self.uround, "must lie in (1e-19, 1)");
        }
        self.rtol.check("rtol", dim)?;
        self.atol.check("atol", dim)?;
        for i in 0..dim {
            let (r, a) = (self.rtol.at(i), self.atol.at(i));
            if r <= 10.0 * self.uround {
                return bad("rtol", r, "must exceed 10 * uround (radau5's rule)");
            }
            if a <= 0.0 {
                return bad("atol", a, "must be > 0 (radau5's rule)");
            }
        }
        if let Some(h0) = self.h0
            && !h0.is_finite()
        {
            return bad("h0", h0, "must be finite");
        }
        if let Some(hm) = self.max_step
            && !(hm.is_finite() && hm > 0.0)
        {
            return bad("max_step", hm, "must be finite and > 0");
        }
        if self.max_steps == 0 {
            return bad("max_steps", 0.0, "must be >= 1");
        }
        if self.max_newton == 0 || self.max_newton > 1000 {
            return bad("max_newton", f64::from(self.max_newton), "must lie in [1, 1000]");
        }
        if !(self.safety > 0.001 && self.safety < 1.0) {
            return bad("safety", self.safety, "must lie in (0.001, 1)");
        }
        if !(self.thet < 1.0 && self.thet.is_finite()) {
            return bad("thet", self.thet, "must be finite and < 1");
        }
        if let Some(fnewt) = self.fnewt
            && dim > 0
        {
            let (tolst, _) = internal_tolerances(self.rtol.at(0), self.atol.at(0));
            if !(fnewt.is_finite() && fnewt > self.uround / tolst) {
                return bad("fnewt", fnewt, "must be finite and > uround / rtol'");
            }
        }
        if !(self.quot1 > 0.0 && self.quot1 <= 1.0) {
            return bad("quot1", self.quot1, "must lie in (0, 1]");
        }
        if !(self.quot2 >= 1.0 && self.quot2.is_finite()) {
            return bad("quot2", self.quot2, "must be finite and >= 1");
        }
        if !(self.fac_min > 0.0 && self.fac_min <= 1.0) {
            return bad("fac_min", self.fac_min, "must lie in (0, 1]");
        }
        if !(self.fac_max >= 1.0 && self.fac_max.is_finite()) {
            return bad("fac_max", self.fac_max, "must be finite and >= 1");
        }
        if self.max_newton_failures == 0 {
            return bad("max_newton_failures", 0.0, "must be >= 1");
        }
        if let Some(SecondOrder { m1, m2 }) = self.second_order {
            if m1 == 0 || m2 == 0 || m1 % m2 != 0 {
                return bad("second_order.m1", m1 as f64, "m1, m2 >= 1 with m1 a multiple of m2");
            }
            if m1.saturating_add(m2) > dim {
                return bad("second_order.m2", m2 as f64, "m1 + m2 must not exceed the dimension");
            }
        }
        Ok(())
    }
}

/// Statistics of a [`Radau5`] solve, with Hairer's conventions (`radau5.f`, IWORK(14..20)).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Radau5Stats {
    /// Hairer's NFCN: right-hand-side calls, not counting those of finite-difference Jacobians.
    pub nfcn: u64,
    /// Right-hand-side calls actually made (`nfcn` plus n per finite-difference Jacobian).
    pub rhs_evals: u64,
    /// Hairer's NJAC: Jacobian evaluations (analytic or by finite differences).
    pub njac: u64,
    /// Hairer's NSTEP: all attempted steps.
    pub nstep: u64,
    /// Hairer's NACCPT: accepted steps.
    pub naccpt: u64,
    /// Hairer's NREJCT: steps rejected by the error test, not counting rejections before the
    /// first accepted step.
    pub nrejct: u64,
    /// Hairer's NDEC: LU factorisations (the real and the complex matrix counted once together).
    pub ndec: u64,
    /// Hairer's NSOL: forward–backward substitutions of both systems in Newton iterations (those
    /// of the error estimate are not counted).
    pub nsol: u64,
    /// The step size to continue with: Hairer's H on return when `t_end` is reached (his HOPT),
    /// the predicted next step when an observer stopped the solve.
    pub h_next: f64,
}

/// How a [`Radau5`] integration ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Radau5Outcome {
    /// The time the state refers to.
    pub t: f64,
    /// `true` when `t_end` was reached; `false` when an observer stopped the solve.
    pub reached_end: bool,
    /// Statistics of the solve.
    pub stats: Radau5Stats,
}

/// A view of an n×n Jacobian, column-major (entry (i, j) = ∂f_i/∂y_j at `j * n + i`), handed to
/// [`StiffSystem::jacobian`]. Entries start at zero.
#[derive(Debug)]
pub struct JacobianMut<'a> {
    data: &'a mut [f64],
    n: usize,
}

impl JacobianMut<'_> {
    /// The dimension n.
    pub fn dim(&self) -> usize {
        self.n
    }
    /// Sets ∂f_row/∂y_col.
    #[inline]
    pub fn set(&mut self, row: usize, col: usize, value: f64) {
        self.data[col * self.n + row] = value;
    }
    /// Reads ∂f_row/∂y_col.
    #[inline]
    pub fn get(&self, row: usize, col: usize) -> f64 {
        self.data[col * self.n + row]
    }
    /// All entries, column-major.
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        self.data
    }
}

impl Index<(usize, usize)> for JacobianMut<'_> {
    type Output = f64;
    fn index(&self, (row, col): (usize, usize)) -> &f64 {
        &self.data[col * self.n + row]
    }
}

impl IndexMut<(usize, usize)> for JacobianMut<'_> {
    fn index_mut(&mut self, (row, col): (usize, usize)) -> &mut f64 {
        &mut self.data[col * self.n + row]
    }
}

/// A stiff right-hand side y' = f(t, y), with its Jacobian if known. Any
/// `FnMut(f64, &S, &mut S)` is one (its Jacobian by finite differences, as `radau5.f` computes
/// them); [`WithJacobian`] adds an analytic Jacobian.
pub trait StiffSystem<S> {
    /// Writes f(t, y) into `dydt`.
    fn rhs(&mut self, t: f64, y: &S, dydt: &mut S);
    /// Writes ∂f/∂y at (t, y) into `jac` and returns `true`; returns `false` (the default) to
    /// have it computed by finite differences.
    fn jacobian(&mut self, _t: f64, _y: &S, _jac: &mut JacobianMut<'_>) -> bool {
        false
    }
}

impl<S, F: FnMut(f64, &S, &mut S)> StiffSystem<S> for F {
    #[inline(always)]
    fn rhs(&mut self, t: f64, y: &S, dydt: &mut S) {
        self(t, y, dydt)
    }
}

/// A right-hand side `.0` with its analytic Jacobian `.1` (Hairer's IJAC = 1).
#[derive(Debug, Clone)]
pub struct WithJacobian<F, J>(pub F, pub J);

impl<S, F, J> StiffSystem<S> for WithJacobian<F, J>
where
    F: FnMut(f64, &S, &mut S),
    J: FnMut(f64, &S, &mut JacobianMut<'_>),
{
    #[inline(always)]
    fn rhs(&mut self, t: f64, y: &S, dydt: &mut S) {
        (self.0)(t, y, dydt)
    }
    fn jacobian(&mut self, t: f64, y: &S, jac: &mut JacobianMut<'_>) -> bool {
        (self.1)(t, y, jac);
        true
    }
}

/// The Radau IIA (order 5) integrator and its workspace. Build it once per state shape and
/// reuse it for any number of solves: a solve never allocates.
///
/// Fixed-size states (`[f64; N]`, `SVector<f64, N>`) keep everything on the stack: four N×N
/// matrices (32·N² bytes) plus 17 vectors, so N in the tens; use `Vec<f64>` or `DVector<f64>`
/// (allocated once, when built) for larger systems.
#[derive(Debug, Clone)]
pub struct Radau5<S: MatrixState> {
    options: Radau5Options,
    y: S,
    z1: S,
    z2: S,
    z3: S,
    y0: S,
    scal: S,
    f1: S,
    f2: S,
    f3: S,
    cont: S,
    rtol: S,
    atol: S,
    dense: Dense<S>,
    fjac: S::Matrix,
    e1: S::Matrix,
    e2r: S::Matrix,
    e2i: S::Matrix,
    ip1: S::Pivots,
    ip2: S::Pivots,
    stats: Radau5Stats,
}

/// Where RADCOR's control flow goes next (its labels 10, 20 and 30).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Next {
    /// Label 10: a new Jacobian, then factorise.
    Jacobian,
    /// Label 20: factorise with the current Jacobian.
    Factorise,
    /// Label 30: step with the current factors.
    Step,
}

/// How one simplified Newton iteration ended.
enum NewtonEnd {
    Converged,
    /// The predicted contraction is too slow: the step was reduced (no rejection counted).
    Reduced,
    /// Divergence (θ ≥ 0.99) or NIT iterations (Hairer's label 78).
    Failed,
    /// A non-finite increment (our guard).
    NonFinite,
}

/// x^m by binary powering, exactly as libgcc's `__powidf2` (what gfortran calls for a real
/// raised to an integer variable).
fn powi(x: f64, m: i32) -> f64 {
    let mut n = m.unsigned_abs();
    let mut x = x;
    let mut y = if n % 2 == 1 { x } else { 1.0 };
    loop {
        n >>= 1;
        if n == 0 {
            break;
        }
        x = x * x;
        if n % 2 == 1 {
            y = y * x;
        }
    }
    if m < 0 { 1.0 / y } else { y }
}

/// Hairer's DEC: LU with partial pivoting of the column-major n×n `a`, in place. Returns the
/// 0-based stage with an exact zero pivot, if any.
fn dec(n: usize, a: &mut [f64], ip: &mut [usize]) -> Result<(), usize> {
    let a = &mut a[..n * n];
    let ip = &mut ip[..n];
    for k in 0..n.saturating_sub(1) {
        let col_k = k * n;
        let mut m = k;
        for i in k + 1..n {
            if a[col_k + i].abs() > a[col_k + m].abs() {
                m = i;
            }
        }
        ip[k] = m;
        let mut t = a[col_k + m];
        if m != k {
            a[col_k + m] = a[col_k + k];
            a[col_k + k] = t;
        }
        if t == 0.0 {
            return Err(k);
        }
        t = 1.0 / t;
        for v in &mut a[col_k + k + 1..col_k + n] {
            *v = -*v * t;
        }
        let (left, right) = a.split_at_mut((k + 1) * n);
        let lk = &left[col_k + k + 1..col_k + n];
        for col_j in right.chunks_exact_mut(n) {
            let t = col_j[m];
            col_j[m] = col_j[k];
            col_j[k] = t;
            if t == 0.0 {
                continue;
            }
            for (v, &l) in col_j[k + 1..].iter_mut().zip(lk) {
                *v = *v + l * t;
            }
        }
    }
    if n > 0 && a[(n - 1) * n + n - 1] == 0.0 {
        return Err(n - 1);
    }
    Ok(())
}

/// Hairer's SOL: solves with the factors of [`dec`], in place.
fn sol(n: usize, a: &[f64], b: &mut [f64], ip: &[usize]) {
    if n == 0 {
        return;
    }
    let b = &mut b[..n];
    for k in 0..n - 1 {
        let m = ip[k];
        let t = b[m];
        b[m] = b[k];
        b[k] = t;
        let lk = &a[k * n + k + 1..k * n + n];
        for (v, &l) in b[k + 1..].iter_mut().zip(lk) {
            *v = *v + l * t;
        }
    }
    for k in (1..n).rev() {
        b[k] = b[k] / a[k * n + k];
        let t = -b[k];
        let uk = &a[k * n..k * n + k];
        for (v, &u) in b[..k].iter_mut().zip(uk) {
            *v = *v + u * t;
        }
    }
    b[0] = b[0] / a[0];
}

/// Hairer's DECC: complex LU with partial pivoting (by |re| + |im|) of `ar + i·ai`, in place.
fn decc(n: usize, ar: &mut [f64], ai: &mut [f64], ip: &mut [usize]) -> Result<(), usize> {
    let ar = &mut ar[..n * n];
    let ai = &mut ai[..n * n];
    let ip = &mut ip[..n];
    for k in 0..n.saturating_sub(1) {
        let ck = k * n;
        let mut m = k;
        for i in k + 1..n {
            if ar[ck + i].abs() + ai[ck + i].abs() > ar[ck + m].abs() + ai[ck + m].abs() {
                m = i;
            }
        }
        ip[k] = m;
        let mut tr = ar[ck + m];
        let mut ti = ai[ck + m];
        if m != k {
            ar[ck + m] = ar[ck + k];
            ai[ck + m] = ai[ck + k];
            ar[ck + k] = tr;
            ai[ck + k] = ti;
        }
        if tr.abs() + ti.abs() == 0.0 {
            return Err(k);
        }
        let den = tr * tr + ti * ti;
        tr = tr / den;
        ti = -ti / den;
        for i in k + 1..n {
            let prodr = ar[ck + i] * tr - ai[ck + i] * ti;
            let prodi = ai[ck + i] * tr + ar[ck + i] * ti;
            ar[ck + i] = -prodr;
            ai[ck + i] = -prodi;
        }
        let (arl, arr) = ar.split_at_mut((k + 1) * n);
        let (ail, air) = ai.split_at_mut((k + 1) * n);
        let lr = &arl[ck + k + 1..ck + n];
        let li = &ail[ck + k + 1..ck + n];
        for (cr, ci) in arr.chunks_exact_mut(n).zip(air.chunks_exact_mut(n)) {
            let tr = cr[m];
            let ti = ci[m];
            cr[m] = cr[k];
            ci[m] = ci[k];
            cr[k] = tr;
            ci[k] = ti;
            if tr.abs() + ti.abs() == 0.0 {
                continue;
            }
            let col = cr[k + 1..].iter_mut().zip(ci[k + 1..].iter_mut()).zip(lr.iter().zip(li));
            if ti == 0.0 {
                for ((r, i), (&l_r, &l_i)) in col {
                    let prodr = l_r * tr;
                    let prodi = l_i * tr;
                    *r = *r + prodr;
                    *i = *i + prodi;
                }
            } else if tr == 0.0 {
                for ((r, i), (&l_r, &l_i)) in col {
                    let prodr = -l_i * ti;
                    let prodi = l_r * ti;
                    *r = *r + prodr;
                    *i = *i + prodi;
                }
            } else {
                for ((r, i), (&l_r, &l_i)) in col {
                    let prodr = l_r * tr - l_i * ti;
                    let prodi = l_i * tr + l_r * ti;
                    *r = *r + prodr;
                    *i = *i + prodi;
                }
            }
        }
    }
    if n > 0 {
        let d = (n - 1) * n + n - 1;
        if ar[d].abs() + ai[d].abs() == 0.0 {
            return Err(n - 1);
        }
    }
    Ok(())
}

/// Hairer's SOLC: solves with the factors of [`decc`], in place.
fn solc(n: usize, ar: &[f64], ai: &[f64], br: &mut [f64], bi: &mut [f64], ip: &[usize]) {
    if n == 0 {
        return;
    }
    let (br, bi) = (&mut br[..n], &mut bi[..n]);
    for k in 0..n - 1 {
        let m = ip[k];
        let tr = br[m];
        let ti = bi[m];
        br[m] = br[k];
        bi[m] = bi[k];
        br[k] = tr;
        bi[k] = ti;
        let ck = k * n;
        let l = ar[ck + k + 1..ck + n].iter().zip(&ai[ck + k + 1..ck + n]);
        for ((r, i), (&a_r, &a_i)) in br[k + 1..].iter_mut().zip(bi[k + 1..].iter_mut()).zip(l) {
            let prodr = a_r * tr - a_i * ti;
            let prodi = a_i * tr + a_r * ti;
            *r = *r + prodr;
            *i = *i + prodi;
        }
    }
    for k in (1..n).rev() {
        let ck = k * n;
        let (akr, aki) = (ar[ck + k], ai[ck + k]);
        let den = akr * akr + aki * aki;
        let prodr = br[k] * akr + bi[k] * aki;
        let prodi = bi[k] * akr - br[k] * aki;
        br[k] = prodr / den;
        bi[k] = prodi / den;
        let tr = -br[k];
        let ti = -bi[k];
        let u = ar[ck..ck + k].iter().zip(&ai[ck..ck + k]);
        for ((r, i), (&a_r, &a_i)) in br[..k].iter_mut().zip(bi[..k].iter_mut()).zip(u) {
            let prodr = a_r * tr - a_i * ti;
            let prodi = a_i * tr + a_r * ti;
            *r = *r + prodr;
            *i = *i + prodi;
        }
    }
    let (a1r, a1i) = (ar[0], ai[0]);
    let den = a1r * a1r + a1i * a1i;
    let prodr = br[0] * a1r + bi[0] * a1i;
    let prodi = bi[0] * a1r - br[0] * a1i;
    br[0] = prodr / den;
    bi[0] = prodi / den;
}

impl<S: MatrixState> Radau5<S> {
    /// Builds a solver for states shaped like `template` (its values are not used).
    pub fn new(options: Radau5Options, template: &S) -> Result<Self, OdeError> {
        if template.dim() == 0 {
            return Err(OdeError::DimensionMismatch { what: "state", expected: 1, got: 0 });
        }
        options.validate(template.dim())?;
        let z = template.clone();
        // A `MatrixState` of the caller's own must give n×n matrices and n pivots.
        let n = z.dim();
        let got = z.zero_matrix().buf().len();
        if got < n * n {
            return Err(OdeError::DimensionMismatch { what: "matrix", expected: n * n, got });
        }
        let got = z.zero_pivots().buf().len();
        if got < n {
            return Err(OdeError::DimensionMismatch { what: "pivots", expected: n, got });
        }
        Ok(Self {
            options,
            y: z.clone(),
            z1: z.clone(),
            z2: z.clone(),
            z3: z.clone(),
            y0: z.clone(),
            scal: z.clone(),
            f1: z.clone(),
            f2: z.clone(),
            f3: z.clone(),
            cont: z.clone(),
            rtol: z.clone(),
            atol: z.clone(),
            dense: Dense::new_contr5(&z, C1M1, C2M1),
            fjac: z.zero_matrix(),
            e1: z.zero_matrix(),
            e2r: z.zero_matrix(),
            e2i: z.zero_matrix(),
            ip1: z.zero_pivots(),
            ip2: z.zero_pivots(),
            stats: Radau5Stats::default(),
        })
    }

    /// The options in force.
    pub fn options(&self) -> &Radau5Options {
        &self.options
    }

    /// Statistics of the last solve (also after it failed).
    pub fn stats(&self) -> Radau5Stats {
        self.stats
    }

    /// Integrates from `(t0, y)` to `t_end` (forward or backward) and leaves the final state in
    /// `y`. On an error `y` holds the last accepted state.
    pub fn integrate<F: StiffSystem<S>>(
        &mut self,
        system: &mut F,
        t0: f64,
        y: &mut S,
        t_end: f64,
    ) -> Result<Radau5Outcome, OdeError> {
        self.solve(system, t0, y, t_end, &mut ())
    }

    /// Integrates like [`Radau5::integrate`] and shows every accepted step, with its dense
    /// output (the collocation polynomial), to `observer`, which may stop the solve (at the end
    /// of a step, or at a time inside it).
    pub fn solve<F: StiffSystem<S>, O: Observer<S>>(
        &mut self,
        system: &mut F,
        t0: f64,
        y: &mut S,
        t_end: f64,
        observer: &mut O,
    ) -> Result<Radau5Outcome, OdeError> {
        let n = self.y.dim();
        if y.dim() != n {
            return Err(OdeError::DimensionMismatch { what: "state", expected: n, got: y.dim() });
        }
        if !(t0.is_finite() && t_end.is_finite()) {
            return Err(OdeError::NonFiniteTime { t0, t_end });
        }
        if let Some((index, value)) = first_non_finite(y.as_slice()) {
            return Err(OdeError::NonFiniteState { index, value });
        }
        self.stats = Radau5Stats::default();
        self.y.copy_from_state(y);
        if let Control::Stop | Control::StopAt(_) = observer.start(t0, &self.y) {
            return Ok(Radau5Outcome { t: t0, reached_end: false, stats: self.stats });
        }
        if t_end == t0 {
            return Ok(Radau5Outcome { t: t0, reached_end: true, stats: self.stats });
        }

        // Parameters (RADAU5's defaults and checks are in the options).
        let o = &self.options;
        let uround = o.uround;
        let nmax = o.max_steps;
        let nit = o.max_newton;
        let startn = o.zero_start;
        let pred = o.predictive;
        let safe = o.safety;
        let thet = o.thet;
        let (quot1, quot2) = (o.quot1, o.quot2);
        let facl = 1.0 / o.fac_min;
        let facr = 1.0 / o.fac_max;
        let max_newton_failures = o.max_newton_failures;
        {
            let (rt, at) = (self.rtol.as_mut_slice(), self.atol.as_mut_slice());
            for i in 0..n {
                let (r, a) = internal_tolerances(o.rtol.at(i), o.atol.at(i));
                rt[i] = r;
                at[i] = a;
            }
        }
        let tolst = self.rtol.as_slice()[0];
        let fnewt = match o.fnewt {
            Some(v) => v,
            None => (10.0 * uround / tolst).max(0.03_f64.min(tolst.powf(0.5))),
        };
        let hmax = match o.max_step {
            Some(hm) => hm,
            None => t_end - t0,
        };
        let mut h = o.h0.unwrap_or(0.0);

        // RADCOR's initialisations.
        let posneg = if t_end - t0 >= 0.0 { 1.0 } else { -1.0 };
        let hmaxn = hmax.abs().min((t_end - t0).abs());
        if h.abs() <= 10.0 * uround {
            h = 1.0e-6;
        }
        h = h.abs().min(hmaxn);
        h = posneg * h;
        let mut x = t0;
        let mut hold = h;
        let mut reject = false;
        let mut first = true;
        let mut last = false;
        if (x + h * 1.0001 - t_end) * posneg >= 0.0 {
            h = t_end - x;
            last = true;
        }
        let mut hopt = h;
        let mut faccon: f64 = 1.0;
        let cfac = safe * f64::from(1 + 2 * nit);
        let mut nsing = 0u32;
        self.compute_scal();
        system.rhs(x, &self.y, &mut self.y0);
        self.stats.nfcn = 1;
        self.stats.rhs_evals = 1;
        if let Some((index, value)) = first_non_finite(self.y0.as_slice()) {
            return Err(OdeError::NonFiniteDerivative { t: x, index, value });
        }

        let mut next = Next::Jacobian;
        let mut caljac = false;
        let mut theta: f64;
        let mut thqold = 0.0;
        let mut dynold = 0.0;
        let (mut fac1, mut alphn, mut betan) = (0.0, 0.0, 0.0);
        let (mut hacc, mut erracc) = (0.0, 0.0);
        let mut newton_failures = 0u32;
        let mut non_finite = 0u32;

        loop {
            if next == Next::Jacobian {
                // Label 10: the Jacobian.
                self.stats.njac += 1;
                if let Err(e) = self.compute_jacobian(system, x) {
                    y.copy_from_state(&self.y);
                    return Err(e);
                }
                caljac = true;
                next = Next::Factorise;
            }
            if next == Next::Factorise {
                // Label 20: E1 = fac1·I − J and E2 = (alphn + i·betan)·I − J, factorised.
                fac1 = U1 / h;
                alphn = ALPH / h;
                betan = BETA / h;
                if self.decompose(fac1, alphn, betan).is_err() {
                    // Label 78 with IER ≠ 0.
                    nsing += 1;
                    if nsing >= MAX_SINGULAR {
                        y.copy_from_state(&self.y);
                        return Err(OdeError::SingularIterationMatrix { t: x, h, count: nsing });
                    }
                    h *= 0.5;
                    reject = true;
                    last = false;
                    next = if caljac { Next::Factorise } else { Next::Jacobian };
                    continue;
                }
                self.stats.ndec += 1;
            }
            // Label 30: one attempt.
            self.stats.nstep += 1;
            if self.stats.nstep > nmax {
                y.copy_from_state(&self.y);
                return Err(OdeError::TooManySteps { max_steps: nmax, t: x });
            }
            if 0.1 * h.abs() <= x.abs() * uround {
                y.copy_from_state(&self.y);
                return Err(OdeError::StepSizeTooSmall { t: x, h });
            }
            let xph = x + h;
            if first || startn {
                for v in [&mut self.z1, &mut self.z2, &mut self.z3] {
                    v.as_mut_slice().fill(0.0);
                }
                for v in [&mut self.f1, &mut self.f2, &mut self.f3] {
                    v.as_mut_slice().fill(0.0);
                }
            } else {
                self.starting_values(h / hold);
            }

            // The simplified Newton iteration.
            let mut newt = 0u32;
            faccon = faccon.max(uround).powf(0.8);
            theta = thet.abs();
            let end = loop {
                if newt >= nit {
                    break NewtonEnd::Failed;
                }
                self.stage_values(system, x, h, xph);
                self.stats.nfcn += 3;
                self.stats.rhs_evals += 3;
                self.slvrad(fac1, alphn, betan);
                self.stats.nsol += 1;
                newt += 1;
                let dyno = self.newton_norm();
                if !dyno.is_finite() {
                    break NewtonEnd::NonFinite;
                }
                if newt > 1 && newt < nit {
                    let thq = dyno / dynold;
                    if newt == 2 {
                        theta = thq;
                    } else {
                        theta = (thq * thqold).sqrt();
                    }
                    thqold = thq;
                    if theta < 0.99 {
                        faccon = theta / (1.0 - theta);
                        let expo = (nit - 1 - newt) as i32;
                        let dyth = faccon * dyno * powi(theta, expo) / fnewt;
                        if dyth >= 1.0 {
                            let qnewt = 1.0e-4_f64.max(20.0_f64.min(dyth));
                            let denom = 4.0 + f64::from(nit) - 1.0 - f64::from(newt);
                            let hhfac = 0.8 * qnewt.powf(-1.0 / denom);
                            h = hhfac * h;
                            reject = true;
                            last = false;
                            break NewtonEnd::Reduced;
                        }
                    } else {
                        break NewtonEnd::Failed;
                    }
                }
                dynold = dyno.max(uround);
                self.newton_update();
                if faccon * dyno <= fnewt {
                    break NewtonEnd::Converged;
                }
            };
            match end {
                NewtonEnd::Converged => {}
                NewtonEnd::Reduced => {
                    next = if caljac { Next::Factorise } else { Next::Jacobian };
                    continue;
                }
                NewtonEnd::Failed | NewtonEnd::NonFinite => {
                    if matches!(end, NewtonEnd::NonFinite) {
                        non_finite += 1;
                        if non_finite >= MAX_NON_FINITE_ATTEMPTS {
                            y.copy_from_state(&self.y);
                            return Err(OdeError::NonFiniteErrorNorm {
                                t: x,
                                h,
                                attempts: non_finite,
                            });
                        }
                    } else {
                        newton_failures += 1;
                        if newton_failures >= max_newton_failures {
                            y.copy_from_state(&self.y);
                            return Err(OdeError::NewtonFailed {
                                t: x,
                                h,
                                failures: newton_failures,
                            });
                        }
                    }
                    // Label 78 with IER = 0: halve the step.
                    h *= 0.5;
                    reject = true;
                    last = false;
                    next = if caljac { Next::Factorise } else { Next::Jacobian };
                    continue;
                }
            }

            // Error estimation.
            let err = self.estrad(system, x, h, fac1, first || reject);
            if !err.is_finite() {
                non_finite += 1;
                if non_finite >= MAX_NON_FINITE_ATTEMPTS {
                    y.copy_from_state(&self.y);
                    return Err(OdeError::NonFiniteErrorNorm { t: x, h, attempts: non_finite });
                }
                h *= 0.5;
                reject = true;
                last = false;
                next = if caljac { Next::Factorise } else { Next::Jacobian };
                continue;
            }
            // New step size: 0.2 <= hnew/h <= 8 by default.
            let fac = safe.min(cfac / f64::from(newt + 2 * nit));
            let mut quot = facr.max(facl.min(err.powf(0.25) / fac));
            let mut hnew = h / quot;
            if err < 1.0 {
                // Step accepted.
                first = false;
                newton_failures = 0;
                non_finite = 0;
                self.stats.naccpt += 1;
                if pred {
                    // Gustafsson's predictive controller.
                    if self.stats.naccpt > 1 {
                        let mut facgus = (hacc / h) * (err * err / erracc).powf(0.25) / safe;
                        facgus = facr.max(facl.min(facgus));
                        quot = quot.max(facgus);
                        hnew = h / quot;
                    }
                    hacc = h;
                    erracc = 1.0e-2_f64.max(err);
                }
                let xold = x;
                hold = h;
                x = xph;
                self.accept_step();
                self.compute_scal();
                self.dense.cont[0].copy_from_state(&self.y);
                self.dense.t_old = xold;
                self.dense.h = hold;
                let step = Step {
                    t_old: xold,
                    t: x,
                    y: Some(&self.y),
                    dense: Some(&self.dense),
                    naccpt: self.stats.naccpt,
                };
                match observer.step(&step) {
                    Control::Continue => {}
                    Control::Stop => {
                        y.copy_from_state(&self.y);
                        self.stats.h_next = hnew;
                        return Ok(Radau5Outcome { t: x, reached_end: false, stats: self.stats });
                    }
                    Control::StopAt(ts) => {
                        let ts = if (ts - xold) * posneg < 0.0 || (ts - x) * posneg > 0.0 {
                            x
                        } else {
                            ts
                        };
                        if ts == x {
                            y.copy_from_state(&self.y);
                        } else {
                            self.dense.eval_into(ts, y);
                        }
                        self.stats.h_next = hnew;
                        return Ok(Radau5Outcome { t: ts, reached_end: false, stats: self.stats });
                    }
                }
                caljac = false;
                if last {
                    y.copy_from_state(&self.y);
                    self.stats.h_next = hopt;
                    return Ok(Radau5Outcome { t: x, reached_end: true, stats: self.stats });
                }
                system.rhs(x, &self.y, &mut self.y0);
                self.stats.nfcn += 1;
                self.stats.rhs_evals += 1;
                if let Some((index, value)) = first_non_finite(self.y0.as_slice()) {
                    y.copy_from_state(&self.y);
                    return Err(OdeError::NonFiniteDerivative { t: x, index, value });
                }
                hnew = posneg * hnew.abs().min(hmaxn);
                hopt = h.min(hnew);
                if reject {
                    hnew = posneg * hnew.abs().min(h.abs());
                }
                reject = false;
                if (x + hnew / quot1 - t_end) * posneg >= 0.0 {
                    h = t_end - x;
                    last = true;
                } else {
                    let qt = hnew / h;
                    if theta <= thet && qt >= quot1 && qt <= quot2 {
                        next = Next::Step;
                        continue;
                    }
                    h = hnew;
                }
                next = if theta <= thet { Next::Factorise } else { Next::Jacobian };
            } else {
                // Step rejected.
                reject = true;
                last = false;
                if first {
                    h *= 0.1;
                } else {
                    h = hnew;
                }
                if self.stats.naccpt >= 1 {
                    self.stats.nrejct += 1;
                }
                next = if caljac { Next::Factorise } else { Next::Jacobian };
            }
        }
    }

    /// SCAL = atol' + rtol'·|y|.
    fn compute_scal(&mut self) {
        let (y, rt, at) = (self.y.as_slice(), self.rtol.as_slice(), self.atol.as_slice());
        let scal = self.scal.as_mut_slice();
        for i in 0..y.len() {
            scal[i] = at[i] + rt[i] * y[i].abs();
        }
    }

    /// The Jacobian at (x, y): analytic when the system gives one, else RADCOR's forward
    /// differences with δ_i = √(uround·max(1e-5, |y_i|)) against f(x, y) in `y0`.
    fn compute_jacobian<F: StiffSystem<S>>(
        &mut self,
        system: &mut F,
        x: f64,
    ) -> Result<(), OdeError> {
        let n = self.y.dim();
        let uround = self.options.uround;
        let fjac = self.fjac.buf_mut();
        fjac.fill(0.0);
        let analytic = system.jacobian(x, &self.y, &mut JacobianMut { data: &mut fjac[..], n });
        if !analytic {
            for i in 0..n {
                let ysafe = self.y.as_slice()[i];
                let delt = (uround * 1.0e-5_f64.max(ysafe.abs())).sqrt();
                self.y.as_mut_slice()[i] = ysafe + delt;
                system.rhs(x, &self.y, &mut self.cont);
                self.stats.rhs_evals += 1;
                let (cont, y0) = (self.cont.as_slice(), self.y0.as_slice());
                let col = &mut fjac[i * n..(i + 1) * n];
                for j in 0..n {
                    col[j] = (cont[j] - y0[j]) / delt;
                }
                self.y.as_mut_slice()[i] = ysafe;
            }
        }
        if let Some(k) = fjac.iter().position(|v| !v.is_finite()) {
            return Err(OdeError::NonFiniteJacobian {
                t: x,
                row: k % n,
                col: k / n,
                value: fjac[k],
            });
        }
        Ok(())
    }

    /// DECOMR and DECOMC: E1 = fac1·I − J, E2 = (alphn + i·betan)·I − J, factorised (IJOB = 1);
    /// with the second-order structure their reductions to n − m1 unknowns (IJOB = 11).
    fn decompose(&mut self, fac1: f64, alphn: f64, betan: f64) -> Result<(), usize> {
        let n = self.y.dim();
        let (m1, m2) = self.second_order();
        let nm1 = n - m1;
        let fjac = self.fjac.buf();
        // Row i of the lower block (row m1 + i of J), column c.
        let fj = |i: usize, c: usize| fjac[c * n + m1 + i];
        {
            let e1 = &mut self.e1.buf_mut()[..nm1 * nm1];
            for j in 0..nm1 {
                for i in 0..nm1 {
                    e1[j * nm1 + i] = -fj(i, j + m1);
                }
                e1[j * nm1 + j] = e1[j * nm1 + j] + fac1;
            }
            if m1 > 0 {
                let mm = m1 / m2;
                for j in 0..m2 {
                    for i in 0..nm1 {
                        let mut sum = 0.0;
                        for k in 0..mm {
                            sum = (sum + fj(i, j + k * m2)) / fac1;
                        }
                        e1[j * nm1 + i] = e1[j * nm1 + i] - sum;
                    }
                }
            }
            dec(nm1, e1, self.ip1.buf_mut())?;
        }
        let e2r = &mut self.e2r.buf_mut()[..nm1 * nm1];
        let e2i = &mut self.e2i.buf_mut()[..nm1 * nm1];
        for j in 0..nm1 {
            for i in 0..nm1 {
                e2r[j * nm1 + i] = -fj(i, j + m1);
                e2i[j * nm1 + i] = 0.0;
            }
            e2r[j * nm1 + j] = e2r[j * nm1 + j] + alphn;
            e2i[j * nm1 + j] = betan;
        }
        if m1 > 0 {
            let mm = m1 / m2;
            let abno = alphn * alphn + betan * betan;
            let alp = alphn / abno;
            let bet = betan / abno;
            for j in 0..m2 {
                for i in 0..nm1 {
                    let mut sumr = 0.0;
                    let mut sumi = 0.0;
                    for k in 0..mm {
                        let sums = sumr + fj(i, j + k * m2);
                        sumr = sums * alp + sumi * bet;
                        sumi = sumi * alp - sums * bet;
                    }
                    e2r[j * nm1 + i] = e2r[j * nm1 + i] - sumr;
                    e2i[j * nm1 + i] = e2i[j * nm1 + i] - sumi;
                }
            }
        }
        decc(nm1, e2r, e2i, self.ip2.buf_mut())
    }

    /// (M1, M2), or (0, 0) without the second-order structure.
    fn second_order(&self) -> (usize, usize) {
        self.options.second_order.map_or((0, 0), |s| (s.m1, s.m2))
    }

    /// Starting values from the collocation polynomial of the last accepted step, c3q = h/hold.
    fn starting_values(&mut self, c3q: f64) {
        let c1q = C1 * c3q;
        let c2q = C2 * c3q;
        let [_, k1, k2, k3, _] = &self.dense.cont;
        let (k1, k2, k3) = (k1.as_slice(), k2.as_slice(), k3.as_slice());
        let (z1, z2, z3) = (self.z1.as_mut_slice(), self.z2.as_mut_slice(), self.z3.as_mut_slice());
        let (f1, f2, f3) = (self.f1.as_mut_slice(), self.f2.as_mut_slice(), self.f3.as_mut_slice());
        for i in 0..z1.len() {
            let (ak1, ak2, ak3) = (k1[i], k2[i], k3[i]);
            let z1i = c1q * (ak1 + (c1q - C2M1) * (ak2 + (c1q - C1M1) * ak3));
            let z2i = c2q * (ak1 + (c2q - C2M1) * (ak2 + (c2q - C1M1) * ak3));
            let z3i = c3q * (ak1 + (c3q - C2M1) * (ak2 + (c3q - C1M1) * ak3));
            z1[i] = z1i;
            z2[i] = z2i;
            z3[i] = z3i;
            f1[i] = TI11 * z1i + TI12 * z2i + TI13 * z3i;
            f2[i] = TI21 * z1i + TI22 * z2i + TI23 * z3i;
            f3[i] = TI31 * z1i + TI32 * z2i + TI33 * z3i;
        }
    }

    /// The three stage derivatives f(x + c_i h, y + z_i), written over z_i, then transformed by
    /// T^-1.
    fn stage_values<F: StiffSystem<S>>(&mut self, system: &mut F, x: f64, h: f64, xph: f64) {
        let n = self.y.dim();
        for (z, t) in [(&mut self.z1, x + C1 * h), (&mut self.z2, x + C2 * h), (&mut self.z3, xph)]
        {
            {
                let (y, zs, c) = (self.y.as_slice(), z.as_slice(), self.cont.as_mut_slice());
                for i in 0..n {
                    c[i] = y[i] + zs[i];
                }
            }
            system.rhs(t, &self.cont, z);
        }
        let (z1, z2, z3) = (self.z1.as_mut_slice(), self.z2.as_mut_slice(), self.z3.as_mut_slice());
        for i in 0..n {
            let (a1, a2, a3) = (z1[i], z2[i], z3[i]);
            z1[i] = TI11 * a1 + TI12 * a2 + TI13 * a3;
            z2[i] = TI21 * a1 + TI22 * a2 + TI23 * a3;
            z3[i] = TI31 * a1 + TI32 * a2 + TI33 * a3;
        }
    }

    /// SLVRAD: the real and the complex linear system of one Newton iteration (IJOB = 1, or 11
    /// with the second-order structure).
    fn slvrad(&mut self, fac1: f64, alphn: f64, betan: f64) {
        let n = self.y.dim();
        let (m1, m2) = self.second_order();
        let nm1 = n - m1;
        let (z1, z2, z3) = (self.z1.as_mut_slice(), self.z2.as_mut_slice(), self.z3.as_mut_slice());
        {
            let (f1, f2, f3) = (self.f1.as_slice(), self.f2.as_slice(), self.f3.as_slice());
            for i in 0..n {
                let s2 = -f2[i];
                let s3 = -f3[i];
                z1[i] = z1[i] - f1[i] * fac1;
                z2[i] = z2[i] + s2 * alphn - s3 * betan;
                z3[i] = z3[i] + s3 * alphn + s2 * betan;
            }
        }
        let abno = alphn * alphn + betan * betan;
        if m1 > 0 {
            let fjac = self.fjac.buf();
            let mm = m1 / m2;
            for j in 0..m2 {
                let (mut sum1, mut sum2, mut sum3) = (0.0, 0.0, 0.0);
                for k in (0..mm).rev() {
                    let jkm = j + k * m2;
                    sum1 = (z1[jkm] + sum1) / fac1;
                    let sumh = (z2[jkm] + sum2) / abno;
                    sum3 = (z3[jkm] + sum3) / abno;
                    sum2 = sumh * alphn + sum3 * betan;
                    sum3 = sum3 * alphn - sumh * betan;
                    let col = &fjac[jkm * n + m1..jkm * n + n];
                    for i in 0..nm1 {
                        let im1 = i + m1;
                        z1[im1] = z1[im1] + col[i] * sum1;
                        z2[im1] = z2[im1] + col[i] * sum2;
                        z3[im1] = z3[im1] + col[i] * sum3;
                    }
                }
            }
        }
        sol(nm1, self.e1.buf(), &mut z1[m1..], self.ip1.buf());
        solc(nm1, self.e2r.buf(), self.e2i.buf(), &mut z2[m1..], &mut z3[m1..], self.ip2.buf());
        for i in (0..m1).rev() {
            let mpi = m2 + i;
            z1[i] = (z1[i] + z1[mpi]) / fac1;
            let z2i = z2[i] + z2[mpi];
            let z3i = z3[i] + z3[mpi];
            z3[i] = (z3i * alphn - z2i * betan) / abno;
            z2[i] = (z2i * alphn + z3i * betan) / abno;
        }
    }

    /// The scaled RMS norm of the Newton increment (Hairer's DYNO).
    fn newton_norm(&self) -> f64 {
        let (z1, z2, z3) = (self.z1.as_slice(), self.z2.as_slice(), self.z3.as_slice());
        let scal = self.scal.as_slice();
        let mut dyno = 0.0;
        for i in 0..z1.len() {
            let denom = scal[i];
            let (a, b, c) = (z1[i] / denom, z2[i] / denom, z3[i] / denom);
            dyno = dyno + a * a + b * b + c * c;
        }
        (dyno / (3 * z1.len()) as f64).sqrt()
    }

    /// W ← W + ΔW, Z = T·W.
    fn newton_update(&mut self) {
        let (z1, z2, z3) = (self.z1.as_mut_slice(), self.z2.as_mut_slice(), self.z3.as_mut_slice());
        let (f1, f2, f3) = (self.f1.as_mut_slice(), self.f2.as_mut_slice(), self.f3.as_mut_slice());
        for i in 0..z1.len() {
            let f1i = f1[i] + z1[i];
            let f2i = f2[i] + z2[i];
            let f3i = f3[i] + z3[i];
            f1[i] = f1i;
            f2[i] = f2i;
            f3[i] = f3i;
            z1[i] = T11 * f1i + T12 * f2i + T13 * f3i;
            z2[i] = T21 * f1i + T22 * f2i + T23 * f3i;
            z3[i] = T31 * f1i + f2i;
        }
    }

    /// ESTRAD (IJOB = 1): the error estimate (I/(hγ0) − J)^-1 (f(x, y) + e), filtered once more
    /// on the first and rejected steps when it fails. Returns the scaled RMS norm, at least 1e-10
    /// (NaN or infinite when the estimate is).
    fn estrad<F: StiffSystem<S>>(
        &mut self,
        system: &mut F,
        x: f64,
        h: f64,
        fac1: f64,
        refilter: bool,
    ) -> f64 {
        let n = self.y.dim();
        let hee1 = DD1 / h;
        let hee2 = DD2 / h;
        let hee3 = DD3 / h;
        {
            let (z1, z2, z3) = (self.z1.as_slice(), self.z2.as_slice(), self.z3.as_slice());
            let (f2, cont, y0) =
                (self.f2.as_mut_slice(), self.cont.as_mut_slice(), self.y0.as_slice());
            for i in 0..n {
                f2[i] = hee1 * z1[i] + hee2 * z2[i] + hee3 * z3[i];
                cont[i] = f2[i] + y0[i];
            }
        }
        self.solve_e1_on_cont(fac1);
        let mut err = self.scaled_rms_of_cont();
        if err < 1.0 || !err.is_finite() {
            return err;
        }
        if refilter {
            {
                let (y, cont) = (self.y.as_slice(), self.cont.as_mut_slice());
                for i in 0..n {
                    cont[i] = y[i] + cont[i];
                }
            }
            system.rhs(x, &self.cont, &mut self.f1);
            self.stats.nfcn += 1;
            self.stats.rhs_evals += 1;
            {
                let (f1, f2, cont) =
                    (self.f1.as_slice(), self.f2.as_slice(), self.cont.as_mut_slice());
                for i in 0..n {
                    cont[i] = f1[i] + f2[i];
                }
            }
            self.solve_e1_on_cont(fac1);
            err = self.scaled_rms_of_cont();
        }
        err
    }

    /// cont ← (fac1·I − J)^-1 cont with the factors of E1 (ESTRAD's solve; with the second-order
    /// structure, its reduction).
    fn solve_e1_on_cont(&mut self, fac1: f64) {
        let n = self.y.dim();
        let (m1, m2) = self.second_order();
        let nm1 = n - m1;
        let cont = self.cont.as_mut_slice();
        if m1 > 0 {
            let fjac = self.fjac.buf();
            let mm = m1 / m2;
            for j in 0..m2 {
                let mut sum1 = 0.0;
                for k in (0..mm).rev() {
                    let c = j + k * m2;
                    sum1 = (cont[c] + sum1) / fac1;
                    let col = &fjac[c * n + m1..c * n + n];
                    for i in 0..nm1 {
                        cont[i + m1] = cont[i + m1] + col[i] * sum1;
                    }
                }
            }
        }
        sol(nm1, self.e1.buf(), &mut cont[m1..], self.ip1.buf());
        for i in (0..m1).rev() {
            cont[i] = (cont[i] + cont[m2 + i]) / fac1;
        }
    }

    /// max(√(Σ (cont_i/scal_i)² / n), 1e-10); NaN stays NaN.
    fn scaled_rms_of_cont(&self) -> f64 {
        let (cont, scal) = (self.cont.as_slice(), self.scal.as_slice());
        let mut err = 0.0;
        for i in 0..cont.len() {
            let q = cont[i] / scal[i];
            err = err + q * q;
        }
        let err = (err / cont.len() as f64).sqrt();
        if err.is_nan() { err } else { err.max(1.0e-10) }
    }

    /// y ← y + z3 and the collocation polynomial's coefficients for dense output and the next
    /// starting values (Hairer's CONT(N+1..4N)).
    fn accept_step(&mut self) {
        let [_, c1, c2, c3, _] = &mut self.dense.cont;
        let (c1, c2, c3) = (c1.as_mut_slice(), c2.as_mut_slice(), c3.as_mut_slice());
        let (z1, z2, z3) = (self.z1.as_slice(), self.z2.as_slice(), self.z3.as_slice());
        let y = self.y.as_mut_slice();
        for i in 0..y.len() {
            y[i] = y[i] + z3[i];
            let z2i = z2[i];
            let z1i = z1[i];
            c1[i] = (z2i - z3[i]) / C2M1;
            let ak = (z1i - z2i) / C1MC2;
            let mut acont3 = z1i / C1;
            acont3 = (ak - acont3) / C2;
            c2[i] = (ak - c1[i]) / C1M1;
            c3[i] = c2[i] - acont3;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constants_match_hairers_formulas() {
        let sq6 = 6.0_f64.sqrt();
        assert_eq!(sq6, SQ6);
        assert_eq!((4.0 - sq6) / 10.0, C1);
        assert_eq!((4.0 + sq6) / 10.0, C2);
        assert_eq!(C1 - 1.0, C1M1);
        assert_eq!(C2 - 1.0, C2M1);
        assert_eq!(C1 - C2, C1MC2);
        assert_eq!(-(13.0 + 7.0 * sq6) / 3.0, DD1);
        assert_eq!((-13.0 + 7.0 * sq6) / 3.0, DD2);
        assert_eq!(-1.0 / 3.0, DD3);
        let (c81, c9) = (81.0_f64.powf(1.0 / 3.0), 9.0_f64.powf(1.0 / 3.0));
        let u1 = (6.0 + c81 - c9) / 30.0;
        let alph = (12.0 - c81 + c9) / 60.0;
        let beta = (c81 + c9) * 3.0_f64.sqrt() / 60.0;
        let cno = alph * alph + beta * beta;
        let close = |a: f64, b: f64| (a - b).abs() <= 2.0 * f64::EPSILON * b.abs();
        assert!(close(1.0 / u1, U1));
        assert!(close(alph / cno, ALPH));
        assert!(close(beta / cno, BETA));
    }

    #[test]
    fn powi_is_binary_powering() {
        assert_eq!(powi(0.5, 0), 1.0);
        assert_eq!(powi(0.3, 1), 0.3);
        assert_eq!(powi(0.3, 5), 0.3 * 0.3 * (0.3 * 0.3) * 0.3);
        assert_eq!(powi(2.0, -2), 0.25);
    }

    #[test]
    fn lu_solves_real_and_complex_systems() {
        // A = [[2, 1], [4, 3]] (column-major), b = (3, 7): x = (1, 1).
        let mut a = [2.0, 4.0, 1.0, 3.0];
        let mut ip = [0; 2];
        dec(2, &mut a, &mut ip).unwrap();
        let mut b = [3.0, 7.0];
        sol(2, &a, &mut b, &ip);
        assert!((b[0] - 1.0).abs() < 1e-15 && (b[1] - 1.0).abs() < 1e-15);
        // (A + i·I) x = b + i·b' with x = (1 + i, 2 − i): b = A·re − im, b' = A·im + re.
        let (xr, xi) = ([1.0, 2.0], [1.0, -1.0]);
        let ar0 = [2.0, 4.0, 1.0, 3.0];
        let mut br = [0.0; 2];
        let mut bi = [0.0; 2];
        for i in 0..2 {
            br[i] = ar0[i] * xr[0] + ar0[2 + i] * xr[1] - xi[i];
            bi[i] = ar0[i] * xi[0] + ar0[2 + i] * xi[1] + xr[i];
        }
        let mut ar = ar0;
        let mut ai = [1.0, 0.0, 0.0, 1.0];
        decc(2, &mut ar, &mut ai, &mut ip).unwrap();
        solc(2, &ar, &ai, &mut br, &mut bi, &ip);
        for i in 0..2 {
            assert!((br[i] - xr[i]).abs() < 1e-14 && (bi[i] - xi[i]).abs() < 1e-14);
        }
        let mut s = [1.0, 2.0, 2.0, 4.0];
        assert_eq!(dec(2, &mut s, &mut ip), Err(1));
    }
}
