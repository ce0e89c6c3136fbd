//! Damped Newton–Raphson for small dense systems F(x) = 0 of fixed size N.
//!
//! Two globalisations:
//! - [`Damping::Deuflhard`] (default): affine-invariant damping with the natural monotonicity
//!   test of Deuflhard's NLEQ-ERR (*Newton Methods for Nonlinear Problems*, 2004, §3.3): the
//!   step x + λΔx is taken when the simplified Newton correction Δx̄ = −J(x)⁻¹F(x + λΔx), which
//!   reuses the LU factors, satisfies ‖Δx̄‖ ≤ (1 − λ/4)‖Δx‖. Otherwise λ ← min(μ, λ/2) with
//!   μ = ½‖Δx‖λ²/‖Δx̄ − (1 − λ)Δx‖; the next iteration starts from min(1, 4λ).
//! - [`Damping::None`]: plain undamped Newton.
//!
//! Convergence: ‖F‖∞ ≤ `ftol`, or (Deuflhard) ‖Δx‖₂ ≤ `xtol`·max(1, ‖x‖₂), in which case
//! x + Δx is returned; (plain) the scaled step max|Δx_i|/max(|x_i|, 1) ≤ `xtol`.
//! Everything lives on the stack: no heap allocation for any N.

use nalgebra::{SMatrix, SVector};

use crate::error::OdeError;

/// A square system F(x) = 0 in N unknowns.
pub trait NonlinearSystem<const N: usize> {
    /// Writes F(x) into `f`.
    fn residual(&mut self, x: &SVector<f64, N>, f: &mut SVector<f64, N>);
    /// Writes the Jacobian dF/dx into `j` and returns `true`, or returns `false` to have it
    /// estimated by forward differences (the default).
    fn jacobian(&mut self, _x: &SVector<f64, N>, _j: &mut SMatrix<f64, N, N>) -> bool {
        false
    }
}

/// A system from a residual closure; its Jacobian is estimated by forward differences.
#[derive(Debug, Clone)]
pub struct FnSystem<F>(pub F);

impl<const N: usize, F: FnMut(&SVector<f64, N>, &mut SVector<f64, N>)> NonlinearSystem<N>
    for FnSystem<F>
{
    fn residual(&mut self, x: &SVector<f64, N>, f: &mut SVector<f64, N>) {
        (self.0)(x, f)
    }
}

/// A system from a residual closure and an analytic Jacobian closure.
#[derive(Debug, Clone)]
pub struct FnSystemWithJacobian<F, J>(pub F, pub J);

impl<const N: usize, F, J> NonlinearSystem<N> for FnSystemWithJacobian<F, J>
where
    F: FnMut(&SVector<f64, N>, &mut SVector<f64, N>),
    J: FnMut(&SVector<f64, N>, &mut SMatrix<f64, N, N>),
{
    fn residual(&mut self, x: &SVector<f64, N>, f: &mut SVector<f64, N>) {
        (self.0)(x, f)
    }
    fn jacobian(&mut self, x: &SVector<f64, N>, j: &mut SMatrix<f64, N, N>) -> bool {
        (self.1)(x, j);
        true
    }
}

/// Globalisation of the Newton step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Damping {
    /// Deuflhard's affine-invariant damping (NLEQ-ERR natural monotonicity test).
    Deuflhard,
    /// Plain undamped Newton (diverges, for instance, on atan(x) from |x0| > 1.39).
    None,
}

/// Options of [`solve`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonOptions {
    /// Globalisation (default Deuflhard).
    pub damping: Damping,
    /// Converged when ‖F‖∞ ≤ ftol (default 1e-12; 0 disables the test).
    pub ftol: f64,
    /// Converged when the Newton correction is this small relative to x (default 1e-12).
    pub xtol: f64,
    /// Largest number of iterations (default 100).
    pub max_iter: u32,
    /// Smallest damping factor before giving up (default 1e-8).
    pub lambda_min: f64,
    /// Iterates larger than this in the infinity norm count as divergence (default 1e100).
    pub divergence_limit: f64,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        Self {
            damping: Damping::Deuflhard,
            ftol: 1e-12,
            xtol: 1e-12,
            max_iter: 100,
            lambda_min: 1e-8,
            divergence_limit: 1e100,
        }
    }
}

