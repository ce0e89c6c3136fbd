//! Watching a solve: accepted steps, dense output, output at requested times, events.
//!
//! An [`Observer`] sees every accepted step (Hairer's SOLOUT) and may stop the solve. Dense
//! output never changes the step sequence: it only reads the coefficients of the step just taken.

// Times are compared exactly on purpose: a step ends exactly at t_end, and an output or event
// time equal to a step end takes the step's own state.
#![allow(clippy::float_cmp)]

use crate::error::OdeError;
use crate::state::State;

/// What an observer wants after a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Control {
    /// Go on.
    Continue,
    /// Stop at the end of this step.
    Stop,
    /// Stop at this time inside the step; the state there comes from dense output.
    StopAt(f64),
}

/// Which interpolant a [`Dense`] holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum DenseKind {
    /// Hairer's CONTD5 (DOPRI5): degree 4 in θ = (t − t_old)/h.
    Contd5,
    /// Hairer's CONTR5 (RADAU5): the collocation polynomial of degree 3 in s = (t − t_end)/h,
    /// with its nodes c1 − 1 and c2 − 1.
    Contr5 { c1m1: f64, c2m1: f64 },
}

/// The continuous extension of one accepted step, with no extra right-hand-side calls:
/// Hairer's CONTD5 for [`crate::Dopri5`] (a polynomial of degree 4 in θ = (t − t_old)/h), or
/// his CONTR5 for [`crate::Radau5`] (the collocation polynomial of degree 3 through the step's
/// start and its three Radau nodes).
#[derive(Debug, Clone)]
pub struct Dense<S> {
    pub(crate) cont: [S; 5],
    pub(crate) t_old: f64,
    pub(crate) h: f64,
    pub(crate) kind: DenseKind,
}

impl<S: State> Dense<S> {
    pub(crate) fn new(template: &S) -> Self {
        Self {
            cont: std::array::from_fn(|_| template.clone()),
            t_old: 0.0,
            h: 0.0,
            kind: DenseKind::Contd5,
        }
    }

    /// RADAU5's CONTR5 polynomial: `cont[0]` is the state at the step's end, `cont[1..4]` the
    /// divided differences of the collocation polynomial (`cont[4]` is unused).
    pub(crate) fn new_contr5(template: &S, c1m1: f64, c2m1: f64) -> Self {
        Self { kind: DenseKind::Contr5 { c1m1, c2m1 }, ..Self::new(template) }
    }

    /// Writes the interpolated state at `t` into `out`. Meant for `t` inside the step; outside
    /// it extrapolates. A runtime-sized `out` of another length gets the common prefix.
    #[inline]
    pub fn eval_into(&self, t: f64, out: &mut S) {
        if let DenseKind::Contr5 { c1m1, c2m1 } = self.kind {
            // CONTR5: s = (x − XSOL)/HSOL with XSOL = t_old + h, the step's end.
            let s = (t - (self.t_old + self.h)) / self.h;
            let [c0, c1, c2, c3, _] = &self.cont;
            let (c0, c1, c2, c3) = (c0.as_slice(), c1.as_slice(), c2.as_slice(), c3.as_slice());
            let out = out.as_mut_slice();
            let n = out.len().min(c0.len());
            for i in 0..n {
                out[i] = c0[i] + s * (c1[i] + (s - c2m1) * (c2[i] + (s - c1m1) * c3[i]));
            }
            return;
        }
        let theta = (t - self.t_old) / self.h;
        let theta1 = 1.0 - theta;
        let [c1, c2, c3, c4, c5] = &self.cont;
        let (c1, c2, c3, c4, c5) =
            (c1.as_slice(), c2.as_slice(), c3.as_slice(), c4.as_slice(), c5.as_slice());
        let out = out.as_mut_slice();
        let n = out.len().min(c1.len());
        for i in 0..n {
            out[i] = c1[i] + theta * (c2[i] + theta1 * (c3[i] + theta * (c4[i] + theta1 * c5[i])));
        }
    }

