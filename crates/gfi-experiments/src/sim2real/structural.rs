//! Structural calibration (ours, issue 25): the parameters that carry a flexible model's error —
//! the stick's stiffness and damping, the clamp's spring and damper, the cup's depth (which
//! moves the release: a deeper cup holds the ball longer), the ball's mass and the time scale —
//! fitted to real throws by Levenberg–Marquardt, with a Gaussian prior that keeps the
//! directions the throws cannot see where they were, and the identifiability of every
//! parameter reported.
//!
//! Every parameter is a log-offset from its nominal value in units of its prior width: z = 0
//! is the model as it is, z = ±1 one prior standard deviation away, and the value is
//! `nominal · exp(σ_prior · z)`. The fit minimises Σ rᵢ² + c² Σ z_k² with rᵢ = model − real
//! (cm) and c = `prior_cm`: the prior is a pseudo-throw per parameter that costs c cm per prior
//! width. On the crude model (variant P: the first segment imposed, no clamp joint) the clamp's
//! two parameters do not exist and are left out.
//!
//! Identifiability, from the data's Jacobian J (cm per prior width) at the solution:
//! - the singular values of J and the parameter each right singular vector loads most on;
//! - per parameter, the posterior-to-prior variance ratio c² [(JᵀJ + c²I)⁻¹]_kk ∈ (0, 1]: the
//!   share of the prior's uncertainty the throws leave (1: they say nothing about it). A
//!   parameter is *seen* when the throws at least halve its variance (ratio < 0.5);
//! - per parameter, a slice of the fit: the RMS error of the fitted throws with that parameter
//!   moved by −2, −1, +1, +2 prior widths and the others held at the solution. (The profile
//!   with the others re-optimised is, to first order, the posterior standard error, which is
//!   reported beside it.)

use serde::{Deserialize, Serialize};

use gfi_core::{ActionBounds, Outcome, Plant, PlantFailure};
use thrower_flex::{ACTION_DIM, AnyFlexThrower, Clamp, Dissipation, FlexConfig, Variant};

use super::RealThrow;
use crate::error::ExperimentError;

/// Which flexible model is calibrated and practised on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ModelKind {
    /// The paper's crude model: N = 3, variant P, Dormand–Prince ([`FlexConfig::paper_crude`]).
    Crude,
    /// The converged model: N = 16, variant C2k, Radau IIA ([`FlexConfig::converged`]).
    Converged,
}

impl ModelKind {
    /// The model's configuration over a horizon of `horizon` s.
    pub fn config(self, horizon: f64) -> FlexConfig {
        let base = match self {
            ModelKind::Crude => FlexConfig::paper_crude(),
            ModelKind::Converged => FlexConfig::converged(),
        };
        FlexConfig { horizon, ..base }
    }

    /// The integration tolerance during a fit: tight enough that the Jacobian's differences see
    /// the model and not its integration error (Dormand–Prince is cheap at 1e-10; Radau IIA
    /// at 1e-8 keeps the landings within 0.01 mm of a 100 times tighter one).
    fn fit_tolerance(self) -> f64 {
        match self {
            ModelKind::Crude => 1e-10,
            ModelKind::Converged => 1e-8,
        }
    }

    /// Its name in reports.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Crude => "crude (N = 3, P)",
            ModelKind::Converged => "converged (N = 16, C2k)",
        }
    }
}

/// A structural parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Parameter {
    /// The stick's bending rigidity EI (× the nominal).
    Stiffness,
    /// The stick's damping (the dissipation's coefficient, × the nominal).
    Damping,
    /// The clamp's block stiffness k_b (N·m/rad), in series with the clamp spring.
    ClampStiffness,
    /// The clamp's block damping c_b (N·m·s/rad).
    ClampDamping,
    /// The cup's depth d (m).
    CupDepth,
    /// The ball's mass (× the nominal).
    BallMass,
    /// The time scale: the command plays with steps T/s and velocities × s.
    Time,
}

