//! The paper's "Opt. value": for each goal, the least effort of an action that lands exactly on
//! the goal within the velocity bounds, by a sequential quadratic programming (SQP) method with
//! a damped-BFGS Hessian of the Lagrangian, an ℓ1 merit line search and an active set for the
//! bounds; many starts and continuation from neighbouring goals; each solution checked against
//! the KKT conditions. The mean over a goal grid is the Opt. value.

use nalgebra::{DMatrix, DVector};

use crate::error::ThrowError;
use crate::{STEPS, Thrower1d, Thrower2d};

/// A throw's landing point (mm) and effort with their derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation<const N: usize, const A: usize> {
    /// Landing point (mm).
    pub landing: [f64; N],
    /// ∂landing/∂action (rows: result components).
    pub jacobian: [[f64; A]; N],
    /// Effort.
    pub effort: f64,
    /// ∂effort/∂action.
    pub gradient: [f64; A],
}

/// A thrower seen by the optimiser.
pub trait Differentiable<const N: usize, const A: usize> {
    /// Landing point and effort with their derivatives.
    fn evaluate(&self, a: &[f64; A]) -> Result<Evaluation<N, A>, ThrowError>;
    /// The velocity bound.
    fn v_max(&self) -> f64;
    /// The step length (for the effort's Hessian).
    fn step_time(&self) -> f64;
}

impl Differentiable<1, 12> for Thrower1d {
    fn evaluate(&self, a: &[f64; 12]) -> Result<Evaluation<1, 12>, ThrowError> {
        let g = self.throw_with_gradient(a)?;
        Ok(Evaluation {
            landing: [g.throw.landing_mm[0]],
            jacobian: [g.landing[0]],
            effort: g.throw.effort,
            gradient: g.effort,
        })
    }
    fn v_max(&self) -> f64 {
        self.config().v_max
    }
    fn step_time(&self) -> f64 {
        self.config().step_time
    }
}

impl Differentiable<2, 18> for Thrower2d {
    fn evaluate(&self, a: &[f64; 18]) -> Result<Evaluation<2, 18>, ThrowError> {
        let g = self.throw_with_gradient(a)?;
        Ok(Evaluation {
            landing: g.throw.landing_mm,
            jacobian: g.landing,
            effort: g.throw.effort,
            gradient: g.effort,
        })
    }
    fn v_max(&self) -> f64 {
        self.config().v_max
    }
    fn step_time(&self) -> f64 {
        self.config().step_time
    }
}

/// Optimiser settings.
#[derive(Debug, Clone, PartialEq)]
pub struct OptimumConfig {
    /// Random starts per goal (besides the warm starts).
    pub random_starts: usize,
    /// Random starts are uniform in ±`start_fraction`·v_max.
    pub start_fraction: f64,
    /// SQP iterations per start.
    pub max_iter: usize,
    /// Required |landing − goal| (mm).
    pub constraint_tol_mm: f64,
    /// Required relative KKT stationarity: ‖∇f − Jᵀλ‖∞ ≤ tol·(1 + ‖∇f‖∞) on free components.
    pub kkt_tol: f64,
    /// Seed of the random starts.
    pub seed: u64,
}

impl Default for OptimumConfig {
    fn default() -> Self {
        Self {
            random_starts: 8,
            start_fraction: 0.5,
            max_iter: 300,
            constraint_tol_mm: 1e-6,
            kkt_tol: 1e-6,
            seed: 2024,
        }
    }
}

/// A verified minimum-effort throw for one goal.
#[derive(Debug, Clone, PartialEq)]
pub struct OptimalThrow<const N: usize, const A: usize> {
    /// The goal (mm).
    pub goal: [f64; N],
    /// The action.
    pub action: [f64; A],
    /// Its effort (the per-goal optimum).
    pub effort: f64,
    /// Lagrange multipliers of the landing constraints (effort per mm).
    pub multipliers: [f64; N],
    /// |landing − goal|∞ (mm).
    pub constraint_residual: f64,
    /// Relative KKT residual (stationarity on free components, sign conditions on active
    /// bounds).
    pub kkt_residual: f64,
    /// Components at a velocity bound.
    pub active_bounds: usize,
}