    /// Start time of the step.
    pub fn t_old(&self) -> f64 {
        self.t_old
    }

    /// Signed length of the step.
    pub fn h(&self) -> f64 {
        self.h
    }
}

/// One accepted step, as an observer sees it.
#[derive(Debug)]
pub struct Step<'a, S> {
    /// Start of the step.
    pub t_old: f64,
    /// End of the interval the observer should cover (the end of the step, or an earlier stop
    /// time chosen by another observer).
    pub t: f64,
    /// The state at `t` when `t` is the end of the step; `None` when `t` is an earlier stop time.
    pub y: Option<&'a S>,
    /// Dense output over the step, present when the observer asked for it.
    pub dense: Option<&'a Dense<S>>,
    /// Accepted steps so far, this one included.
    pub naccpt: u64,
}

impl<S: State> Step<'_, S> {
    /// The state at `t` in `[t_old, self.t]`: the step's end state when `t` is its end,
    /// dense output otherwise. Returns `false` (and writes nothing) when no dense output is
    /// available and `t` is not the end of the step.
    pub fn state_at(&self, t: f64, out: &mut S) -> bool {
        match (self.y, self.dense) {
            (Some(y), _) if t == self.t => {
                out.copy_from_state(y);
                true
            }
            (_, Some(d)) => {
                d.eval_into(t, out);
                true
            }
            _ => false,
        }
    }
}

/// Sees every accepted step of a solve (Hairer's SOLOUT).
pub trait Observer<S> {
    /// Whether this observer reads dense output (costs about 5n flops per accepted step).
    fn wants_dense(&self) -> bool {
        false
    }
    /// Called once with the initial point, before the first step.
    fn start(&mut self, _t0: f64, _y0: &S) -> Control {
        Control::Continue
    }
    /// Called after every accepted step.
    fn step(&mut self, step: &Step<'_, S>) -> Control;
}

/// Observes nothing.
impl<S> Observer<S> for () {
    fn step(&mut self, _step: &Step<'_, S>) -> Control {
        Control::Continue
    }
}

/// A borrowed observer observes like the observer itself.
impl<S, O: Observer<S> + ?Sized> Observer<S> for &mut O {
    fn wants_dense(&self) -> bool {
        (**self).wants_dense()
    }
    fn start(&mut self, t0: f64, y0: &S) -> Control {
        (**self).start(t0, y0)
    }
    fn step(&mut self, step: &Step<'_, S>) -> Control {
        (**self).step(step)
    }
}

/// Two observers side by side. When the first stops inside a step, the second sees the step
/// only up to that time; the earlier of two stop times wins.
impl<S: State, A: Observer<S>, B: Observer<S>> Observer<S> for (A, B) {
    fn wants_dense(&self) -> bool {
        self.0.wants_dense() || self.1.wants_dense()
    }
    fn start(&mut self, t0: f64, y0: &S) -> Control {
        match self.0.start(t0, y0) {
            Control::Continue => self.1.start(t0, y0),
            stop => {
                self.1.start(t0, y0);
                stop
            }
        }
    }
    fn step(&mut self, step: &Step<'_, S>) -> Control {
        let first = self.0.step(step);
        let second = match first {
            Control::StopAt(ts) if ts != step.t => {
                let truncated = Step { t: ts, y: None, ..*step };
                self.1.step(&truncated)
            }
            _ => self.1.step(step),
        };
        let dir = if step.t >= step.t_old { 1.0 } else { -1.0 };
        let at = |c: Control| match c {
            Control::Continue => None,
            Control::Stop => Some(step.t),
            Control::StopAt(t) => Some(t),
        };
        match (at(first), at(second)) {
            (None, None) => Control::Continue,
            (Some(a), None) | (None, Some(a)) => Control::StopAt(a),
            (Some(a), Some(b)) => Control::StopAt(if (a - b) * dir <= 0.0 { a } else { b }),
        }
    }
}

/// Output at requested times, by dense output (Hairer's IOUT = 2 driver pattern). Times must
/// be ordered in the direction of integration; those outside the solve's span are never emitted.
#[derive(Debug)]
pub struct OutputAt<'a, S, F> {
    times: &'a [f64],
    next: usize,
    dir: f64,
    scratch: S,
    emit: F,
}

