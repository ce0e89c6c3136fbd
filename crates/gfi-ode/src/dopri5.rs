//! The Dormand–Prince 5(4) integrator, a transcription of E. Hairer's `dopri5.f` (version of
//! April 25, 1996, corrected August 8, 2005; HNW I §II.4–II.6, HW II §IV.2).
//!
//! The arithmetic follows the Fortran operation by operation: the same parenthesisation and
//! left-to-right sums in every stage, the error vector summed before it is multiplied by `h`,
//! squares written as products, no fused multiply-add. With a right-hand side written the same
//! way, the step sequence, the counters and the final state are bit-identical to Hairer's code
//! (checked against SciPy 1.17.1's C translation of it on x86-64 Linux).

// Times are compared exactly on purpose: a step ends exactly at t_end, and an output or event
// time equal to a step end takes the step's own state.
#![allow(clippy::float_cmp)]

use crate::error::OdeError;
use crate::observe::{Control, Dense, Observer, Step};
use crate::state::{State, first_non_finite};

// Coefficients of Dormand & Prince (1980), as in Hairer's CDOPRI. Each is the correctly rounded
// quotient, exactly as Fortran's `p.D0/q.D0`.
const C2: f64 = 0.2;
const C3: f64 = 0.3;
const C4: f64 = 0.8;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 0.2;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense output of order 4 (Shampine 1986), Hairer's CONTD5.
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Consecutive non-finite error estimates tolerated (each cuts the step by 5) before the solve
/// fails with [`OdeError::NonFiniteErrorNorm`]. Our choice; Hairer's code has no such guard.
const MAX_NON_FINITE_ATTEMPTS: u32 = 10;

/// Relative and absolute tolerances: one value for all components (Hairer's ITOL = 0) or one
/// per component (ITOL = 1).
#[derive(Debug, Clone, PartialEq)]
pub enum Tolerance {
    /// The same tolerance for every component.
    Scalar(f64),
    /// One tolerance per component.
    PerComponent(Vec<f64>),
}

impl Tolerance {
    #[inline(always)]
    pub(crate) fn at(&self, i: usize) -> f64 {
        match self {
            Tolerance::Scalar(v) => *v,
            Tolerance::PerComponent(v) => v[i],
        }
    }

    pub(crate) fn check(&self, name: &'static str, dim: usize) -> Result<(), OdeError> {
        let values: &[f64] = match self {
            Tolerance::Scalar(v) => std::slice::from_ref(v),
            Tolerance::PerComponent(v) => {
                if v.len() != dim {
                    return Err(OdeError::DimensionMismatch {
                        what: name,
                        expected: dim,
                        got: v.len(),
                    });
                }
                v
            }
        };
        for &v in values {
            if !(v.is_finite() && v >= 0.0) {
                return Err(OdeError::InvalidOption {
                    name,
                    value: v,
                    reason: "must be finite and >= 0",
                });
            }
        }
        Ok(())
    }
}

/// What the stiffness test does when it fires (HW II §IV.2: h·λ > 3.25 on 15 tested steps).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StiffnessMode {
    /// Never test.
    Off,
    /// Stop with [`OdeError::Stiff`], as Hairer's code does with IPRINT ≤ 0 (SciPy's setting).
    Stop,
    /// Record the event in [`Stats`] and continue, as Hairer's code does with IPRINT > 0.
    Warn,
}

/// Options of [`Dopri5`]. The defaults are Hairer's.
#[derive(Debug, Clone, PartialEq)]
pub struct Dopri5Options {
    /// Relative tolerance (default 1e-6).
    pub rtol: Tolerance,
    /// Absolute tolerance (default 1e-6).
    pub atol: Tolerance,
    /// First step; `None` uses Hairer's HINIT heuristic (one extra right-hand-side call).
    pub h0: Option<f64>,
    /// Largest step; `None` means |t_end − t0| (Hairer's default).
    pub max_step: Option<f64>,
    /// Largest number of step attempts (Hairer's NMAX, default 100 000).
    pub max_steps: u64,
    /// Safety factor (default 0.9).
    pub safety: f64,
    /// Lower bound of h_new / h (Hairer's FAC1, default 0.2).
    pub fac1: f64,
    /// Upper bound of h_new / h (Hairer's FAC2, default 10).
    pub fac2: f64,
    /// Lund stabilisation exponent β (default 0.04). Unlike Hairer's WORK(5), where 0 means
    /// "default", here the value is used as given: 0 switches the stabilisation off.
    pub beta: f64,
    /// Rounding unit (default 2.3e-16, Hairer's UROUND).
    pub uround: f64,
    /// Stiffness test behaviour (default [`StiffnessMode::Stop`], Hairer's with IPRINT ≤ 0).
    pub stiffness: StiffnessMode,
    /// Test for stiffness every this many accepted steps (Hairer's NSTIFF, default 1000).
    pub stiffness_every: u64,
}