/// The Hessian of the effort, 2·DᵀD/T² per joint (D: the step-transition difference operator).
fn effort_hessian(a: usize, t: f64) -> DMatrix<f64> {
    let joints = a / STEPS;
    let mut h = DMatrix::zeros(a, a);
    let c = 2.0 / (t * t);
    for j in 0..joints {
        for k in 0..STEPS {
            let i = j * STEPS + k;
            h[(i, i)] = 2.0 * c;
            if k + 1 < STEPS {
                h[(i, i + 1)] = -c;
                h[(i + 1, i)] = -c;
            }
        }
    }
    h
}

struct Eval<const N: usize, const A: usize> {
    c: [f64; N],
    jac: [[f64; A]; N],
    f: f64,
    grad: [f64; A],
}

fn eval<const N: usize, const A: usize, T: Differentiable<N, A>>(
    t: &T,
    v: &[f64; A],
    goal: &[f64; N],
) -> Option<Eval<N, A>> {
    let e = t.evaluate(v).ok()?;
    let c = std::array::from_fn(|k| e.landing[k] - goal[k]);
    Some(Eval { c, jac: e.jacobian, f: e.effort, grad: e.gradient })
}

/// One SQP run from `start`. Returns the solution when it meets the tolerances.
fn sqp<const N: usize, const A: usize, T: Differentiable<N, A>>(
    t: &T,
    goal: &[f64; N],
    start: [f64; A],
    cfg: &OptimumConfig,
) -> Option<OptimalThrow<N, A>> {
    let vmax = t.v_max();
    let mut v = start.map(|x| x.clamp(-vmax, vmax));
    let mut b = effort_hessian(A, t.step_time());
    let mut e = eval(t, &v, goal)?;
    let mut rho: f64 = 1.0;
    for _ in 0..cfg.max_iter {
        // Active set: bound components the unconstrained step would push outward are fixed.
        let mut free = [true; A];
        let (step, lam) = loop {
            let idx: Vec<usize> = (0..A).filter(|&i| free[i]).collect();
            let nf = idx.len();
            let mut k = DMatrix::zeros(nf + N, nf + N);
            let mut rhs = DVector::zeros(nf + N);
            for (r, &i) in idx.iter().enumerate() {
                for (c, &j) in idx.iter().enumerate() {
                    k[(r, c)] = b[(i, j)];
                }
                for m in 0..N {
                    k[(r, nf + m)] = -e.jac[m][i];
                    k[(nf + m, r)] = e.jac[m][i];
                }
                rhs[r] = -e.grad[i];
            }
            for m in 0..N {
                rhs[nf + m] = -e.c[m];
            }
            let sol = k.lu().solve(&rhs)?;
            let mut step = [0.0; A];
            for (r, &i) in idx.iter().enumerate() {
                step[i] = sol[r];
            }
            let lam: [f64; N] = std::array::from_fn(|m| sol[nf + m]);
            // Fix components at a bound whose step leaves the box.
            let mut changed = false;
            for i in 0..A {
                if free[i] && ((v[i] >= vmax && step[i] > 0.0) || (v[i] <= -vmax && step[i] < 0.0))
                {
                    free[i] = false;
                    changed = true;
                }
            }
            if !changed {
                break (step, lam);
            }
        };
        // Merit line search: φ = f + ρ‖c‖₁.
        let cnorm: f64 = e.c.iter().map(|x| x.abs()).sum();
        rho = rho.max(2.0 * lam.iter().fold(0.0f64, |m, l| m.max(l.abs())));
        let phi0 = e.f + rho * cnorm;
        let dphi = (0..A).map(|i| e.grad[i] * step[i]).sum::<f64>() - rho * cnorm;
        let mut alpha = 1.0;
        let mut accepted = None;
        for _ in 0..40 {
            let trial: [f64; A] =
                std::array::from_fn(|i| (v[i] + alpha * step[i]).clamp(-vmax, vmax));
            if let Some(et) = eval(t, &trial, goal) {
                let phi = et.f + rho * et.c.iter().map(|x| x.abs()).sum::<f64>();
                if phi <= phi0 + 1e-4 * alpha * dphi.min(0.0) || alpha < 1e-10 {
                    accepted = Some((trial, et));
                    break;
                }
            }
            alpha *= 0.5;
        }
        let (vn, en) = accepted?;
        // Damped BFGS update of the Lagrangian Hessian (Powell).
        let s: [f64; A] = std::array::from_fn(|i| vn[i] - v[i]);
        let gl = |ev: &Eval<N, A>, i: usize| {
            ev.grad[i] - (0..N).map(|m| lam[m] * ev.jac[m][i]).sum::<f64>()
        };
        let y: [f64; A] = std::array::from_fn(|i| gl(&en, i) - gl(&e, i));
        let sv = DVector::from_column_slice(&s);
        let yv = DVector::from_column_slice(&y);
        let bs = &b * &sv;
        let sbs = sv.dot(&bs);
        let sy = sv.dot(&yv);
        if sbs > 1e-14 {
            let theta = if sy >= 0.2 * sbs { 1.0 } else { 0.8 * sbs / (sbs - sy) };
            let r = &yv * theta + &bs * (1.0 - theta);
            let sr = sv.dot(&r);
            if sr > 1e-14 {
                b = &b - &bs * bs.transpose() / sbs + &r * r.transpose() / sr;
            }
        }
        v = vn;
        e = en;
        // Convergence.
        let cres = e.c.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let (kkt, active) = kkt_residual(&v, &e, &lam, vmax);
        if cres <= cfg.constraint_tol_mm && kkt <= cfg.kkt_tol {
            return Some(OptimalThrow {
                goal: *goal,
                action: v,
                effort: e.f,
                multipliers: lam,
                constraint_residual: cres,
                kkt_residual: kkt,
                active_bounds: active,
            });
        }
    }
    None
}