/// Every parameter, in the order of a [`Structure`]'s values.
pub const PARAMETERS: [Parameter; 7] = [
    Parameter::Stiffness,
    Parameter::Damping,
    Parameter::ClampStiffness,
    Parameter::ClampDamping,
    Parameter::CupDepth,
    Parameter::BallMass,
    Parameter::Time,
];

/// The nominal block stiffness (N·m/rad): 300, stiff against the clamp spring 2k ≈ 13 of the
/// paper's stick, so the nominal clamp is within 4 % of the rigid one.
pub const CLAMP_STIFFNESS_NOMINAL: f64 = 300.0;
/// The nominal block damping (N·m·s/rad): 5e-4, a tenth of the stick's own damper at N = 16.
pub const CLAMP_DAMPING_NOMINAL: f64 = 5e-4;
/// The nominal cup depth (m): 0.2 mm, a flat face for every practical purpose (the paper's).
pub const CUP_DEPTH_NOMINAL: f64 = 2e-4;

impl Parameter {
    /// Its name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Parameter::Stiffness => "stiffness EI",
            Parameter::Damping => "stick damping",
            Parameter::ClampStiffness => "clamp stiffness",
            Parameter::ClampDamping => "clamp damping",
            Parameter::CupDepth => "cup depth",
            Parameter::BallMass => "ball mass",
            Parameter::Time => "time scale",
        }
    }

    /// Its unit in reports ("×" for a scale of the nominal).
    pub fn unit(self) -> &'static str {
        match self {
            Parameter::ClampStiffness => "N·m/rad",
            Parameter::ClampDamping => "N·m·s/rad",
            Parameter::CupDepth => "mm",
            _ => "×",
        }
    }

    /// The prior's width (standard deviation of the log-value): what the experimenter believes
    /// before any throw. EI within about 30 % (thickness and modulus of a steel strip), the
    /// damping within a factor e, the clamp and the cup's depth within a factor 4.5 (nobody
    /// measured them), the ball's mass and the clock within 10 %.
    pub fn prior_sigma(self) -> f64 {
        match self {
            Parameter::Stiffness => 0.3,
            Parameter::Damping => 1.0,
            Parameter::ClampStiffness | Parameter::ClampDamping | Parameter::CupDepth => 1.5,
            Parameter::BallMass | Parameter::Time => 0.1,
        }
    }

    /// The nominal value (in the report's unit; 1 for a scale).
    pub fn nominal(self) -> f64 {
        match self {
            Parameter::ClampStiffness => CLAMP_STIFFNESS_NOMINAL,
            Parameter::ClampDamping => CLAMP_DAMPING_NOMINAL,
            Parameter::CupDepth => CUP_DEPTH_NOMINAL * 1e3,
            _ => 1.0,
        }
    }

    /// Whether the parameter exists on a stick of `variant` (variant P has no clamp joint).
    fn applies(self, variant: Variant) -> bool {
        !matches!(self, Parameter::ClampStiffness | Parameter::ClampDamping)
            || variant != Variant::P
    }
}

/// A point of the structural parameter space: z_k in prior widths per parameter of
/// [`PARAMETERS`] (0: nominal).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Structure {
    /// The normalised log-offsets.
    pub z: [f64; 7],
}

impl Structure {
    /// The model as it is.
    pub const NOMINAL: Structure = Structure { z: [0.0; 7] };

    /// The value of `p` (in its report unit).
    pub fn value(&self, p: Parameter) -> f64 {
        let k = PARAMETERS.iter().position(|q| *q == p).unwrap_or(0);
        p.nominal() * (p.prior_sigma() * self.z[k]).exp()
    }
}

/// A flexible model with structural parameters.
#[derive(Debug, Clone)]
pub struct StructuralModel {
    kind: ModelKind,
    base: FlexConfig,
    active: Vec<Parameter>,
}

impl StructuralModel {
    /// The model `kind` over `horizon` s, every parameter that exists on it active.
    pub fn new(kind: ModelKind, horizon: f64) -> Self {
        let base = kind.config(horizon);
        let active = PARAMETERS.into_iter().filter(|p| p.applies(base.stick.variant)).collect();
        Self { kind, base, active }
    }