impl Default for Dopri5Options {
    fn default() -> Self {
        Self {
            rtol: Tolerance::Scalar(1e-6),
            atol: Tolerance::Scalar(1e-6),
            h0: None,
            max_step: None,
            max_steps: 100_000,
            safety: 0.9,
            fac1: 0.2,
            fac2: 10.0,
            beta: 0.04,
            uround: 2.3e-16,
            stiffness: StiffnessMode::Stop,
            stiffness_every: 1000,
        }
    }
}

impl Dopri5Options {
    /// Options with `rtol = atol = tol` and Hairer's defaults otherwise.
    pub fn with_tolerance(tol: f64) -> Self {
        Self { rtol: Tolerance::Scalar(tol), atol: Tolerance::Scalar(tol), ..Self::default() }
    }

    /// Checks every option against its valid range; `dim` is the state dimension.
    pub fn validate(&self, dim: usize) -> Result<(), OdeError> {
        self.rtol.check("rtol", dim)?;
        self.atol.check("atol", dim)?;
        for i in 0..dim {
            let (r, a) = (self.rtol.at(i), self.atol.at(i));
            if r <= 0.0 && a <= 0.0 {
                return Err(OdeError::InvalidOption {
                    name: "atol",
                    value: a,
                    reason: "rtol and atol must not both be zero",
                });
            }
        }
        let bad = |name, value, reason| Err(OdeError::InvalidOption { name, value, reason });
        if let Some(h0) = self.h0
            && !(h0.is_finite() && h0 != 0.0)
        {
            return bad("h0", h0, "must be finite and non-zero");
        }
        if let Some(hm) = self.max_step
            && !(hm.is_finite() && hm > 0.0)
        {
            return bad("max_step", hm, "must be finite and > 0");
        }
        if self.max_steps == 0 {
            return bad("max_steps", 0.0, "must be >= 1");
        }
        if !(self.safety > 1e-4 && self.safety < 1.0) {
            return bad("safety", self.safety, "must lie in (1e-4, 1)");
        }
        if !(self.fac1 > 0.0 && self.fac1 <= 1.0) {
            return bad("fac1", self.fac1, "must lie in (0, 1]");
        }
        if !(self.fac2 >= 1.0 && self.fac2.is_finite()) {
            return bad("fac2", self.fac2, "must be finite and >= 1");
        }
        if !(0.0..=0.2).contains(&self.beta) {
            return bad("beta", self.beta, "must lie in [0, 0.2]");
        }
        if !(self.uround > 1e-35 && self.uround < 1.0) {
            return bad("uround", self.uround, "must lie in (1e-35, 1)");
        }
        if self.stiffness != StiffnessMode::Off && self.stiffness_every == 0 {
            return bad("stiffness_every", 0.0, "must be >= 1 unless the test is off");
        }
        Ok(())
    }
}

/// Solver statistics, with Hairer's conventions.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Stats {
    /// Hairer's NFCN: 2 at the start (the initial derivative and the HINIT probe, counted even
    /// when `h0` is given), then 6 per attempted step.
    pub nfcn: u64,
    /// Right-hand-side calls actually made. Equals `nfcn` when HINIT runs, `nfcn − 1` when `h0`
    /// is given.
    pub rhs_evals: u64,
    /// Hairer's NSTEP: all attempted steps.
    pub nstep: u64,
    /// Hairer's NACCPT: accepted steps.
    pub naccpt: u64,
    /// Hairer's NREJCT: rejected steps, not counting rejections before the first accepted step.
    pub nrejct: u64,
    /// The step size predicted for the next step (Hairer's WORK(7) on return).
    pub h_next: f64,
    /// Times the stiffness test fired 15 times in a row in warn mode.
    pub stiffness_warnings: u64,
    /// Time of the first such warning.
    pub first_stiff_t: Option<f64>,
}