impl<'a, S: State, F: FnMut(f64, &S)> OutputAt<'a, S, F> {
    /// Emits `emit(t, y(t))` for each `t` in `times` (ordered in the direction `forward`).
    pub fn new(times: &'a [f64], forward: bool, template: &S, emit: F) -> Result<Self, OdeError> {
        let dir = if forward { 1.0 } else { -1.0 };
        for (i, &t) in times.iter().enumerate() {
            if !t.is_finite() {
                return Err(OdeError::InvalidOption {
                    name: "output time",
                    value: t,
                    reason: "must be finite",
                });
            }
            if i > 0 && (t - times[i - 1]) * dir < 0.0 {
                return Err(OdeError::InvalidOption {
                    name: "output time",
                    value: t,
                    reason: "times must be ordered in the direction of integration",
                });
            }
        }
        Ok(Self { times, next: 0, dir, scratch: template.clone(), emit })
    }

    /// How many times have been emitted.
    pub fn emitted(&self) -> usize {
        self.next
    }
}

impl<S: State, F: FnMut(f64, &S)> Observer<S> for OutputAt<'_, S, F> {
    fn wants_dense(&self) -> bool {
        true
    }
    fn start(&mut self, t0: f64, y0: &S) -> Control {
        self.next = 0;
        // Times before the start are skipped; times at the start get the initial state.
        while self.next < self.times.len() && (self.times[self.next] - t0) * self.dir <= 0.0 {
            if self.times[self.next] == t0 {
                (self.emit)(t0, y0);
            }
            self.next += 1;
        }
        Control::Continue
    }
    fn step(&mut self, step: &Step<'_, S>) -> Control {
        while self.next < self.times.len() && (self.times[self.next] - step.t) * self.dir <= 0.0 {
            let t = self.times[self.next];
            if step.state_at(t, &mut self.scratch) {
                (self.emit)(t, &self.scratch);
            }
            self.next += 1;
        }
        Control::Continue
    }
}

/// Which sign changes of an event function count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// From negative to zero or positive.
    Rising,
    /// From positive to zero or negative.
    Falling,
    /// Either.
    Either,
}

impl Direction {
    fn crosses(self, g0: f64, g1: f64) -> bool {
        let rising = g0 < 0.0 && g1 >= 0.0;
        let falling = g0 > 0.0 && g1 <= 0.0;
        match self {
            Direction::Rising => rising,
            Direction::Falling => falling,
            Direction::Either => rising || falling,
        }
    }
}

/// What to do when an event is found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventAction {
    /// Stop the solve at the event.
    Stop,
    /// Note it and go on.
    Continue,
}

/// `K` event functions g_k(t, y) and what happens at their zeros.
pub trait EventFunctions<S, const K: usize> {
    /// Writes g_k(t, y) for every k.
    fn eval(&mut self, t: f64, y: &S, g: &mut [f64; K]);
    /// Called at each located event, in time order: `index` is k, `t` the event time.
    fn on_event(&mut self, index: usize, t: f64, y: &S) -> EventAction;
}

/// Locates sign changes of event functions on the dense output, by the Illinois variant of
/// regula falsi, to within `tol` in t.
///
/// The reported time is the end of the final bracket that lies past the crossing, so g there
/// already has its new sign (or is zero) and the true zero lies within `tol` before it.
#[derive(Debug)]
pub struct EventLocator<S, E, const K: usize> {
    functions: E,
    directions: [Direction; K],
    tol: f64,
    g_lo: [f64; K],
    g_hi: [f64; K],
    g_tmp: [f64; K],
    scratch: S,
    /// Events found so far.
    count: u64,
}