    /// The model's kind.
    pub fn kind(&self) -> ModelKind {
        self.kind
    }

    /// The parameters fitted on this model.
    pub fn active(&self) -> &[Parameter] {
        &self.active
    }

    /// The configuration at `s`.
    pub fn config(&self, s: &Structure) -> FlexConfig {
        let mut c = self.base.clone();
        let v = |p| s.value(p);
        c.stick.ei *= v(Parameter::Stiffness);
        let d = v(Parameter::Damping);
        c.stick.dissipation = match c.stick.dissipation {
            Dissipation::None => Dissipation::None,
            Dissipation::PerSegment { c1 } => Dissipation::PerSegment { c1: c1 * d },
            Dissipation::Retardation { tau_d } => Dissipation::Retardation { tau_d: tau_d * d },
            Dissipation::FirstModeRatio { zeta } => {
                Dissipation::FirstModeRatio { zeta: (zeta * d).min(0.99) }
            }
        };
        if c.stick.variant != Variant::P {
            c.stick.clamp = Clamp::Block {
                stiffness: v(Parameter::ClampStiffness),
                damping: v(Parameter::ClampDamping),
            };
        }
        c.cup.depth = v(Parameter::CupDepth) * 1e-3;
        c.ball_mass *= v(Parameter::BallMass);
        let time = v(Parameter::Time);
        c.step_time /= time;
        c.velocity_limits = c.velocity_limits.map(|x| x * time);
        c.interpolation = match c.interpolation {
            puma_rccl::Interpolation::Cubic { tau } => {
                puma_rccl::Interpolation::Cubic { tau: tau / time }
            }
            puma_rccl::Interpolation::Quintic { tau } => {
                puma_rccl::Interpolation::Quintic { tau: tau / time }
            }
            other => other,
        };
        c
    }

    /// A plant of the model at `s`.
    pub fn thrower(&self, s: &Structure) -> Result<StructuralThrower, ExperimentError> {
        Ok(StructuralThrower {
            scaled: AnyFlexThrower::new(self.config(s))?,
            plain: AnyFlexThrower::new(self.base.clone())?,
            time: s.value(Parameter::Time),
        })
    }

    /// The same model integrated at the fit's tolerance.
    fn tight(&self) -> Self {
        let mut m = self.clone();
        m.base.tolerance = m.base.tolerance.min(self.kind.fit_tolerance());
        m
    }
}

/// A plant of a structural model: the command plays sped up by the time scale; the effort is
/// the command's own, as the real plant reports it.
pub struct StructuralThrower {
    scaled: AnyFlexThrower,
    plain: AnyFlexThrower,
    time: f64,
}

impl StructuralThrower {
    /// Where command `a` lands (mm), or `None` if it does not.
    pub fn landing(&mut self, a: &[f64; ACTION_DIM]) -> Option<f64> {
        let sped: [f64; ACTION_DIM] = a.map(|v| v * self.time);
        self.scaled.throw(&sped).ok().map(|r| r.landing_mm)
    }
}

impl Plant<1, ACTION_DIM> for StructuralThrower {
    fn bounds(&self) -> ActionBounds {
        self.plain.action_bounds().clone()
    }
    fn execute(&mut self, a: &[f64; ACTION_DIM]) -> Result<Outcome<1>, PlantFailure> {
        let sped: [f64; ACTION_DIM] = a.map(|v| v * self.time);
        let r = self.scaled.throw(&sped).map_err(|e| PlantFailure { reason: e.to_string() })?;
        let effort = self.plain.effort(a).map_err(|e| PlantFailure { reason: e.to_string() })?;
        Ok(Outcome { result: [r.landing_mm], effort })
    }
    fn predicted_effort(&self, a: &[f64; ACTION_DIM]) -> Option<f64> {
        Plant::<1, ACTION_DIM>::predicted_effort(&self.plain, a)
    }
    fn effort_gradient(&self, a: &[f64; ACTION_DIM]) -> Option<[f64; ACTION_DIM]> {
        Plant::<1, ACTION_DIM>::effort_gradient(&self.plain, a)
    }
}