/// How an integration ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// The time the state refers to.
    pub t: f64,
    /// `true` when `t_end` was reached; `false` when an observer stopped the solve.
    pub reached_end: bool,
    /// Statistics of the solve.
    pub stats: Stats,
}

/// The integrator and its workspace. Build it once per state shape and reuse it for any number
/// of solves: a solve never allocates.
#[derive(Debug, Clone)]
pub struct Dopri5<S: State> {
    options: Dopri5Options,
    y: S,
    y1: S,
    ysti: S,
    k1: S,
    k2: S,
    k3: S,
    k4: S,
    k5: S,
    k6: S,
    k7: S,
    dense: Dense<S>,
    stats: Stats,
}

/// A right-hand side y' = f(t, y). Any `FnMut(f64, &S, &mut S)` is one.
pub trait OdeSystem<S> {
    /// Writes f(t, y) into `dydt`.
    fn rhs(&mut self, t: f64, y: &S, dydt: &mut S);
}

impl<S, F: FnMut(f64, &S, &mut S)> OdeSystem<S> for F {
    #[inline(always)]
    fn rhs(&mut self, t: f64, y: &S, dydt: &mut S) {
        self(t, y, dydt)
    }
}

impl<S: State> Dopri5<S> {
    /// Builds a solver for states shaped like `template` (its values are not used).
    pub fn new(options: Dopri5Options, template: &S) -> Result<Self, OdeError> {
        options.validate(template.dim())?;
        let z = template.clone();
        Ok(Self {
            options,
            y: z.clone(),
            y1: z.clone(),
            ysti: z.clone(),
            k1: z.clone(),
            k2: z.clone(),
            k3: z.clone(),
            k4: z.clone(),
            k5: z.clone(),
            k6: z.clone(),
            k7: z.clone(),
            dense: Dense::new(&z),
            stats: Stats::default(),
        })
    }

    /// The options in force.
    pub fn options(&self) -> &Dopri5Options {
        &self.options
    }

    /// Statistics of the last solve (also after it failed).
    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// Integrates from `(t0, y)` to `t_end` (forward or backward) and leaves the final state in
    /// `y`. On an error `y` holds the last accepted state.
    pub fn integrate<F: OdeSystem<S>>(
        &mut self,
        system: &mut F,
        t0: f64,
        y: &mut S,
        t_end: f64,
    ) -> Result<Outcome, OdeError> {
        self.solve(system, t0, y, t_end, &mut ())
    }