impl NewtonOptions {
    /// Checks every option against its valid range.
    pub fn validate(&self) -> Result<(), OdeError> {
        let bad = |name, value, reason| Err(OdeError::InvalidOption { name, value, reason });
        if !(self.ftol.is_finite() && self.ftol >= 0.0) {
            return bad("ftol", self.ftol, "must be finite and >= 0");
        }
        if !(self.xtol.is_finite() && self.xtol >= 0.0) {
            return bad("xtol", self.xtol, "must be finite and >= 0");
        }
        if self.ftol == 0.0 && self.xtol == 0.0 {
            return bad("xtol", 0.0, "ftol and xtol must not both be zero");
        }
        if self.max_iter == 0 {
            return bad("max_iter", 0.0, "must be >= 1");
        }
        if !(self.lambda_min > 0.0 && self.lambda_min < 1.0) {
            return bad("lambda_min", self.lambda_min, "must lie in (0, 1)");
        }
        if self.divergence_limit.is_nan() || self.divergence_limit <= 0.0 {
            return bad("divergence_limit", self.divergence_limit, "must be > 0");
        }
        Ok(())
    }
}

/// Why the iteration stopped successfully.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NewtonExit {
    /// ‖F‖∞ ≤ ftol.
    ResidualSmall,
    /// The Newton correction fell below xtol.
    StepSmall,
}

/// Statistics of a Newton solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonStats {
    /// Newton iterations (Jacobian factorisations that led to a step or to convergence).
    pub iterations: u32,
    /// Residual evaluations, finite-difference ones included.
    pub residual_evals: u32,
    /// Jacobian evaluations (analytic or finite-difference).
    pub jacobian_evals: u32,
    /// Iterations whose accepted damping factor was below 1.
    pub damped_steps: u32,
    /// ‖F‖∞ at the returned point (at the last evaluated iterate when the exit is
    /// [`NewtonExit::StepSmall`]).
    pub residual_norm: f64,
    /// ‖Δx‖₂ of the last correction.
    pub step_norm: f64,
    /// Why it stopped.
    pub exit: NewtonExit,
}

/// A root and how it was found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonSolution<const N: usize> {
    /// The root.
    pub x: SVector<f64, N>,
    /// Statistics.
    pub stats: NewtonStats,
}

fn inf_norm<const N: usize>(v: &SVector<f64, N>) -> f64 {
    v.iter().fold(0.0_f64, |m, x| if x.abs() > m || x.is_nan() { x.abs() } else { m })
}

struct Counters {
    nfev: u32,
    njev: u32,
}

/// Evaluates the Jacobian, analytically or by forward differences
/// (h_j = √ε·max(|x_j|, 1)·sign(x_j), Dennis & Schnabel A5.6.3).
fn jacobian<const N: usize, P: NonlinearSystem<N>>(
    system: &mut P,
    x: &SVector<f64, N>,
    fx: &SVector<f64, N>,
    c: &mut Counters,
) -> SMatrix<f64, N, N> {
    let mut j = SMatrix::<f64, N, N>::zeros();
    c.njev += 1;
    if system.jacobian(x, &mut j) {
        return j;
    }
    let sqrt_eps = f64::EPSILON.sqrt();
    let mut xp = *x;
    let mut fp = SVector::<f64, N>::zeros();
    for col in 0..N {
        let xj = x[col];
        let sign = if xj < 0.0 { -1.0 } else { 1.0 };
        let step = sqrt_eps * xj.abs().max(1.0) * sign;
        xp[col] = xj + step;
        let step = xp[col] - xj; // the step actually representable
        system.residual(&xp, &mut fp);
        c.nfev += 1;
        for row in 0..N {
            j[(row, col)] = (fp[row] - fx[row]) / step;
        }
        xp[col] = xj;
    }
    j
}