/// Why a fit was not taken: the previous structure stays, and the reason is logged in the
/// round.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Fallback {
    /// Fewer throws than the fit needs.
    TooFewThrows {
        /// Throws given.
        have: usize,
        /// Throws needed.
        need: usize,
    },
    /// The model could not be built or thrown at the starting point.
    ModelFailed {
        /// What failed.
        reason: String,
    },
    /// Levenberg–Marquardt did not converge.
    NotConverged {
        /// Its termination.
        termination: String,
    },
    /// The data's Jacobian is singular: no direction of the parameters moves the throws.
    Singular {
        /// Its largest singular value (cm per prior width).
        largest: f64,
    },
    /// The fit made the calibration throws worse than the previous structure did.
    Worse {
        /// RMS error with the previous structure (cm).
        before_cm: f64,
        /// After the fit (cm).
        after_cm: f64,
    },
}

impl std::fmt::Display for Fallback {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Fallback::TooFewThrows { have, need } => {
                write!(f, "{have} calibration throws, the fit needs {need}")
            }
            Fallback::ModelFailed { reason } => write!(f, "the model failed: {reason}"),
            Fallback::NotConverged { termination } => {
                write!(f, "Levenberg–Marquardt did not converge ({termination})")
            }
            Fallback::Singular { largest } => {
                write!(f, "singular fit (largest singular value {largest:.3e} cm)")
            }
            Fallback::Worse { before_cm, after_cm } => {
                write!(f, "the fit is worse ({before_cm:.2} → {after_cm:.2} cm RMS)")
            }
        }
    }
}

/// What the fit says about one parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParameterReport {
    /// Which.
    pub parameter: Parameter,
    /// Its value after the fit (report unit).
    pub value: f64,
    /// Its posterior standard error (report unit, to first order).
    pub std_error: f64,
    /// Posterior over prior variance, c² [(JᵀJ + c²I)⁻¹]_kk: 1 when the throws say nothing.
    pub variance_ratio: f64,
    /// Whether the throws see it (the ratio below 0.5).
    pub seen: bool,
    /// RMS error of the fitted throws (cm) with it at −2, −1, +1, +2 prior widths from the
    /// solution, the others held.
    pub slice_cm: [f64; 4],
}

/// A structural calibration's outcome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StructuralFit {
    /// The model fitted.
    pub model: ModelKind,
    /// The structure in use after this calibration (the fit's, or the previous one on a
    /// fallback).
    pub structure: Structure,
    /// Why the fit was not taken, if it was not.
    pub fallback: Option<Fallback>,
    /// Per active parameter (empty on a fallback before the fit).
    pub parameters: Vec<ParameterReport>,
    /// Singular values of the data's Jacobian (cm per prior width), largest first.
    pub singular_values: Vec<f64>,
    /// The parameter each right singular vector loads most on (same order).
    pub singular_directions: Vec<Parameter>,
    /// Mean |model − real| on the calibration throws with the previous structure and after
    /// (cm).
    pub error_before_cm: f64,
    /// After.
    pub error_after_cm: f64,
    /// The same on the held-out throws (cm).
    pub held_out_before_cm: f64,
    /// After.
    pub held_out_after_cm: f64,
    /// Model throws the fit used.
    pub evaluations: usize,
}

/// The fit's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitConfig {
    /// The prior's weight c (cm of residual per prior width).
    pub prior_cm: f64,
    /// Levenberg–Marquardt's patience (residual evaluations per parameter).
    pub patience: usize,
}

impl Default for FitConfig {
    fn default() -> Self {
        Self { prior_cm: 5.0, patience: 12 }
    }
}

/// Central-difference step of the Jacobian (prior widths).
const FD_STEP: f64 = 0.02;

struct Problem<'a> {
    model: &'a StructuralModel,
    throws: &'a [RealThrow],
    prior_cm: f64,
    /// The active parameters' positions in [`PARAMETERS`].
    slots: Vec<usize>,
    /// The structure's inactive coordinates (kept as they are).
    frame: Structure,
    x: nalgebra_034::DVector<f64>,
    evaluations: std::cell::Cell<usize>,
}