/// Relative KKT residual and the number of active bounds. On free components ∇f − Jᵀλ = 0; at an
/// upper bound it must be ≤ 0, at a lower bound ≥ 0.
fn kkt_residual<const N: usize, const A: usize>(
    v: &[f64; A],
    e: &Eval<N, A>,
    lambda: &[f64; N],
    vmax: f64,
) -> (f64, usize) {
    let scale = 1.0 + e.grad.iter().fold(0.0f64, |m, g| m.max(g.abs()));
    let mut worst = 0.0f64;
    let mut active = 0;
    for i in 0..A {
        let g = e.grad[i] - (0..N).map(|m| lambda[m] * e.jac[m][i]).sum::<f64>();
        let viol = if v[i] >= vmax {
            active += 1;
            g.max(0.0)
        } else if v[i] <= -vmax {
            active += 1;
            (-g).max(0.0)
        } else {
            g.abs()
        };
        worst = worst.max(viol / scale);
    }
    (worst, active)
}

/// The least-effort throw for `goal`, from warm starts and `cfg.random_starts` random starts;
/// [`ThrowError::Unreachable`] when no start converges (an unreachable goal).
pub fn optimal_throw<const N: usize, const A: usize, T: Differentiable<N, A>>(
    t: &T,
    goal: &[f64; N],
    warm: &[[f64; A]],
    cfg: &OptimumConfig,
    start_index: u64,
) -> Result<OptimalThrow<N, A>, ThrowError> {
    if let Some(k) = goal.iter().position(|g| !g.is_finite()) {
        return Err(ThrowError::InvalidConfig {
            name: "goal",
            value: goal[k],
            reason: "must be finite",
        });
    }
    let mut rng = gfi_core::rng::stream(cfg.seed, "optimum-starts", start_index);
    let vmax = t.v_max();
    let mut best: Option<OptimalThrow<N, A>> = None;
    let randoms: Vec<[f64; A]> = (0..cfg.random_starts)
        .map(|_| {
            std::array::from_fn(|_| {
                gfi_core::rng::uniform(&mut rng, -1.0, 1.0) * cfg.start_fraction * vmax
            })
        })
        .collect();
    for s in warm.iter().chain(&randoms) {
        if let Some(sol) = sqp(t, goal, *s, cfg)
            && best.as_ref().is_none_or(|b| sol.effort < b.effort)
        {
            best = Some(sol);
        }
    }
    best.ok_or(ThrowError::Unreachable { goal: goal.to_vec(), starts: warm.len() + randoms.len() })
}