/// LU factors with partial pivoting, on the stack: P·J = L·U with unit-diagonal L stored
/// below the diagonal of `lu`.
#[derive(Debug, Clone, Copy)]
struct Lu<const N: usize> {
    lu: SMatrix<f64, N, N>,
    perm: [usize; N],
    /// +1 or −1: the sign of the row permutation.
    parity: f64,
}

/// Factors `j`; a pivot below N·ε·max|J_ij| (or a non-finite one) counts as singular.
fn factor<const N: usize>(j: SMatrix<f64, N, N>, iteration: u32) -> Result<Lu<N>, OdeError> {
    let scale = j.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let mut a = j;
    let mut perm: [usize; N] = std::array::from_fn(|i| i);
    let mut smallest = f64::INFINITY;
    let mut parity = 1.0;
    for k in 0..N {
        let mut p = k;
        for r in k + 1..N {
            if a[(r, k)].abs() > a[(p, k)].abs() {
                p = r;
            }
        }
        let pivot = a[(p, k)].abs();
        smallest = smallest.min(pivot);
        if !(pivot.is_finite() && pivot > N as f64 * f64::EPSILON * scale) {
            return Err(OdeError::SingularJacobian { iteration, pivot });
        }
        if p != k {
            a.swap_rows(p, k);
            perm.swap(p, k);
            parity = -parity;
        }
        for r in k + 1..N {
            let l = a[(r, k)] / a[(k, k)];
            a[(r, k)] = l;
            for c in k + 1..N {
                a[(r, c)] -= l * a[(k, c)];
            }
        }
    }
    Ok(Lu { lu: a, perm, parity })
}

/// Solves J·v = −rhs with the factors of J.
fn solve_lu<const N: usize>(f: &Lu<N>, rhs: &SVector<f64, N>) -> SVector<f64, N> {
    let mut v = SVector::<f64, N>::zeros();
    for i in 0..N {
        let mut s = -rhs[f.perm[i]];
        for c in 0..i {
            s -= f.lu[(i, c)] * v[c];
        }
        v[i] = s;
    }
    for i in (0..N).rev() {
        let mut s = v[i];
        for c in i + 1..N {
            s -= f.lu[(i, c)] * v[c];
        }
        v[i] = s / f.lu[(i, i)];
    }
    v
}

/// Solves the small dense system A·x = b by LU with partial pivoting (on the stack) and returns
/// x and det(A). A pivot below N·ε·max|A_ij| is [`OdeError::SingularJacobian`] (iteration 0).
pub fn solve_linear<const N: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SVector<f64, N>,
) -> Result<(SVector<f64, N>, f64), OdeError> {
    if let Some(v) = a.iter().chain(b.iter()).find(|v| !v.is_finite()) {
        return Err(OdeError::InvalidOption {
            name: "matrix entry",
            value: *v,
            reason: "must be finite",
        });
    }
    let f = factor(*a, 0)?;
    let det = (0..N).fold(f.parity, |d, i| d * f.lu[(i, i)]);
    Ok((solve_lu(&f, &(-b)), det))
}