impl Problem<'_> {
    fn structure(&self, x: &[f64]) -> Structure {
        let mut s = self.frame;
        for (k, &slot) in self.slots.iter().enumerate() {
            s.z[slot] = x[k];
        }
        s
    }

    fn data(&self, x: &[f64]) -> Option<Vec<f64>> {
        self.evaluations.set(self.evaluations.get() + self.throws.len());
        residuals(self.model, &self.structure(x), self.throws)
    }

    fn data_jacobian(&self, x: &[f64]) -> Option<nalgebra::DMatrix<f64>> {
        let (m, n) = (self.throws.len(), x.len());
        let mut j = nalgebra::DMatrix::<f64>::zeros(m, n);
        for k in 0..n {
            let (mut up, mut down) = (x.to_vec(), x.to_vec());
            up[k] += FD_STEP;
            down[k] -= FD_STEP;
            let (ru, rd) = (self.data(&up)?, self.data(&down)?);
            for i in 0..m {
                j[(i, k)] = (ru[i] - rd[i]) / (2.0 * FD_STEP);
            }
        }
        Some(j)
    }
}

impl levenberg_marquardt::LeastSquaresProblem<f64, nalgebra_034::Dyn, nalgebra_034::Dyn>
    for Problem<'_>
{
    type ResidualStorage = nalgebra_034::VecStorage<f64, nalgebra_034::Dyn, nalgebra_034::U1>;
    type JacobianStorage = nalgebra_034::VecStorage<f64, nalgebra_034::Dyn, nalgebra_034::Dyn>;
    type ParameterStorage = nalgebra_034::VecStorage<f64, nalgebra_034::Dyn, nalgebra_034::U1>;

    fn set_params(&mut self, x: &nalgebra_034::DVector<f64>) {
        self.x.copy_from(x);
    }
    fn params(&self) -> nalgebra_034::DVector<f64> {
        self.x.clone()
    }
    fn residuals(&self) -> Option<nalgebra_034::DVector<f64>> {
        let mut r = self.data(self.x.as_slice())?;
        r.extend(self.x.iter().map(|z| self.prior_cm * z));
        Some(nalgebra_034::DVector::from_vec(r))
    }
    fn jacobian(&self) -> Option<nalgebra_034::DMatrix<f64>> {
        let j = self.data_jacobian(self.x.as_slice())?;
        let (m, n) = (j.nrows(), j.ncols());
        Some(nalgebra_034::DMatrix::from_fn(m + n, n, |r, c| {
            if r < m {
                j[(r, c)]
            } else if r - m == c {
                self.prior_cm
            } else {
                0.0
            }
        }))
    }
}

/// The residuals (model − real, cm) of `throws` at `s`; a throw the model does not land counts
/// as landing at 0.
pub fn residuals(model: &StructuralModel, s: &Structure, throws: &[RealThrow]) -> Option<Vec<f64>> {
    let mut t = model.thrower(s).ok()?;
    Some(throws.iter().map(|(a, real)| (t.landing(a).unwrap_or(0.0) - real) / 10.0).collect())
}

fn mean_abs(r: &[f64]) -> f64 {
    r.iter().map(|v| v.abs()).sum::<f64>() / r.len().max(1) as f64
}

fn rms(r: &[f64]) -> f64 {
    (r.iter().map(|v| v * v).sum::<f64>() / r.len().max(1) as f64).sqrt()
}