impl<S: State, E: EventFunctions<S, K>, const K: usize> EventLocator<S, E, K> {
    /// Watches `functions` for the sign changes in `directions`, located to `tol` (> 0).
    pub fn new(
        functions: E,
        directions: [Direction; K],
        tol: f64,
        template: &S,
    ) -> Result<Self, OdeError> {
        if !(tol.is_finite() && tol > 0.0) {
            return Err(OdeError::InvalidOption {
                name: "event tol",
                value: tol,
                reason: "must be finite and > 0",
            });
        }
        Ok(Self {
            functions,
            directions,
            tol,
            g_lo: [0.0; K],
            g_hi: [0.0; K],
            g_tmp: [0.0; K],
            scratch: template.clone(),
            count: 0,
        })
    }

    /// The event functions (and whatever they recorded).
    pub fn functions(&self) -> &E {
        &self.functions
    }

    /// Consumes the locator, returning the event functions.
    pub fn into_functions(self) -> E {
        self.functions
    }

    /// Number of events found.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Illinois root finding of g_k on [a, b] (g_k(a) = ga, g_k(b) = gb of opposite sign);
    /// returns the bracket end past the crossing.
    fn locate(&mut self, k: usize, dense: &Dense<S>, a: f64, ga: f64, b: f64, gb: f64) -> f64 {
        let (mut a, mut ga, mut b, mut gb) = (a, ga, b, gb);
        let mut side = 0i8;
        for _ in 0..200 {
            if (b - a).abs() <= self.tol {
                break;
            }
            let mut c = (a * gb - b * ga) / (gb - ga);
            if !(c.is_finite()) || (c - a) * (c - b) >= 0.0 {
                c = 0.5 * (a + b);
            }
            dense.eval_into(c, &mut self.scratch);
            self.functions.eval(c, &self.scratch, &mut self.g_tmp);
            let gc = self.g_tmp[k];
            if gc == 0.0 || (gc > 0.0) != (ga > 0.0) {
                // c is on b's side (past the crossing).
                b = c;
                gb = gc;
                if side == 1 {
                    ga *= 0.5;
                }
                side = 1;
                if gc == 0.0 {
                    break;
                }
            } else {
                a = c;
                ga = gc;
                if side == -1 {
                    gb *= 0.5;
                }
                side = -1;
            }
        }
        b
    }
}

impl<S: State, E: EventFunctions<S, K>, const K: usize> Observer<S> for EventLocator<S, E, K> {
    fn wants_dense(&self) -> bool {
        true
    }
    fn start(&mut self, t0: f64, y0: &S) -> Control {
        self.functions.eval(t0, y0, &mut self.g_lo);
        Control::Continue
    }
    fn step(&mut self, step: &Step<'_, S>) -> Control {
        let Some(dense) = step.dense else { return Control::Continue };
        let dir = if step.t >= step.t_old { 1.0 } else { -1.0 };
        if !step.state_at(step.t, &mut self.scratch) {
            return Control::Continue;
        }
        self.functions.eval(step.t, &self.scratch, &mut self.g_hi);
        let mut t_lo = step.t_old;
        loop {
            // The earliest crossing among all functions in (t_lo, step.t].
            let mut best: Option<(usize, f64)> = None;
            for k in 0..K {
                if self.directions[k].crosses(self.g_lo[k], self.g_hi[k]) {
                    let (glo, ghi) = (self.g_lo[k], self.g_hi[k]);
                    let te = self.locate(k, dense, t_lo, glo, step.t, ghi);
                    if best.is_none_or(|(_, tb)| (te - tb) * dir < 0.0) {
                        best = Some((k, te));
                    }
                }
            }
            let Some((k, te)) = best else { break };
            self.count += 1;
            step.state_at(te, &mut self.scratch);
            let action = self.functions.on_event(k, te, &self.scratch);
            if action == EventAction::Stop {
                self.functions.eval(te, &self.scratch, &mut self.g_lo);
                return Control::StopAt(te);
            }
            // Continue past the event: restart the search from te.
            self.functions.eval(te, &self.scratch, &mut self.g_lo);
            t_lo = te;
            if te == step.t {
                break;
            }
        }
        self.g_lo = self.g_hi;
        Control::Continue
    }
}