    /// Integrates like [`Dopri5::integrate`] and shows every accepted step to `observer`, which
    /// may stop the solve (at the end of a step, or at a time inside it).
    pub fn solve<F: OdeSystem<S>, O: Observer<S>>(
        &mut self,
        system: &mut F,
        t0: f64,
        y: &mut S,
        t_end: f64,
        observer: &mut O,
    ) -> Result<Outcome, OdeError> {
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
        self.stats = Stats::default();
        self.y.copy_from_state(y);
        let want_dense = observer.wants_dense();
        if let Control::Stop | Control::StopAt(_) = observer.start(t0, &self.y) {
            return Ok(Outcome { t: t0, reached_end: false, stats: self.stats });
        }
        if t_end == t0 {
            return Ok(Outcome { t: t0, reached_end: true, stats: self.stats });
        }

        let o = &self.options;
        let (safe, beta, uround, nmax) = (o.safety, o.beta, o.uround, o.max_steps);
        let expo1 = 0.2 - beta * 0.75;
        let facc1 = 1.0 / o.fac1;
        let facc2 = 1.0 / o.fac2;
        let posneg = if t_end - t0 >= 0.0 { 1.0 } else { -1.0 };
        let hmax = match o.max_step {
            Some(hm) => hm.abs(),
            None => (t_end - t0).abs(),
        };
        let stiff_mode = o.stiffness;
        let nstiff = o.stiffness_every;

        system.rhs(t0, &self.y, &mut self.k1);
        self.stats.rhs_evals = 1;
        if let Some((index, value)) = first_non_finite(self.k1.as_slice()) {
            return Err(OdeError::NonFiniteDerivative { t: t0, index, value });
        }
        let mut h = match self.options.h0 {
            Some(h0) => posneg * h0.abs(),
            None => {
                self.stats.rhs_evals += 1;
                self.hinit(system, t0, posneg, hmax)
            }
        };
        self.stats.nfcn = 2;

        let mut x = t0;
        let mut facold: f64 = 1.0e-4;
        let mut last = false;
        let mut reject = false;
        let mut hlamb = 0.0;
        let mut iasti = 0u32;
        let mut nonsti = 0u32;
        let mut non_finite = 0u32;

        loop {
            if self.stats.nstep > nmax {
                y.copy_from_state(&self.y);
                return Err(OdeError::TooManySteps { max_steps: nmax, t: x });
            }
            if 0.1 * h.abs() <= x.abs() * uround {
                y.copy_from_state(&self.y);
                return Err(OdeError::StepSizeTooSmall { t: x, h });
            }
            if (x + 1.01 * h - t_end) * posneg > 0.0 {
                h = t_end - x;
                last = true;
            }
            self.stats.nstep += 1;
            let xph = self.stages(system, x, h);
            self.stats.nfcn += 6;
            self.stats.rhs_evals += 6;
            let err = self.error_norm(h);

            let y1_finite = first_non_finite(self.y1.as_slice()).is_none();
            if !(err.is_finite() && y1_finite) {
                // Our guard (Hairer has none): cut the step as far as a rejection may and retry.
                non_finite += 1;
                if non_finite >= MAX_NON_FINITE_ATTEMPTS {
                    y.copy_from_state(&self.y);
                    return Err(OdeError::NonFiniteErrorNorm { t: x, h, attempts: non_finite });
                }
                h /= facc1;
                reject = true;
                last = false;
                if self.stats.naccpt >= 1 {
                    self.stats.nrejct += 1;
                }
                continue;
            }
            non_finite = 0;

            let fac11 = err.powf(expo1);
            // Lund stabilisation.
            let mut fac = fac11 / facold.powf(beta);
            fac = facc2.max(facc1.min(fac / safe));
            let mut hnew = h / fac;
            if err <= 1.0 {
                // Step accepted.
                facold = err.max(1.0e-4);
                self.stats.naccpt += 1;
                if stiff_mode != StiffnessMode::Off
                    && (self.stats.naccpt.is_multiple_of(nstiff) || iasti > 0)
                {
                    let (stnum, stden) = self.stiffness_sums();
                    if stden > 0.0 {
                        hlamb = h * (stnum / stden).sqrt();
                    }
                    if hlamb > 3.25 {
                        nonsti = 0;
                        iasti += 1;
                        if iasti == 15 {
                            match stiff_mode {
                                StiffnessMode::Stop => {
                                    y.copy_from_state(&self.y);
                                    return Err(OdeError::Stiff { t: x, h_lambda: hlamb });
                                }
                                _ => {
                                    self.stats.stiffness_warnings += 1;
                                    self.stats.first_stiff_t.get_or_insert(x);
                                }
                            }
                        }
                    } else {
                        nonsti += 1;
                        if nonsti == 6 {
                            iasti = 0;
                        }
                    }
                }
                // FSAL: the new derivative is k7; the new state is y1.
                std::mem::swap(&mut self.k1, &mut self.k7);
                std::mem::swap(&mut self.y, &mut self.y1);
                let xold = x;
                x = xph;
                if want_dense {
                    self.fill_dense(xold, h);
                }
                let step = Step {
                    t_old: xold,
                    t: x,
                    y: Some(&self.y),
                    dense: if want_dense { Some(&self.dense) } else { None },
                    naccpt: self.stats.naccpt,
                };
                match observer.step(&step) {
                    Control::Continue => {}
                    Control::Stop => {
                        y.copy_from_state(&self.y);
                        self.stats.h_next = hnew;
                        return Ok(Outcome { t: x, reached_end: false, stats: self.stats });
                    }
                    Control::StopAt(ts) => {
                        if !want_dense {
                            self.fill_dense(xold, h);
                        }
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
                        return Ok(Outcome { t: ts, reached_end: false, stats: self.stats });
                    }
                }
                if last {
                    y.copy_from_state(&self.y);
                    self.stats.h_next = hnew;
                    return Ok(Outcome { t: x, reached_end: true, stats: self.stats });
                }
                if hnew.abs() > hmax {
                    hnew = posneg * hmax;
                }
                if reject {
                    hnew = posneg * hnew.abs().min(h.abs());
                }
                reject = false;
            } else {
                // Step rejected: no Lund term.
                hnew = h / facc1.min(fac11 / safe);
                reject = true;
                if self.stats.naccpt >= 1 {
                    self.stats.nrejct += 1;
                }
                last = false;
            }
            h = hnew;
        }
    }