/// Calibrates `model` on `throws` from the structure `previous` (and reports the errors on
/// `held_out`). On any [`Fallback`] the previous structure is kept and the reason recorded;
/// an error is returned only for settings that cannot work.
pub fn calibrate_structure(
    model: &StructuralModel,
    previous: &Structure,
    throws: &[RealThrow],
    held_out: &[RealThrow],
    cfg: &FitConfig,
) -> Result<StructuralFit, ExperimentError> {
    if !(cfg.prior_cm.is_finite() && cfg.prior_cm > 0.0) {
        return Err(ExperimentError::InvalidConfig {
            name: "prior_cm",
            value: cfg.prior_cm,
            reason: "must be finite and > 0 (the prior keeps the unseen directions)".into(),
        });
    }
    if cfg.patience == 0 {
        return Err(ExperimentError::InvalidConfig {
            name: "patience",
            value: 0.0,
            reason: "must be at least 1".into(),
        });
    }
    let tight = model.tight();
    let slots: Vec<usize> =
        model.active.iter().filter_map(|p| PARAMETERS.iter().position(|q| q == p)).collect();
    let n = slots.len();
    let mut out = StructuralFit {
        model: model.kind,
        structure: *previous,
        fallback: None,
        parameters: Vec::new(),
        singular_values: Vec::new(),
        singular_directions: Vec::new(),
        error_before_cm: f64::NAN,
        error_after_cm: f64::NAN,
        held_out_before_cm: f64::NAN,
        held_out_after_cm: f64::NAN,
        evaluations: 0,
    };
    let need = n.div_ceil(2).max(3);
    if throws.len() < need {
        out.fallback = Some(Fallback::TooFewThrows { have: throws.len(), need });
        return Ok(out);
    }
    let Some(before) = residuals(&tight, previous, throws) else {
        out.fallback = Some(Fallback::ModelFailed {
            reason: format!("{} cannot be built at this structure", model.kind.name()),
        });
        return Ok(out);
    };
    let held_before = residuals(&tight, previous, held_out).unwrap_or_default();
    out.error_before_cm = mean_abs(&before);
    out.error_after_cm = out.error_before_cm;
    out.held_out_before_cm = mean_abs(&held_before);
    out.held_out_after_cm = out.held_out_before_cm;
    let x0: Vec<f64> = slots.iter().map(|&s| previous.z[s]).collect();
    let problem = Problem {
        model: &tight,
        throws,
        prior_cm: cfg.prior_cm,
        slots,
        frame: *previous,
        x: nalgebra_034::DVector::from_vec(x0),
        evaluations: std::cell::Cell::new(throws.len()),
    };
    let (problem, report) = levenberg_marquardt::LevenbergMarquardt::new()
        .with_patience(cfg.patience)
        .minimize(problem);
    let x: Vec<f64> = problem.x.as_slice().to_vec();
    let fitted = problem.structure(&x);
    let after = problem.data(&x);
    let jac = problem.data_jacobian(&x);
    out.evaluations = problem.evaluations.get();
    let (Some(after), Some(j)) = (after, jac) else {
        out.fallback =
            Some(Fallback::ModelFailed { reason: "a throw failed at the fitted structure".into() });
        return Ok(out);
    };
    // Identifiability at the solution.
    let svd = j.clone().svd(false, true);
    let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
    order.sort_by(|a, b| svd.singular_values[*b].total_cmp(&svd.singular_values[*a]));
    out.singular_values = order.iter().map(|&i| svd.singular_values[i]).collect();
    if let Some(v_t) = &svd.v_t {
        out.singular_directions = order
            .iter()
            .map(|&i| {
                let row = v_t.row(i);
                let k = (0..n).max_by(|a, b| row[*a].abs().total_cmp(&row[*b].abs())).unwrap_or(0);
                model.active[k]
            })
            .collect();
    }
    let c2 = cfg.prior_cm * cfg.prior_cm;
    let h = j.transpose() * &j + nalgebra::DMatrix::<f64>::identity(n, n) * c2;
    let h_inv = h.try_inverse();
    let largest = out.singular_values.first().copied().unwrap_or(0.0);
    if !largest.is_finite() || largest <= 1e-9 {
        out.fallback = Some(Fallback::Singular { largest });
        return Ok(out);
    }
    if !report.termination.was_successful() {
        out.fallback =
            Some(Fallback::NotConverged { termination: format!("{:?}", report.termination) });
        return Ok(out);
    }
    let (rms_before, rms_after) = (rms(&before), rms(&after));
    if rms_after > rms_before * (1.0 + 1e-9) {
        out.fallback = Some(Fallback::Worse { before_cm: rms_before, after_cm: rms_after });
        return Ok(out);
    }
    // The residual variance with the fit's effective degrees of freedom.
    let dof_used = h_inv.as_ref().map_or(n as f64, |hi| (&j * hi * j.transpose()).trace());
    let s2 = after.iter().map(|r| r * r).sum::<f64>() / (throws.len() as f64 - dof_used).max(1.0);
    for (k, &p) in model.active.iter().enumerate() {
        let hkk = h_inv.as_ref().map_or(1.0 / c2, |hi| hi[(k, k)]);
        let ratio = (c2 * hkk).clamp(0.0, 1.0);
        let value = fitted.value(p);
        let slice_cm = [-2.0, -1.0, 1.0, 2.0].map(|d| {
            let mut y = x.clone();
            y[k] += d;
            problem.data(&y).map_or(f64::NAN, |r| rms(&r))
        });
        out.parameters.push(ParameterReport {
            parameter: p,
            value,
            std_error: value * p.prior_sigma() * (s2 * hkk).max(0.0).sqrt(),
            variance_ratio: ratio,
            seen: ratio < 0.5,
            slice_cm,
        });
    }
    out.evaluations = problem.evaluations.get();
    out.structure = fitted;
    out.error_after_cm = mean_abs(&after);
    out.held_out_after_cm = mean_abs(&residuals(&tight, &fitted, held_out).unwrap_or_default());
    Ok(out)
}