/// Solves F(x) = 0 from `x0`.
pub fn solve<const N: usize, P: NonlinearSystem<N>>(
    system: &mut P,
    x0: SVector<f64, N>,
    options: &NewtonOptions,
) -> Result<NewtonSolution<N>, OdeError> {
    options.validate()?;
    if let Some(index) = x0.iter().position(|v| !v.is_finite()) {
        return Err(OdeError::NonFiniteState { index, value: x0[index] });
    }
    let mut c = Counters { nfev: 0, njev: 0 };
    let mut x = x0;
    let mut fx = SVector::<f64, N>::zeros();
    system.residual(&x, &mut fx);
    c.nfev += 1;
    if let Some(index) = fx.iter().position(|v| !v.is_finite()) {
        return Err(OdeError::NonFiniteResidual { index });
    }
    let mut damped = 0u32;
    let mut lambda: f64 = 1.0;
    let mut last_step = 0.0;
    for it in 0..options.max_iter {
        let fnorm = inf_norm(&fx);
        if fnorm <= options.ftol {
            return Ok(NewtonSolution {
                x,
                stats: NewtonStats {
                    iterations: it,
                    residual_evals: c.nfev,
                    jacobian_evals: c.njev,
                    damped_steps: damped,
                    residual_norm: fnorm,
                    step_norm: last_step,
                    exit: NewtonExit::ResidualSmall,
                },
            });
        }
        let j = jacobian(system, &x, &fx, &mut c);
        let jt_f = j.transpose() * fx;
        let lu = factor(j, it)?;
        let dx = solve_lu(&lu, &fx);
        let ndx = dx.norm();
        last_step = ndx;
        let success = |x: SVector<f64, N>, c: &Counters, damped| NewtonSolution {
            x,
            stats: NewtonStats {
                iterations: it,
                residual_evals: c.nfev,
                jacobian_evals: c.njev,
                damped_steps: damped,
                residual_norm: fnorm,
                step_norm: ndx,
                exit: NewtonExit::StepSmall,
            },
        };
        let mut fnew = SVector::<f64, N>::zeros();
        match options.damping {
            Damping::Deuflhard => {
                if ndx <= options.xtol * x.norm().max(1.0) {
                    return Ok(success(x + dx, &c, damped));
                }
                lambda = if it > 0 { (4.0 * lambda).min(1.0) } else { 1.0 };
                let xnew = loop {
                    let xn = x + dx * lambda;
                    system.residual(&xn, &mut fnew);
                    c.nfev += 1;
                    if fnew.iter().any(|v| !v.is_finite()) {
                        lambda *= 0.5;
                    } else {
                        let dxbar = solve_lu(&lu, &fnew);
                        if dxbar.norm() <= (1.0 - lambda / 4.0) * ndx {
                            break xn;
                        }
                        let denom = (dxbar - dx * (1.0 - lambda)).norm().max(1e-300);
                        let mu = 0.5 * ndx * lambda * lambda / denom;
                        lambda = mu.min(0.5 * lambda);
                    }
                    if lambda < options.lambda_min {
                        return Err(OdeError::DampingFailed {
                            iteration: it,
                            lambda,
                            residual_norm: fnorm,
                            gradient_norm: inf_norm(&jt_f),
                            x: x.iter().copied().collect(),
                        });
                    }
                };
                if lambda < 1.0 {
                    damped += 1;
                }
                x = xnew;
            }
            Damping::None => {
                let xold = x;
                x += dx;
                system.residual(&x, &mut fnew);
                c.nfev += 1;
                let scaled = (0..N)
                    .map(|i| (x[i] - xold[i]).abs() / x[i].abs().max(1.0))
                    .fold(0.0_f64, f64::max);
                let xn = inf_norm(&x);
                if !(xn.is_finite() && xn <= options.divergence_limit)
                    || fnew.iter().any(|v| !v.is_finite())
                {
                    return Err(OdeError::NewtonDiverged { iteration: it + 1, x_norm: xn });
                }
                if scaled <= options.xtol {
                    let mut s = success(x, &c, damped);
                    s.stats.iterations = it + 1;
                    s.stats.residual_norm = inf_norm(&fnew);
                    return Ok(s);
                }
            }
        }
        fx = fnew;
        let xn = inf_norm(&x);
        if !(xn.is_finite() && xn <= options.divergence_limit) {
            return Err(OdeError::NewtonDiverged { iteration: it + 1, x_norm: xn });
        }
    }
    Err(OdeError::NewtonNotConverged { max_iter: options.max_iter, residual_norm: inf_norm(&fx) })
}