    /// Hairer's HINIT (HNW I §II.4): a starting step from one explicit Euler probe.
    /// Its norms are weighted Euclidean norms, not RMS norms.
    fn hinit<F: OdeSystem<S>>(&mut self, system: &mut F, x: f64, posneg: f64, hmax: f64) -> f64 {
        const IORD: f64 = 5.0;
        let (rtol, atol) = (&self.options.rtol, &self.options.atol);
        let y = self.y.as_slice();
        let f0 = self.k1.as_slice();
        let mut dnf = 0.0;
        let mut dny = 0.0;
        for i in 0..y.len() {
            let sk = atol.at(i) + rtol.at(i) * y[i].abs();
            let a = f0[i] / sk;
            let b = y[i] / sk;
            dnf += a * a;
            dny += b * b;
        }
        let mut h =
            if dnf <= 1.0e-10 || dny <= 1.0e-10 { 1.0e-6 } else { (dny / dnf).sqrt() * 0.01 };
        h = h.min(hmax);
        h = h.abs() * posneg;
        {
            let y1 = self.y1.as_mut_slice();
            for i in 0..y.len() {
                y1[i] = y[i] + h * f0[i];
            }
        }
        system.rhs(x + h, &self.y1, &mut self.k2);
        let y = self.y.as_slice();
        let f0 = self.k1.as_slice();
        let f1 = self.k2.as_slice();
        let mut der2 = 0.0;
        for i in 0..y.len() {
            let sk = atol.at(i) + rtol.at(i) * y[i].abs();
            let a = (f1[i] - f0[i]) / sk;
            der2 += a * a;
        }
        der2 = der2.sqrt() / h;
        let der12 = der2.abs().max(dnf.sqrt());
        let h1 = if der12 <= 1.0e-15 {
            1.0e-6_f64.max(h.abs() * 1.0e-3)
        } else {
            (0.01 / der12).powf(1.0 / IORD)
        };
        let h = (100.0 * h.abs()).min(h1).min(hmax);
        h * posneg
    }