/// The `k` most informative throws of `throws` for a calibration: spread in action space and
/// in distance at once, by farthest-point sampling (maximin) in the features (the action
/// scaled by the bounds' half-widths; the landing scaled so that the set's span of distances
/// weighs as much as its largest distance in action space), from the throw nearest the median
/// distance. Deterministic: ties go to the earlier throw.
pub fn informative_throws(throws: &[RealThrow], bounds: &ActionBounds, k: usize) -> Vec<usize> {
    if throws.is_empty() || k == 0 {
        return Vec::new();
    }
    let scaled: Vec<[f64; ACTION_DIM]> = throws
        .iter()
        .map(|(a, _)| {
            std::array::from_fn(|i| {
                let h = 0.5 * (bounds.upper()[i] - bounds.lower()[i]);
                let m = 0.5 * (bounds.upper()[i] + bounds.lower()[i]);
                (a[i] - m) / h
            })
        })
        .collect();
    let action_d = |i: usize, j: usize| -> f64 {
        (0..ACTION_DIM).map(|c| (scaled[i][c] - scaled[j][c]).powi(2)).sum::<f64>()
    };
    // The set's largest action distance, estimated from the first throw's farthest (within a
    // factor 2 of the true diameter).
    let far = (0..throws.len()).map(|j| action_d(0, j)).fold(0.0, f64::max).sqrt();
    let (lo, hi) = throws
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), t| (l.min(t.1), h.max(t.1)));
    let w = if hi > lo { far.max(1e-9) / (hi - lo) } else { 0.0 };
    let d2 = |i: usize, j: usize| action_d(i, j) + (w * (throws[i].1 - throws[j].1)).powi(2);
    let mut by_distance: Vec<usize> = (0..throws.len()).collect();
    by_distance.sort_by(|a, b| throws[*a].1.total_cmp(&throws[*b].1).then(a.cmp(b)));
    let first = by_distance[by_distance.len() / 2];
    let mut picked = vec![first];
    let mut nearest: Vec<f64> = (0..throws.len()).map(|j| d2(first, j)).collect();
    while picked.len() < k.min(throws.len()) {
        let mut best = None;
        for (j, &d) in nearest.iter().enumerate() {
            if picked.contains(&j) {
                continue;
            }
            if best.is_none_or(|(_, bd)| d > bd) {
                best = Some((j, d));
            }
        }
        let Some((j, _)) = best else { break };
        picked.push(j);
        for (m, n) in nearest.iter_mut().enumerate() {
            *n = n.min(d2(j, m));
        }
    }
    picked
}