fn optional<T>(r: Result<T, ThrowError>) -> Result<Option<T>, ThrowError> {
    match r {
        Ok(v) => Ok(Some(v)),
        Err(ThrowError::Unreachable { .. }) => Ok(None),
        Err(e) => Err(e),
    }
}

/// Per-goal optima over `goals` (`None` where a goal is unreachable) with continuation: a forward and a backward sweep, each goal
/// warm-started from its neighbour's solution; the lower effort of the two is kept.
pub fn optimum_curve<const N: usize, const A: usize, T: Differentiable<N, A>>(
    t: &T,
    goals: &[[f64; N]],
    seeds: &[[f64; A]],
    cfg: &OptimumConfig,
) -> Result<Vec<Option<OptimalThrow<N, A>>>, ThrowError> {
    let mut out: Vec<Option<OptimalThrow<N, A>>> = vec![None; goals.len()];
    let mut prev: Option<[f64; A]> = None;
    for (i, g) in goals.iter().enumerate() {
        let mut warm = seeds.to_vec();
        warm.extend(prev);
        let sol = optional(optimal_throw(t, g, &warm, cfg, i as u64))?;
        prev = sol.as_ref().map(|s| s.action).or(prev);
        out[i] = sol;
    }
    let mut next: Option<[f64; A]> = None;
    for i in (0..goals.len()).rev() {
        if let Some(n) = next {
            let light = OptimumConfig { random_starts: 0, ..cfg.clone() };
            if let Some(sol) = optional(optimal_throw(t, &goals[i], &[n], &light, i as u64))?
                && out[i].as_ref().is_none_or(|b| sol.effort < b.effort)
            {
                out[i] = Some(sol);
            }
        }
        next = out[i].as_ref().map(|s| s.action).or(next);
    }
    Ok(out)
}

/// The lowest effort found by `samples` random actions projected onto the goal (Gauss–Newton
/// minimum-norm steps on the landing constraint, within the bounds); +∞ if none projects. An
/// independent check that no feasible action beats the optimiser.
pub fn random_search<const N: usize, const A: usize, T: Differentiable<N, A>>(
    t: &T,
    goal: &[f64; N],
    samples: usize,
    seed: u64,
    tol_mm: f64,
) -> f64 {
    let mut rng = gfi_core::rng::stream(seed, "random-search", 0);
    let vmax = t.v_max();
    let mut best = f64::INFINITY;
    for _ in 0..samples {
        let mut v: [f64; A] =
            std::array::from_fn(|_| gfi_core::rng::uniform(&mut rng, -vmax, vmax));
        for _ in 0..20 {
            let Some(e) = eval(t, &v, goal) else { break };
            if e.c.iter().all(|c| c.abs() <= tol_mm) {
                best = best.min(e.f);
                break;
            }
            // v ← v − Jᵀ(JJᵀ)⁻¹c, with the small N×N solve on the stack.
            let jjt = nalgebra::SMatrix::<f64, N, N>::from_fn(|r, c| {
                (0..A).map(|i| e.jac[r][i] * e.jac[c][i]).sum()
            });
            let rhs = nalgebra::SVector::<f64, N>::from_fn(|r, _| e.c[r]);
            let Ok((y, _)) = gfi_ode::newton::solve_linear(&jjt, &rhs) else { break };
            for i in 0..A {
                let d: f64 = (0..N).map(|r| e.jac[r][i] * y[r]).sum();
                v[i] = (v[i] - d).clamp(-vmax, vmax);
            }
        }
    }
    best
}