    /// The six new stages of one attempt, in Hairer's operation order. Leaves the 5th-order
    /// solution in `y1`, f(x+h, y1) in `k7` and returns x + h.
    #[inline(always)]
    fn stages<F: OdeSystem<S>>(&mut self, system: &mut F, x: f64, h: f64) -> f64 {
        let n = self.y.dim();
        {
            let (y, k1, y1) = (
                &self.y.as_slice()[..n],
                &self.k1.as_slice()[..n],
                &mut self.y1.as_mut_slice()[..n],
            );
            for i in 0..n {
                y1[i] = y[i] + h * A21 * k1[i];
            }
        }
        system.rhs(x + C2 * h, &self.y1, &mut self.k2);
        {
            let (y, k1, k2) =
                (&self.y.as_slice()[..n], &self.k1.as_slice()[..n], &self.k2.as_slice()[..n]);
            let y1 = &mut self.y1.as_mut_slice()[..n];
            for i in 0..n {
                y1[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
            }
        }
        system.rhs(x + C3 * h, &self.y1, &mut self.k3);
        {
            let (y, k1, k2, k3) = (
                &self.y.as_slice()[..n],
                &self.k1.as_slice()[..n],
                &self.k2.as_slice()[..n],
                &self.k3.as_slice()[..n],
            );
            let y1 = &mut self.y1.as_mut_slice()[..n];
            for i in 0..n {
                y1[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
            }
        }
        system.rhs(x + C4 * h, &self.y1, &mut self.k4);
        {
            let (y, k1, k2, k3, k4) = (
                &self.y.as_slice()[..n],
                &self.k1.as_slice()[..n],
                &self.k2.as_slice()[..n],
                &self.k3.as_slice()[..n],
                &self.k4.as_slice()[..n],
            );
            let y1 = &mut self.y1.as_mut_slice()[..n];
            for i in 0..n {
                y1[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
            }
        }
        system.rhs(x + C5 * h, &self.y1, &mut self.k5);
        {
            let (y, k1, k2, k3, k4, k5) = (
                &self.y.as_slice()[..n],
                &self.k1.as_slice()[..n],
                &self.k2.as_slice()[..n],
                &self.k3.as_slice()[..n],
                &self.k4.as_slice()[..n],
                &self.k5.as_slice()[..n],
            );
            let ysti = &mut self.ysti.as_mut_slice()[..n];
            for i in 0..n {
                ysti[i] = y[i]
                    + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
            }
        }
        let xph = x + h;
        system.rhs(xph, &self.ysti, &mut self.k6);
        {
            let (y, k1, k3, k4, k5, k6) = (
                &self.y.as_slice()[..n],
                &self.k1.as_slice()[..n],
                &self.k3.as_slice()[..n],
                &self.k4.as_slice()[..n],
                &self.k5.as_slice()[..n],
                &self.k6.as_slice()[..n],
            );
            let y1 = &mut self.y1.as_mut_slice()[..n];
            for i in 0..n {
                y1[i] = y[i]
                    + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
            }
        }
        system.rhs(xph, &self.y1, &mut self.k7);
        xph
    }

    /// The RMS error norm of the embedded estimate, scaled by atol + rtol·max(|y|, |y1|).
    #[inline(always)]
    fn error_norm(&self, h: f64) -> f64 {
        let n = self.y.dim();
        let (y, y1) = (&self.y.as_slice()[..n], &self.y1.as_slice()[..n]);
        let (k1, k3, k4, k5, k6, k7) = (
            &self.k1.as_slice()[..n],
            &self.k3.as_slice()[..n],
            &self.k4.as_slice()[..n],
            &self.k5.as_slice()[..n],
            &self.k6.as_slice()[..n],
            &self.k7.as_slice()[..n],
        );
        let e = |i: usize| {
            (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]) * h
        };
        let mut err = 0.0;
        match (&self.options.rtol, &self.options.atol) {
            (Tolerance::Scalar(rtol), Tolerance::Scalar(atol)) => {
                for i in 0..n {
                    let sk = atol + rtol * y[i].abs().max(y1[i].abs());
                    let q = e(i) / sk;
                    err += q * q;
                }
            }
            (rtol, atol) => {
                for i in 0..n {
                    let sk = atol.at(i) + rtol.at(i) * y[i].abs().max(y1[i].abs());
                    let q = e(i) / sk;
                    err += q * q;
                }
            }
        }
        (err / n as f64).sqrt()
    }

    /// Sums of Hairer's stiffness estimate: |k7 − k6|² and |y1 − ysti|² (before the FSAL swap).
    fn stiffness_sums(&self) -> (f64, f64) {
        let (k6, k7) = (self.k6.as_slice(), self.k7.as_slice());
        let (y1, ysti) = (self.y1.as_slice(), self.ysti.as_slice());
        let mut stnum = 0.0;
        let mut stden = 0.0;
        for i in 0..k6.len() {
            let a = k7[i] - k6[i];
            let b = y1[i] - ysti[i];
            stnum += a * a;
            stden += b * b;
        }
        (stnum, stden)
    }

    /// Hairer's CONTD5 coefficients of the step just accepted. Called after the FSAL swap, so
    /// the old state is in `y1`, the old derivative in `k7`, the new ones in `y` and `k1`.
    fn fill_dense(&mut self, xold: f64, h: f64) {
        let (yold, ynew) = (self.y1.as_slice(), self.y.as_slice());
        let (k1, k3, k4, k5, k6, k7) = (
            self.k7.as_slice(),
            self.k3.as_slice(),
            self.k4.as_slice(),
            self.k5.as_slice(),
            self.k6.as_slice(),
            self.k1.as_slice(),
        );
        let [c1, c2, c3, c4, c5] = &mut self.dense.cont;
        let (c1, c2, c3, c4, c5) = (
            c1.as_mut_slice(),
            c2.as_mut_slice(),
            c3.as_mut_slice(),
            c4.as_mut_slice(),
            c5.as_mut_slice(),
        );
        for i in 0..yold.len() {
            c5[i] =
                h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i]);
            let ydiff = ynew[i] - yold[i];
            let bspl = h * k1[i] - ydiff;
            c1[i] = yold[i];
            c2[i] = ydiff;
            c3[i] = bspl;
            c4[i] = -h * k7[i] + ydiff - bspl;
        }
        self.dense.t_old = xold;
        self.dense.h = h;
    }
}
