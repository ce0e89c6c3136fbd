//! Simulation and reality (the paper's §4.3): learning on a "real" plant in another process,
//! calibrating the crude N = 3 model on a few of its throws, practising "mentally" on the
//! calibrated model, and executing the best simulated throws on the real plant.
//!
//! "Reality" is `gfi-reality` (crate flex-reality): a process that speaks the plant protocol
//! and hides its own, higher-fidelity physics. The experiment sees it only through
//! [`crate::protocol::ProtocolPlant`]. A second instance without camera noise is the ground
//! truth for evaluation (the learned range and effort are measured there, not learned from).
//!
//! One run (one seed):
//! 1. **Reality alone** (the comparison): GFI on reality from its three teacher throws, for
//!    `real_trials` trials, then `rounds` × `executed` more.
//! 2. **Mental practice**, branching from the same learner after `real_trials` (the same
//!    stream, so the first phase is shared trial for trial): in each round, calibrate the
//!    crude model's gravity, ball-mass and time scales (optionally its damping) by
//!    Levenberg–Marquardt on `calibration_throws` real throws spread over the distances
//!    reached; copy the real table into a simulated learner on the calibrated model and run
//!    `sim_trials` GFI trials there; pick the `executed` simulated throws of largest predicted
//!    gain (half for range: the longest beyond the real table's; half for effort: the largest
//!    saving against the real table's best entry at medium distances) and execute them on
//!    reality.
//! 3. At every `executed` real trials, both arms are evaluated on the noiseless instance: the
//!    learned range (the largest distance d such that every goal from the shortest teacher
//!    throw to d on a 1 cm grid is hit within 1 cm by the bracketing lookup, executed) and the
//!    mean best-entry effort over the medium distances (the middle third of the range learned
//!    after `real_trials`).

pub mod residual;
pub mod structural;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

use serde::{Deserialize, Serialize};

use gfi_core::{
    ActionBounds, GfiConfig, GoalChoice, Learner, LearnerConfig, Method, Outcome, Penalty, Plant,
    PlantFailure, Region, query,
};
use thrower_flex::{ACTION_DIM, Dissipation, FlexConfig, FlexThrower};

use crate::error::ExperimentError;
use crate::protocol::{ProtocolPlant, drive_with, seed_with};
use crate::stats::{Cell, learned_range};

/// The crude model's segments (the paper's N = 3).
pub const CRUDE_SEGMENTS: usize = 3;

/// Everything a sim-to-real run depends on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimToRealConfig {
    /// Master seed.
    pub master_seed: u64,
    /// Independent runs (seeds).
    pub runs: usize,
    /// Real trials before the first round of mental practice (the paper's 100), teachers
    /// included.
    pub real_trials: u64,
    /// Real throws the model is calibrated on (the paper's 5).
    pub calibration_throws: usize,
    /// Which real throws the model is calibrated on.
    pub calibration_choice: CalibrationChoice,
    /// Also fit the damping (a scale on the Rayleigh coefficient).
    pub fit_damping: bool,
    /// The weak prior of the fit toward the model as it is (cm of residual per unit of
    /// log-scale; 0 for none): with 5 throws and 3 scales the fit is nearly singular along
    /// some directions, which the prior pins without biting where the data speak (the paper's
    /// gravity × 0.5 costs 0.69 × this).
    pub prior_cm: f64,
    /// Simulated GFI trials per round (the paper's 2000).
    pub sim_trials: u64,
    /// Simulated throws executed on reality per round (the paper's 25).
    pub executed: usize,
    /// Rounds of calibrate → practise → execute.
    pub rounds: usize,
    /// Camera noise of the real plant (mm).
    pub noise_mm: f64,
    /// Per-trial timeout for the real plant (s).
    pub timeout_s: f64,
    /// The learner, on reality and in simulation.
    pub gfi: GfiConfig,
    /// Its goal choice: a range not known in advance (the flexible PUMA experiment's).
    pub goal: GoalChoice,
    /// The crude model's simulated time (s): the defaults of thrower-flex (N = 3, variant P,
    /// the paper's model) but for a 3 s horizon, since slow throws land after the paper's 2 s.
    pub crude_horizon_s: f64,
    /// The practice arms, each against reality alone: the paper's recipe, ours, or both.
    pub recipes: Vec<Recipe>,
    /// Our recipe's settings.
    pub ours: OursConfig,
}

/// How mental practice is done.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Recipe {
    /// The paper's: the crude model's gravity, ball-mass and time scales fitted on a few real
    /// throws; practice on it; the `executed` simulated throws of largest predicted gain.
    Paper,
    /// Ours: the structural parameters fitted on informative throws
    /// ([`structural::calibrate_structure`]), a residual model of the model's error on every
    /// real throw ([`residual::ResidualModel`]), practice on the corrected model, and the
    /// throws executed chosen by the corrected prediction and its uncertainty.
    Ours,
}

impl Recipe {
    /// Its name in reports and in `results.json`'s verdict.
    pub fn name(self) -> &'static str {
        match self {
            Recipe::Paper => "paper",
            Recipe::Ours => "ours",
        }
    }
}

/// Our recipe's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OursConfig {
    /// The model calibrated and practised on.
    pub model: structural::ModelKind,
    /// The model's simulated time (s).
    pub horizon_s: f64,
    /// Real throws the structure is fitted on (the most informative of the table's).
    pub calibration_throws: usize,
    /// The structural fit's settings.
    pub fit: structural::FitConfig,
    /// A simulated throw is trusted when its corrected prediction's standard deviation is at
    /// most this (cm).
    pub trust_cm: f64,
    /// Spacing of the range targets beyond the real table's longest throw (mm): the range is
    /// extended contiguously, as the learned range counts it, not by the longest prediction.
    pub range_step_mm: f64,
    /// Share of the executed throws spent on exploration: the longest untrusted predictions,
    /// counted in the budget, so that the residual model learns where practice wants to go.
    pub explore_share: f64,
}

impl OursConfig {
    /// The defaults: the crude model over 3 s, 16 calibration throws, trust at 10 cm, range
    /// targets 2 cm apart, a fifth of the executed throws for exploration.
    pub fn full() -> Self {
        Self {
            model: structural::ModelKind::Crude,
            horizon_s: 3.0,
            calibration_throws: 16,
            fit: structural::FitConfig::default(),
            trust_cm: 10.0,
            range_step_mm: 20.0,
            explore_share: 0.2,
        }
    }
}

impl SimToRealConfig {
    /// The paper's numbers: 100 real trials, 5 calibration throws, 2000 simulated trials, 25
    /// executed, here for 4 rounds (real budgets 100, 125, 150, 175, 200) and 10 seeds, with
    /// both recipes.
    pub fn full() -> Self {
        Self {
            master_seed: 1994,
            runs: 10,
            real_trials: 100,
            calibration_throws: 5,
            calibration_choice: CalibrationChoice::Spread,
            fit_damping: false,
            prior_cm: 5.0,
            sim_trials: 2000,
            executed: 25,
            rounds: 4,
            noise_mm: 3.0,
            timeout_s: 60.0,
            gfi: GfiConfig::open_range(),
            goal: GoalChoice::OpenFrontier {
                axis: 0,
                step_fraction: 0.05,
                min_step: 50.0,
                frontier_share: 0.5,
            },
            crude_horizon_s: 3.0,
            recipes: vec![Recipe::Paper, Recipe::Ours],
            ours: OursConfig::full(),
        }
    }

    /// The quick variant for CI: 1 seed per reality, 40 real trials, 2 rounds of 300 simulated
    /// trials and 8 executed throws, our fit on 10 throws.
    pub fn quick() -> Self {
        let full = Self::full();
        Self {
            runs: 1,
            real_trials: 40,
            sim_trials: 300,
            executed: 8,
            rounds: 2,
            ours: OursConfig { calibration_throws: 10, ..full.ours },
            ..full
        }
    }

    /// Checks the settings before anything runs. Each setting is checked against its own range
    /// before any relation to another, and an error names the setting that is wrong, why, and
    /// the other setting's value where two constrain each other.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        let bad = |name: &'static str, value: f64, reason: String| {
            Err(ExperimentError::InvalidConfig { name, value, reason })
        };
        let max_runs = 1usize << 16;
        if self.runs == 0 || self.runs > max_runs {
            return bad("runs", self.runs as f64, format!("must be from 1 to {max_runs}"));
        }
        let max_trials = 1u64 << 20;
        if self.real_trials < 10 || self.real_trials > max_trials {
            return bad(
                "real_trials",
                self.real_trials as f64,
                format!("must be from 10 to {max_trials}"),
            );
        }
        if self.calibration_throws < 3 || self.calibration_throws > 64 {
            return bad(
                "calibration_throws",
                self.calibration_throws as f64,
                "must be from 3 to 64".into(),
            );
        }
        if self.fit_damping && self.calibration_throws < 4 {
            return bad(
                "calibration_throws",
                self.calibration_throws as f64,
                "must be at least 4 with fit_damping = true (four scales are fitted)".into(),
            );
        }
        if self.sim_trials > max_trials {
            return bad(
                "sim_trials",
                self.sim_trials as f64,
                format!("must be at most {max_trials}"),
            );
        }
        let max_executed = 1usize << 12;
        if self.executed < 2 || self.executed > max_executed {
            return bad(
                "executed",
                self.executed as f64,
                format!("must be from 2 to {max_executed} (half for range, half for effort)"),
            );
        }
        if self.rounds == 0 || self.rounds > 64 {
            return bad("rounds", self.rounds as f64, "must be from 1 to 64".into());
        }
        if !(self.prior_cm.is_finite() && self.prior_cm >= 0.0) {
            return bad("prior_cm", self.prior_cm, "must be finite and >= 0".into());
        }
        if !(self.noise_mm.is_finite() && self.noise_mm >= 0.0) {
            return bad("noise_mm", self.noise_mm, "must be finite and >= 0".into());
        }
        if !(self.timeout_s.is_finite() && self.timeout_s > 0.0 && self.timeout_s <= 1e6) {
            return bad("timeout_s", self.timeout_s, "must lie in (0, 1e6] (s)".into());
        }
        if !(self.crude_horizon_s.is_finite() && self.crude_horizon_s > 0.0) {
            return bad(
                "crude_horizon_s",
                self.crude_horizon_s,
                "must be finite and > 0 (s)".into(),
            );
        }
        if self.recipes.is_empty() {
            return bad("recipes", 0.0, "must name at least one recipe (paper, ours)".into());
        }
        if self.recipes.windows(2).any(|w| w[0] >= w[1]) {
            return bad(
                "recipes",
                self.recipes.len() as f64,
                "must be distinct and in the order paper, ours".into(),
            );
        }
        let o = &self.ours;
        if !(o.horizon_s.is_finite() && o.horizon_s > 0.0) {
            return bad("ours.horizon_s", o.horizon_s, "must be finite and > 0 (s)".into());
        }
        if o.calibration_throws < 4 || o.calibration_throws > 256 {
            return bad(
                "ours.calibration_throws",
                o.calibration_throws as f64,
                "must be from 4 to 256".into(),
            );
        }
        if !(o.fit.prior_cm.is_finite() && o.fit.prior_cm > 0.0) {
            return bad(
                "ours.fit.prior_cm",
                o.fit.prior_cm,
                "must be finite and > 0 (the prior keeps what the throws cannot see)".into(),
            );
        }
        if o.fit.patience == 0 || o.fit.patience > 1000 {
            return bad(
                "ours.fit.patience",
                o.fit.patience as f64,
                "must be from 1 to 1000".into(),
            );
        }
        if !(o.trust_cm.is_finite() && o.trust_cm > 0.0) {
            return bad("ours.trust_cm", o.trust_cm, "must be finite and > 0 (cm)".into());
        }
        if !(o.range_step_mm.is_finite() && o.range_step_mm >= 1.0 && o.range_step_mm <= 1000.0) {
            return bad("ours.range_step_mm", o.range_step_mm, "must lie in [1, 1000] (mm)".into());
        }
        if !(o.explore_share.is_finite() && (0.0..1.0).contains(&o.explore_share)) {
            return bad(
                "ours.explore_share",
                o.explore_share,
                "must lie in [0, 1): some executed throws must be trusted ones".into(),
            );
        }
        self.crude().validate()?;
        o.model.config(o.horizon_s).validate()?;
        let mut c =
            LearnerConfig::new(Method::Gfi(self.gfi.clone()), Region::new(vec![0.0], vec![1.0]), 0);
        c.goal = self.goal.clone();
        c.validate(1, ACTION_DIM)?;
        Ok(())
    }
}

impl SimToRealConfig {
    /// The crude model's configuration.
    pub fn crude(&self) -> FlexConfig {
        FlexConfig { horizon: self.crude_horizon_s, ..FlexConfig::default() }
    }
}

/// Which real throws calibrate the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum CalibrationChoice {
    /// Throws at evenly spaced quantiles of the distances reached: the whole range at once.
    Spread,
    /// The most recent throws: where the learner works now (after a round, the executed
    /// simulated throws, where the model was wrong) — the paper's "fit these parameters
    /// separately for different regions of the action space", one region at a time.
    Recent,
}

/// The scales the calibration fits (1 = the crude model as it is).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Scales {
    /// Gravity × this.
    pub gravity: f64,
    /// Ball mass × this.
    pub ball_mass: f64,
    /// Time runs this much faster: the command plays with steps T/s and velocities ×s (the same
    /// joint travel), the paper's "speeding up time by 10 %" being 1.1.
    pub time: f64,
    /// The Rayleigh coefficient × this (1 unless the damping is fitted).
    pub damping: f64,
}

impl Scales {
    /// The uncalibrated model.
    pub const ONE: Scales = Scales { gravity: 1.0, ball_mass: 1.0, time: 1.0, damping: 1.0 };
}

/// The crude model with scales applied.
#[derive(Debug, Clone)]
pub struct CrudeModel {
    base: FlexConfig,
}

impl CrudeModel {
    /// The model of `base`.
    pub fn new(base: FlexConfig) -> Self {
        Self { base }
    }

    /// The configuration with `s` applied.
    pub fn config(&self, s: &Scales) -> FlexConfig {
        let mut c = self.base.clone();
        c.gravity *= s.gravity;
        c.ball_mass *= s.ball_mass;
        c.step_time /= s.time;
        c.velocity_limits = c.velocity_limits.map(|v| v * s.time);
        c.interpolation = match c.interpolation {
            puma_rccl::Interpolation::Cubic { tau } => {
                puma_rccl::Interpolation::Cubic { tau: tau / s.time }
            }
            puma_rccl::Interpolation::Quintic { tau } => {
                puma_rccl::Interpolation::Quintic { tau: tau / s.time }
            }
            other => other,
        };
        c.stick.dissipation = match c.stick.dissipation {
            Dissipation::None => Dissipation::None,
            Dissipation::PerSegment { c1 } => Dissipation::PerSegment { c1: c1 * s.damping },
            Dissipation::Retardation { tau_d } => {
                Dissipation::Retardation { tau_d: tau_d * s.damping }
            }
            Dissipation::FirstModeRatio { zeta } => {
                Dissipation::FirstModeRatio { zeta: (zeta * s.damping).min(0.99) }
            }
        };
        c
    }

    /// A thrower of the scaled model.
    pub fn thrower(&self, s: &Scales) -> Result<ScaledThrower, ExperimentError> {
        Ok(ScaledThrower {
            scaled: FlexThrower::new(self.config(s))?,
            plain: FlexThrower::new(self.base.clone())?,
            time: s.time,
        })
    }
}

/// A plant of the calibrated crude model: commands play sped up by the time scale; the effort
/// is the command's own (the paper's sum of squared accelerations at its 200 ms steps), as the
/// real plant reports it.
pub struct ScaledThrower {
    scaled: FlexThrower<CRUDE_SEGMENTS>,
    plain: FlexThrower<CRUDE_SEGMENTS>,
    time: f64,
}

impl ScaledThrower {
    /// Where command `a` lands on the scaled model (mm), or `None` if it does not.
    pub fn landing(&mut self, a: &[f64; ACTION_DIM]) -> Option<f64> {
        let sped: [f64; ACTION_DIM] = a.map(|v| v * self.time);
        self.scaled.throw(&sped).ok().map(|r| r.landing_mm)
    }
}

impl Plant<1, ACTION_DIM> for ScaledThrower {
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

/// A calibration's outcome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// The fitted scales.
    pub scales: Scales,
    /// Standard errors of the fitted scales (from the Jacobian at the solution, with the
    /// residual variance; NaN with no degree of freedom left).
    pub std_errors: Scales,
    /// Condition number of the data's Jacobian at the solution (largest over smallest singular
    /// value; the prior's rows left out).
    pub condition: f64,
    /// Mean |model − real| on the calibration throws before and after (cm).
    pub error_before_cm: f64,
    /// After.
    pub error_after_cm: f64,
    /// Mean |model − real| on the held-out throws (the real throws farthest in action space
    /// from the calibration set) before and after (cm).
    pub held_out_before_cm: f64,
    /// After.
    pub held_out_after_cm: f64,
    /// Residual evaluations the fit used.
    pub evaluations: usize,
    /// Why Levenberg–Marquardt stopped.
    pub termination: String,
}

/// A real throw: command and measured landing (mm).
pub type RealThrow = ([f64; ACTION_DIM], f64);

/// The residuals (model − real, cm) of `throws` at log-scales `x` (gravity, mass, time[,
/// damping]); a throw the model does not land counts as landing at 0.
fn residuals(model: &CrudeModel, x: &[f64], throws: &[RealThrow]) -> Option<Vec<f64>> {
    let s = scales_of(x);
    let mut t = model.thrower(&s).ok()?;
    Some(throws.iter().map(|(a, real)| (t.landing(a).unwrap_or(0.0) - real) / 10.0).collect())
}

fn scales_of(x: &[f64]) -> Scales {
    Scales {
        gravity: x[0].exp(),
        ball_mass: x[1].exp(),
        time: x[2].exp(),
        damping: x.get(3).map_or(1.0, |d| d.exp()),
    }
}

fn mean_abs(r: &[f64]) -> f64 {
    r.iter().map(|v| v.abs()).sum::<f64>() / r.len().max(1) as f64
}

/// The least-squares problem for levenberg-marquardt: parameters are log-scales (so every
/// scale stays positive), residuals in cm, the Jacobian by central differences.
struct Fit<'a> {
    model: &'a CrudeModel,
    throws: &'a [RealThrow],
    prior_cm: f64,
    x: nalgebra_034::DVector<f64>,
    evaluations: std::cell::Cell<usize>,
}

const FD_STEP: f64 = 1e-4;

impl Fit<'_> {
    fn jacobian_at(&self, x: &[f64]) -> Option<nalgebra_034::DMatrix<f64>> {
        let (m, n) = (self.throws.len(), x.len());
        let mut j = nalgebra_034::DMatrix::<f64>::zeros(m + n, n);
        for k in 0..n {
            let (mut up, mut down) = (x.to_vec(), x.to_vec());
            up[k] += FD_STEP;
            down[k] -= FD_STEP;
            let (ru, rd) = (
                residuals(self.model, &up, self.throws)?,
                residuals(self.model, &down, self.throws)?,
            );
            self.evaluations.set(self.evaluations.get() + 2);
            for i in 0..m {
                j[(i, k)] = (ru[i] - rd[i]) / (2.0 * FD_STEP);
            }
            j[(m + k, k)] = self.prior_cm;
        }
        Some(j)
    }
}

impl levenberg_marquardt::LeastSquaresProblem<f64, nalgebra_034::Dyn, nalgebra_034::Dyn>
    for Fit<'_>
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
        self.evaluations.set(self.evaluations.get() + 1);
        let mut r = residuals(self.model, self.x.as_slice(), self.throws)?;
        r.extend(self.x.iter().map(|x| self.prior_cm * x));
        Some(nalgebra_034::DVector::from_vec(r))
    }
    fn jacobian(&self) -> Option<nalgebra_034::DMatrix<f64>> {
        self.jacobian_at(self.x.as_slice())
    }
}

/// Calibrates `model` on `throws` (and reports its errors on `held_out`) by
/// Levenberg–Marquardt over the log-scales of gravity, ball mass and time (and damping), with
/// a weak prior toward the model as it is (`prior_cm` of residual per unit log-scale, one row
/// per scale; 0 for a plain fit). The
/// model is integrated at a tolerance of 1e-10 during the fit, so that the finite differences
/// of the Jacobian see the model and not its integration error (at the default 1e-6 the fit
/// stalls on that noise, 0.1 cm from the data, with the scales off by up to 30 %).
pub fn calibrate(
    model: &CrudeModel,
    throws: &[RealThrow],
    held_out: &[RealThrow],
    fit_damping: bool,
    prior_cm: f64,
) -> Result<Calibration, ExperimentError> {
    if !(prior_cm.is_finite() && prior_cm >= 0.0) {
        return Err(ExperimentError::InvalidConfig {
            name: "prior_cm",
            value: prior_cm,
            reason: "must be finite and >= 0".into(),
        });
    }
    let tight = CrudeModel::new(FlexConfig {
        tolerance: model.base.tolerance.min(1e-10),
        ..model.base.clone()
    });
    let model = &tight;
    let n = if fit_damping { 4 } else { 3 };
    if throws.len() < n {
        return Err(ExperimentError::InvalidConfig {
            name: "calibration_throws",
            value: throws.len() as f64,
            reason: format!(
                "the calibration fits {n} scales{}: it needs at least {n} throws",
                if fit_damping { " (fit_damping = true)" } else { "" }
            ),
        });
    }
    let zero = vec![0.0; n];
    let before = residuals(model, &zero, throws).ok_or_else(|| ExperimentError::InvalidConfig {
        name: "crude model",
        value: model.base.horizon,
        reason: "cannot be built at this horizon (thrower-flex refuses its configuration)".into(),
    })?;
    let held_before = residuals(model, &zero, held_out).unwrap_or_default();
    let fit = Fit {
        model,
        throws,
        prior_cm,
        x: nalgebra_034::DVector::from_vec(zero),
        evaluations: std::cell::Cell::new(0),
    };
    let (fit, report) = levenberg_marquardt::LevenbergMarquardt::new().minimize(fit);
    let x: Vec<f64> = fit.x.as_slice().to_vec();
    let after = residuals(model, &x, throws).unwrap_or_else(|| before.clone());
    let held_after = residuals(model, &x, held_out).unwrap_or_default();
    // Uncertainty: cov(x) = s² (JᵀJ)⁻¹ with s² = RSS/(m − n); scales s = eˣ, so σ_s ≈ s·σ_x.
    let (mut std_x, mut condition) = (vec![f64::NAN; n], f64::NAN);
    if let Some(j) = fit.jacobian_at(&x) {
        let j = nalgebra::DMatrix::<f64>::from_fn(j.nrows(), j.ncols(), |r, c| j[(r, c)]);
        // The data's conditioning (the prior's rows left out); the uncertainty with them.
        let sv = j.rows(0, throws.len()).clone_owned().svd(false, false).singular_values;
        let (hi, lo) = (sv.max(), sv.min());
        condition = if lo > 0.0 { hi / lo } else { f64::INFINITY };
        let dof = throws.len().saturating_sub(n);
        if dof > 0
            && let Some(inv) = (j.transpose() * &j).try_inverse()
        {
            let s2 = after.iter().map(|r| r * r).sum::<f64>() / dof as f64;
            std_x = (0..n).map(|k| (s2 * inv[(k, k)]).max(0.0).sqrt()).collect();
        }
    }
    let scales = scales_of(&x);
    let std_of = |k: usize, s: f64| std_x.get(k).map_or(0.0, |e| e * s);
    Ok(Calibration {
        scales,
        std_errors: Scales {
            gravity: std_of(0, scales.gravity),
            ball_mass: std_of(1, scales.ball_mass),
            time: std_of(2, scales.time),
            damping: if fit_damping { std_of(3, scales.damping) } else { 0.0 },
        },
        condition,
        error_before_cm: mean_abs(&before),
        error_after_cm: mean_abs(&after),
        held_out_before_cm: mean_abs(&held_before),
        held_out_after_cm: mean_abs(&held_after),
        evaluations: fit.evaluations.get(),
        termination: format!("{:?}", report.termination),
    })
}

/// The learned range of `learner`'s table ([`crate::stats::learned_range`], the flexible PUMA
/// experiment's measure): the largest distance d (mm) such that every goal from `start` to d
/// on a 10 mm grid is hit within 10 mm by the bracketing lookup, executed on `truth` (the
/// paper's robot "consistently hits a 2 cm screw placed upright anywhere within its learned
/// range"); a goal the lookup cannot answer is a miss, and `start` itself missed gives
/// `start` − 10 mm. The scan ends a goal past the table's longest result.
pub fn table_range<P: Plant<1, ACTION_DIM>>(
    learner: &Learner<1, ACTION_DIM>,
    truth: &mut P,
    start: f64,
) -> f64 {
    let bounds = truth.bounds();
    let penalty = learner.config().penalty;
    let span = (learner.table().extent(0) + 10.0 - start).max(0.0);
    let max_goals = (span / 10.0).floor() as usize + 1;
    let scan = learned_range(start, 10.0, 10.0, max_goals, |d| {
        let b = query::bracketed_action(learner.table(), &[d], &penalty, 32, &bounds).ok()?;
        truth.execute(&b.action).ok().map(|o| (o.result[0], o.effort))
    });
    scan.end.unwrap_or(start - 10.0)
}

/// The mean best-entry effort over goals in [lo, hi] (10 mm grid).
fn band_effort(learner: &Learner<1, ACTION_DIM>, lo: f64, hi: f64) -> Result<f64, ExperimentError> {
    let penalty = Penalty::default();
    let mut goals = Vec::new();
    let mut d = lo;
    while d <= hi {
        goals.push(d);
        d += 10.0;
    }
    let mut sum = 0.0;
    for g in &goals {
        let b = query::best_entry(learner.table(), &[*g], &penalty)?;
        sum += learner.table().entries()[b.index].effort;
    }
    Ok(sum / goals.len().max(1) as f64)
}

/// One evaluation of a learner.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Real trials so far (teachers included).
    pub real_trials: u64,
    /// The learned range (mm), from the shortest teacher throw.
    pub range_mm: f64,
    /// The longest real throw in the table (mm).
    pub longest_mm: f64,
    /// The mean best-entry effort over the medium distances.
    pub medium_effort: f64,
}

/// Why a simulated throw was executed on reality.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Purpose {
    /// Predicted beyond the real table's longest throw.
    Range,
    /// Predicted to fill a hole of the real table inside its range.
    Hole,
    /// Predicted to save effort at a medium distance.
    Effort,
    /// An exploration throw: untrusted, executed to learn the model's error where practice
    /// wants to go (counted in the budget).
    Explore,
    /// Filling the round's budget when too few throws qualified.
    Fill,
}

/// One simulated throw executed on reality.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Executed {
    /// The arm's predicted landing (mm): the calibrated model's for the paper's recipe, the
    /// corrected one (model + residual mean) for ours.
    pub predicted_mm: f64,
    /// The calibrated model's own prediction (mm), before any correction.
    pub model_mm: f64,
    /// The prediction's standard deviation (mm), where the recipe has one.
    pub sigma_mm: Option<f64>,
    /// The real landing (mm), `None` when the real plant failed.
    pub real_mm: Option<f64>,
    /// Why it was executed.
    pub purpose: Purpose,
    /// Its action distance to the nearest calibration throw (bounds' half-widths).
    pub distance: f64,
}

/// The residual model of a round, summarised.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ResidualSummary {
    /// Points it was fitted to.
    pub points: usize,
    /// Its hyperparameters.
    pub hyper: residual::Hyper,
}

/// What one round of mental practice did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Round {
    /// The paper's recipe's calibration (its three scales).
    pub calibration: Option<Calibration>,
    /// Our recipe's structural calibration.
    pub structural: Option<structural::StructuralFit>,
    /// Our recipe's residual model in use after this round's fit.
    pub residual: Option<ResidualSummary>,
    /// Why no new residual model was fitted this round, if none was (the previous one stays).
    pub residual_fallback: Option<residual::ResidualFallback>,
    /// Mean |real − prediction| over every real throw of the table before the round (cm):
    /// the calibrated model's alone, and corrected by the residual model in leave-one-out
    /// (ours only).
    pub table_error_model_cm: f64,
    /// With the residual model, leave-one-out (NaN without one).
    pub table_error_corrected_cm: f64,
    /// Goals inside the real table's range whose operation-mode answer the corrected model
    /// predicted to miss by more than 5 mm (ours only).
    pub lookup_misses: usize,
    /// The executed throws.
    pub executed: Vec<Executed>,
    /// Mean |predicted − real| over the executed throws (cm).
    pub prediction_error_cm: f64,
    /// Mean signed (real − predicted) (cm): negative when reality throws shorter.
    pub prediction_bias_cm: f64,
    /// The same for the executed throws nearer to and farther from the calibration set than
    /// their median action distance (cm).
    pub prediction_error_near_cm: f64,
    /// Farther.
    pub prediction_error_far_cm: f64,
    /// Wall time of the simulated trials (s).
    pub sim_seconds: f64,
}

/// One practice arm of one seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Arm {
    /// Its recipe.
    pub recipe: Recipe,
    /// Its evaluations (the first is shared with reality alone).
    pub evaluations: Vec<Evaluation>,
    /// Its rounds.
    pub rounds: Vec<Round>,
}

/// One seed's results on one reality.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Run {
    /// Run index.
    pub run: usize,
    /// The medium distances (mm): the middle third of the range learned after the first phase.
    pub medium_band: [f64; 2],
    /// Reality alone, at every evaluation.
    pub alone: Vec<Evaluation>,
    /// The practice arms, in the configuration's order of recipes.
    pub arms: Vec<Arm>,
}

/// Every run on one reality.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RealityRuns {
    /// The reality's name, from its hello.
    pub reality: String,
    /// The command that started it.
    pub command: String,
    /// Every run.
    pub runs: Vec<Run>,
}

/// One quantity of practice − alone over the runs, at one real budget.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Paired {
    /// Mean of practice − alone (cm for range and longest throw, % for effort).
    pub mean: f64,
    /// Runs where practice was better.
    pub better: usize,
    /// Where it was worse.
    pub worse: usize,
    /// Tied (ranges and throws within 1 mm, efforts within 0.1 %).
    pub tied: usize,
}

/// The verdict at one real budget for one recipe on one reality.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BudgetVerdict {
    /// Real trials (teachers included).
    pub real_trials: u64,
    /// Learned range, practice − alone (cm).
    pub range_cm: Paired,
    /// Longest real throw, practice − alone (cm).
    pub longest_cm: Paired,
    /// Medium-distance effort, (practice − alone) / alone (%): negative saves effort.
    pub medium_effort_pct: Paired,
    /// Median |real − predicted| of the executed throws so far (cm).
    pub prediction_median_cm: f64,
    /// Their 90th percentile (cm).
    pub prediction_p90_cm: f64,
    /// Whether the issue's goal holds here: range better in ≥ 80 % of runs and by ≥ 20 cm on
    /// average, no effort cost on average, prediction median ≤ 10 cm.
    pub goal_met: bool,
}

/// The whole experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimToReal {
    /// Configuration.
    pub config: SimToRealConfig,
    /// Every reality's runs.
    pub realities: Vec<RealityRuns>,
    /// Per reality (by name), per recipe (by name): the verdict after every real budget.
    pub verdict: BTreeMap<String, BTreeMap<String, Vec<BudgetVerdict>>>,
}

/// The third reality's arguments to `gfi-reality`: a softer block (12 N·m/rad against the
/// stand-in's 30) with three times its damping, so that no setting is tuned to one clamp.
pub const OTHER_BLOCK: [&str; 4] = ["--clamp-stiffness", "12", "--clamp-damping", "0.012"];

/// How to start the real plant.
#[derive(Debug, Clone, PartialEq)]
pub struct RealityCommand {
    /// The program (the `gfi-reality` binary).
    pub program: PathBuf,
    /// Extra arguments.
    pub args: Vec<String>,
}

impl RealityCommand {
    /// The two stand-in realities: `gfi-reality` beside the running executable on its own
    /// block, and on [`OTHER_BLOCK`] (another clamp stiffness and damping).
    pub fn stand_ins() -> Result<Vec<Self>, ExperimentError> {
        let own = Self::beside_current_exe()?;
        let mut other = own.clone();
        other.args = OTHER_BLOCK.iter().map(|s| s.to_string()).collect();
        Ok(vec![own, other])
    }

    /// Parses `PROGRAM ARG …` (split on whitespace; the program alone is the usual case).
    pub fn parse(spec: &str) -> Result<Self, ExperimentError> {
        let mut words = spec.split_whitespace().map(String::from);
        let program = words.next().ok_or_else(|| ExperimentError::InvalidConfig {
            name: "reality",
            value: 0.0,
            reason: "an empty reality command".into(),
        })?;
        Ok(Self { program: PathBuf::from(program), args: words.collect() })
    }

    /// The command as a line of text.
    pub fn display(&self) -> String {
        std::iter::once(self.program.display().to_string())
            .chain(self.args.iter().cloned())
            .collect::<Vec<_>>()
            .join(" ")
    }

    /// `gfi-reality` beside the running executable (cargo puts every binary of the workspace
    /// in one directory).
    pub fn beside_current_exe() -> Result<Self, ExperimentError> {
        let exe = std::env::current_exe().map_err(|source| ExperimentError::Io {
            op: "locate the running program",
            path: PathBuf::from("."),
            source,
        })?;
        let program = exe.with_file_name(format!("gfi-reality{}", std::env::consts::EXE_SUFFIX));
        Ok(Self { program, args: Vec::new() })
    }

    fn spawn(
        &self,
        seed: u64,
        noise_mm: f64,
        timeout: Duration,
    ) -> Result<ProtocolPlant<1, ACTION_DIM>, ExperimentError> {
        let mut args = self.args.clone();
        args.extend(["--seed".into(), seed.to_string(), "--noise-mm".into(), noise_mm.to_string()]);
        ProtocolPlant::spawn(
            &self.program.to_string_lossy(),
            &args,
            crate::protocol::PlantTimeouts::trial(timeout),
        )
    }
}

fn evaluate(
    l: &Learner<1, ACTION_DIM>,
    truth: &mut ProtocolPlant<1, ACTION_DIM>,
    start: f64,
    band: [f64; 2],
) -> Result<Evaluation, ExperimentError> {
    Ok(Evaluation {
        real_trials: l.iteration(),
        range_mm: table_range(l, truth, start),
        longest_mm: l.table().extent(0),
        medium_effort: band_effort(l, band[0], band[1])?,
    })
}

/// Squared distance between two commands, scaled by the bounds' half-widths.
fn action_distance(b: &ActionBounds, x: &[f64; ACTION_DIM], y: &[f64; ACTION_DIM]) -> f64 {
    (0..ACTION_DIM)
        .map(|i| {
            let h = 0.5 * (b.upper()[i] - b.lower()[i]);
            ((x[i] - y[i]) / h).powi(2)
        })
        .sum::<f64>()
        .sqrt()
}

/// The calibration throws: `k` successful real throws at evenly spaced quantiles of their
/// landing distances; the held-out ones: the `k` others farthest in action space from them.
fn calibration_sets(
    l: &Learner<1, ACTION_DIM>,
    k: usize,
    choice: CalibrationChoice,
) -> (Vec<RealThrow>, Vec<RealThrow>) {
    let b = l.bounds().clone();
    let mut ok: Vec<RealThrow> =
        l.table().entries().iter().filter_map(|e| e.result.map(|r| (e.action, r[0]))).collect();
    if ok.is_empty() {
        return (Vec::new(), Vec::new());
    }
    let picks: Vec<usize> = match choice {
        CalibrationChoice::Spread => {
            ok.sort_by(|x, y| x.1.total_cmp(&y.1));
            (0..k).map(|i| ((i as f64 + 0.5) / k as f64 * ok.len() as f64) as usize).collect()
        }
        CalibrationChoice::Recent => (ok.len().saturating_sub(k)..ok.len()).collect(),
    };
    let cal: Vec<RealThrow> = picks.iter().map(|&i| ok[i.min(ok.len() - 1)]).collect();
    let mut rest: Vec<(f64, RealThrow)> = ok
        .iter()
        .enumerate()
        .filter(|(i, _)| !picks.contains(i))
        .map(|(_, t)| {
            (cal.iter().map(|c| action_distance(&b, &t.0, &c.0)).fold(f64::INFINITY, f64::min), *t)
        })
        .collect();
    rest.sort_by(|x, y| y.0.total_cmp(&x.0));
    (cal, rest.into_iter().take(k).map(|x| x.1).collect())
}

/// The corrected model: the structural model's landing plus the residual model's mean.
struct CorrectedPlant<'a> {
    model: structural::StructuralThrower,
    residual: Option<&'a residual::ResidualModel>,
}

impl Plant<1, ACTION_DIM> for CorrectedPlant<'_> {
    fn bounds(&self) -> ActionBounds {
        self.model.bounds()
    }
    fn execute(&mut self, a: &[f64; ACTION_DIM]) -> Result<Outcome<1>, PlantFailure> {
        let mut o = self.model.execute(a)?;
        if let Some(r) = self.residual {
            o.result[0] += 10.0 * r.mean(a);
        }
        Ok(o)
    }
    fn predicted_effort(&self, a: &[f64; ACTION_DIM]) -> Option<f64> {
        self.model.predicted_effort(a)
    }
    fn effort_gradient(&self, a: &[f64; ACTION_DIM]) -> Option<[f64; ACTION_DIM]> {
        self.model.effort_gradient(a)
    }
}

/// The successful real throws of a table.
fn real_throws(l: &Learner<1, ACTION_DIM>) -> Vec<RealThrow> {
    l.table().entries().iter().filter_map(|e| e.result.map(|r| (e.action, r[0]))).collect()
}

/// The held-out throws for a calibration set: the `k` others farthest from it in action space.
fn held_out(b: &ActionBounds, throws: &[RealThrow], picks: &[usize], k: usize) -> Vec<RealThrow> {
    let mut rest: Vec<(f64, RealThrow)> = throws
        .iter()
        .enumerate()
        .filter(|(i, _)| !picks.contains(i))
        .map(|(_, t)| {
            let d = picks
                .iter()
                .map(|&c| action_distance(b, &t.0, &throws[c].0))
                .fold(f64::INFINITY, f64::min);
            (d, *t)
        })
        .collect();
    rest.sort_by(|x, y| y.0.total_cmp(&x.0));
    rest.into_iter().take(k).map(|x| x.1).collect()
}

/// A simulated candidate: (command, corrected prediction mm, σ mm, effort, the model's own
/// prediction mm).
type Candidate = ([f64; ACTION_DIM], f64, f64, f64, f64);

/// A throw chosen for execution: the candidate, why, and its action distance to the nearest
/// calibration throw.
type Chosen = (Candidate, Purpose, f64);

/// The holes of the real table inside its range: goals on the 10 mm grid from `start` to its
/// longest throw with no real landing within 10 mm.
fn holes(throws: &[RealThrow], start: f64) -> Vec<f64> {
    let mut landings: Vec<f64> = throws.iter().map(|t| t.1).collect();
    landings.sort_by(f64::total_cmp);
    let longest = landings.last().copied().unwrap_or(start);
    let mut out = Vec::new();
    let mut g = start;
    while g <= longest {
        let i = landings.partition_point(|x| *x < g);
        let near = [i.checked_sub(1), Some(i)]
            .into_iter()
            .flatten()
            .filter_map(|j| landings.get(j))
            .any(|x| (x - g).abs() <= 10.0);
        if !near {
            out.push(g);
        }
        g += 10.0;
    }
    out
}

/// Our choice of the throws executed on reality (the stated rule, `docs/sim-to-real.md`):
/// a share `explore_share` of the budget for exploration — the untrusted candidates (σ >
/// `trust_cm`) predicted beyond the real table's longest throw, nearest it first, a range step
/// apart; of the rest, trusted candidates only (σ ≤ `trust_cm`): up to half for the holes
/// inside the range, lowest first — grid goals with no real landing within 1 cm and the
/// `lookup_misses` (goals whose operation-mode answer the corrected model predicts to miss by
/// more than 5 mm) — each by its trusted candidate of least penalty within 5 mm; then range
/// targets a range step apart from the real table's longest throw outwards, each by its trusted
/// candidate of least effort within half a step; then medium-distance effort savings against
/// the real table's best entry (largest saving first); whatever is left goes to the trusted
/// candidates of longest prediction, then to any candidate, never the same command twice.
fn pick_trusted(
    real: &Learner<1, ACTION_DIM>,
    candidates: &[Candidate],
    count: usize,
    band: [f64; 2],
    start: f64,
    lookup_misses: &[f64],
    o: &OursConfig,
) -> Result<Vec<(Candidate, Purpose)>, ExperimentError> {
    let penalty = Penalty::default();
    let longest = real.table().extent(0);
    let trust = o.trust_cm * 10.0;
    let step = o.range_step_mm;
    let mut out: Vec<(Candidate, Purpose)> = Vec::new();
    let taken = |out: &[(Candidate, Purpose)], c: &Candidate| {
        out.iter().any(|(x, _)| x.0.map(f64::to_bits) == c.0.map(f64::to_bits))
    };
    let spaced = |out: &[(Candidate, Purpose)], c: &Candidate, p: Purpose, gap: f64| {
        out.iter().filter(|(_, q)| *q == p).all(|(x, _)| (x.1 - c.1).abs() >= gap)
    };
    let explore = ((o.explore_share * count as f64).round() as usize).min(count);
    let mut untrusted: Vec<&Candidate> =
        candidates.iter().filter(|c| c.2 > trust && c.1 > longest).collect();
    untrusted.sort_by(|x, y| x.1.total_cmp(&y.1));
    for c in untrusted {
        if out.len() >= explore {
            break;
        }
        if spaced(&out, c, Purpose::Explore, step) && !taken(&out, c) {
            out.push((*c, Purpose::Explore));
        }
    }
    let trusted: Vec<&Candidate> = candidates.iter().filter(|c| c.2 <= trust).collect();
    // The holes first, lowest first (the learned range ends at its first miss): the grid goals
    // with no real landing within 1 cm and those whose operation-mode answer the corrected
    // model predicts to miss; each by the trusted candidate of least penalty within 5 mm, so
    // that the lookup takes it.
    let mut hole_goals = holes(&real_throws(real), start);
    hole_goals.extend_from_slice(lookup_misses);
    hole_goals.sort_by(f64::total_cmp);
    hole_goals.dedup();
    let hole_quota = out.len() + (count - out.len()) / 2;
    for g in hole_goals {
        if out.len() >= hole_quota {
            break;
        }
        let cost =
            |c: &Candidate| penalty.effort_weight * c.3 + penalty.error_weight * (c.1 - g).abs();
        let best = trusted
            .iter()
            .filter(|c| (c.1 - g).abs() <= 5.0 && !taken(&out, c))
            .min_by(|x, y| cost(x).total_cmp(&cost(y)));
        if let Some(c) = best {
            out.push((**c, Purpose::Hole));
        }
    }
    let farthest = trusted.iter().map(|c| c.1).fold(f64::NEG_INFINITY, f64::max);
    let mut target = longest + step;
    while out.len() < count && target - 0.5 * step <= farthest {
        let best = trusted
            .iter()
            .filter(|c| (c.1 - target).abs() <= 0.5 * step && !taken(&out, c))
            .min_by(|x, y| x.3.total_cmp(&y.3));
        if let Some(c) = best {
            out.push((**c, Purpose::Range));
        }
        target += step;
    }
    let mut savings = Vec::new();
    for c in trusted.iter().filter(|c| c.1 >= band[0] && c.1 <= band[1]) {
        let b = query::best_entry(real.table(), &[c.1], &penalty)?;
        let saving = b.penalty - c.3;
        if saving > 0.0 {
            savings.push((saving, **c));
        }
    }
    savings.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (_, c) in savings {
        if out.len() >= count {
            break;
        }
        if spaced(&out, &c, Purpose::Effort, 10.0) && !taken(&out, &c) {
            out.push((c, Purpose::Effort));
        }
    }
    let mut fill: Vec<&Candidate> = trusted.clone();
    fill.sort_by(|x, y| y.1.total_cmp(&x.1));
    let mut any: Vec<&Candidate> = candidates.iter().collect();
    any.sort_by(|x, y| y.1.total_cmp(&x.1));
    for c in fill.into_iter().chain(any) {
        if out.len() >= count {
            break;
        }
        if !taken(&out, c) {
            out.push((*c, Purpose::Fill));
        }
    }
    Ok(out)
}

/// The goals on the 10 mm grid from `start` to the real table's longest throw whose
/// operation-mode answer (the bracketing lookup of [`table_range`]) `model` predicts to miss by
/// more than 5 mm, or cannot answer.
fn predicted_misses<P: Plant<1, ACTION_DIM>>(
    real: &Learner<1, ACTION_DIM>,
    model: &mut P,
    start: f64,
) -> Vec<f64> {
    let bounds = real.bounds().clone();
    let penalty = real.config().penalty;
    let longest = real.table().extent(0);
    let mut out = Vec::new();
    let mut g = start;
    while g <= longest {
        let hit = query::bracketed_action(real.table(), &[g], &penalty, 32, &bounds)
            .ok()
            .and_then(|b| model.execute(&b.action).ok())
            .is_some_and(|o| (o.result[0] - g).abs() <= 5.0);
        if !hit {
            out.push(g);
        }
        g += 10.0;
    }
    out
}

/// A simulated learner on its own stream that starts from a copy of the real table: every
/// real entry recorded as a seed, failures included.
fn simulated_learner(
    practice: &Learner<1, ACTION_DIM>,
    stream_index: u64,
    bounds: ActionBounds,
) -> Result<Learner<1, ACTION_DIM>, ExperimentError> {
    let mut sc = practice.config().clone();
    sc.stream_index = stream_index;
    let mut sim = Learner::<1, ACTION_DIM>::new(sc, bounds)?;
    for e in practice.table().entries() {
        let outcome = match e.result {
            Some(r) => Ok(Outcome { result: r, effort: e.effort }),
            None => Err(PlantFailure { reason: "failed on reality".into() }),
        };
        sim.record_seed(e.action, outcome)?;
    }
    Ok(sim)
}

/// Our recipe's state carried from round to round.
struct OursState {
    structure: structural::Structure,
    residual: Option<residual::ResidualModel>,
}

/// The residual points: (command, real − model in cm) over `throws`.
fn residual_points(
    t: &mut structural::StructuralThrower,
    throws: &[RealThrow],
) -> Vec<([f64; ACTION_DIM], f64)> {
    throws.iter().filter_map(|(a, r)| t.landing(a).map(|m| (*a, (r - m) / 10.0))).collect()
}

/// Leave-one-out mean |error| of the residual model on its own points (cm): each point
/// predicted by the model fitted to the others at the same hyperparameters would need n fits;
/// the closed form for a Gaussian process gives it at once: r_i − μ_{−i} = α_i / [K⁻¹]_ii.
fn loo_error(points: &[([f64; ACTION_DIM], f64)], m: &residual::ResidualModel) -> f64 {
    let errs: Vec<f64> = (0..points.len()).filter_map(|i| m.loo_residual(i)).collect();
    mean(errs.iter().map(|e| e.abs()))
}

#[allow(clippy::too_many_arguments)]
fn ours_round(
    cfg: &SimToRealConfig,
    model: &structural::StructuralModel,
    state: &mut OursState,
    practice: &Learner<1, ACTION_DIM>,
    stream_index: u64,
    band: [f64; 2],
    start: f64,
) -> Result<(Round, Vec<Chosen>), ExperimentError> {
    let o = &cfg.ours;
    let b = practice.bounds().clone();
    let throws = real_throws(practice);
    let picks = structural::informative_throws(&throws, &b, o.calibration_throws);
    let cal: Vec<RealThrow> = picks.iter().map(|&i| throws[i]).collect();
    let held = held_out(&b, &throws, &picks, o.calibration_throws);
    let fit = structural::calibrate_structure(model, &state.structure, &cal, &held, &o.fit)?;
    state.structure = fit.structure;
    let mut plant = model.thrower(&state.structure)?;
    let points = residual_points(&mut plant, &throws);
    let table_error_model_cm = mean(points.iter().map(|p| p.1.abs()));
    let residual_fallback = match residual::ResidualModel::fit(&points, &b) {
        Ok(m) => {
            state.residual = Some(m);
            None
        }
        Err(e) => Some(e),
    };
    let table_error_corrected_cm = match (&state.residual, &residual_fallback) {
        (Some(m), None) => loo_error(&points, m),
        _ => f64::NAN,
    };
    let residual =
        state.residual.as_ref().map(|m| ResidualSummary { points: m.len(), hyper: m.hyper() });
    let mut corrected = CorrectedPlant { model: plant, residual: state.residual.as_ref() };
    let lookup_misses = predicted_misses(practice, &mut corrected, start);
    let mut sim = simulated_learner(practice, stream_index, corrected.bounds())?;
    let base = sim.iteration() as usize;
    let t0 = std::time::Instant::now();
    sim.run(&mut corrected, cfg.sim_trials)?;
    let sim_seconds = t0.elapsed().as_secs_f64();
    let candidates: Vec<Candidate> = sim.table().entries()[base..]
        .iter()
        .filter_map(|e| {
            let r = e.result?;
            let (mu, sigma) =
                state.residual.as_ref().map_or((0.0, f64::INFINITY), |m| m.predict(&e.action));
            Some((e.action, r[0], 10.0 * sigma, e.effort, r[0] - 10.0 * mu))
        })
        .collect();
    let chosen = pick_trusted(practice, &candidates, cfg.executed, band, start, &lookup_misses, o)?;
    let with_distance = chosen
        .into_iter()
        .map(|(c, p)| {
            let d =
                cal.iter().map(|x| action_distance(&b, &c.0, &x.0)).fold(f64::INFINITY, f64::min);
            (c, p, d)
        })
        .collect();
    let round = Round {
        calibration: None,
        structural: Some(fit),
        residual,
        residual_fallback,
        table_error_model_cm,
        table_error_corrected_cm,
        lookup_misses: lookup_misses.len(),
        executed: Vec::new(),
        prediction_error_cm: f64::NAN,
        prediction_bias_cm: f64::NAN,
        prediction_error_near_cm: f64::NAN,
        prediction_error_far_cm: f64::NAN,
        sim_seconds,
    };
    Ok((round, with_distance))
}

#[allow(clippy::too_many_arguments)]
fn paper_round(
    cfg: &SimToRealConfig,
    model: &CrudeModel,
    practice: &Learner<1, ACTION_DIM>,
    stream_index: u64,
    band: [f64; 2],
) -> Result<(Round, Vec<Chosen>), ExperimentError> {
    let (cal_set, held) =
        calibration_sets(practice, cfg.calibration_throws, cfg.calibration_choice);
    let calibration = calibrate(model, &cal_set, &held, cfg.fit_damping, cfg.prior_cm)?;
    let mut sim_plant = model.thrower(&calibration.scales)?;
    let throws = real_throws(practice);
    let table_error_model_cm = mean(
        throws.iter().filter_map(|(a, r)| sim_plant.landing(a).map(|m| ((r - m) / 10.0).abs())),
    );
    let mut sim = simulated_learner(practice, stream_index, sim_plant.bounds())?;
    let base = sim.iteration();
    let t0 = std::time::Instant::now();
    sim.run(&mut sim_plant, cfg.sim_trials)?;
    let sim_seconds = t0.elapsed().as_secs_f64();
    let picks = pick_promising(practice, &sim, base as usize, cfg.executed, band)?;
    let b = practice.bounds().clone();
    let chosen = picks
        .into_iter()
        .map(|(a, predicted, for_range)| {
            let d =
                cal_set.iter().map(|c| action_distance(&b, &a, &c.0)).fold(f64::INFINITY, f64::min);
            let effort =
                Plant::<1, ACTION_DIM>::predicted_effort(&sim_plant, &a).unwrap_or(f64::NAN);
            let purpose = if for_range { Purpose::Range } else { Purpose::Effort };
            ((a, predicted, f64::NAN, effort, predicted), purpose, d)
        })
        .collect();
    let round = Round {
        calibration: Some(calibration),
        structural: None,
        residual: None,
        residual_fallback: None,
        table_error_model_cm,
        table_error_corrected_cm: f64::NAN,
        lookup_misses: 0,
        executed: Vec::new(),
        prediction_error_cm: f64::NAN,
        prediction_bias_cm: f64::NAN,
        prediction_error_near_cm: f64::NAN,
        prediction_error_far_cm: f64::NAN,
        sim_seconds,
    };
    Ok((round, chosen))
}

fn one_run(
    cfg: &SimToRealConfig,
    reality: &RealityCommand,
    run: usize,
) -> Result<(Run, String), ExperimentError> {
    let timeout = Duration::from_secs_f64(cfg.timeout_s);
    // The real plant's own seed (its camera), drawn from the master seed for this run.
    let draw = gfi_core::rng::uniform01(&mut gfi_core::rng::stream(
        cfg.master_seed,
        "sim-to-real world",
        run as u64,
    ));
    let world_seed = (draw * (1u64 << 53) as f64) as u64;
    let mut real = reality.spawn(world_seed, cfg.noise_mm, timeout)?;
    let mut truth = reality.spawn(world_seed, 0.0, timeout)?;
    let name = real.hello().name.clone();
    let region = real
        .goal_region()
        .ok_or(ExperimentError::PlantHello { reason: "no goal region".into() })?;
    let start = region.lower[0];
    let mut lc = LearnerConfig::new(Method::Gfi(cfg.gfi.clone()), region, cfg.master_seed);
    lc.stream_index = run as u64;
    lc.goal = cfg.goal.clone();
    let mut alone = Learner::<1, ACTION_DIM>::new(lc, real.bounds())?;
    seed_with(&mut alone, &mut real, 0, None)?;
    drive_with(&mut alone, &mut real, cfg.real_trials, None)?;
    let first_range = table_range(&alone, &mut truth, start);
    let third = (first_range - start).max(30.0) / 3.0;
    let band = [start + third, start + 2.0 * third];
    let first = evaluate(&alone, &mut truth, start, band)?;
    let mut alone_evals = vec![first];
    let mut arms: Vec<(Learner<1, ACTION_DIM>, Arm)> = cfg
        .recipes
        .iter()
        .map(|&recipe| {
            (alone.clone(), Arm { recipe, evaluations: vec![first], rounds: Vec::new() })
        })
        .collect();
    let crude = CrudeModel::new(cfg.crude());
    let ours_model = structural::StructuralModel::new(cfg.ours.model, cfg.ours.horizon_s);
    let mut ours_state = OursState { structure: structural::Structure::NOMINAL, residual: None };
    for round in 0..cfg.rounds {
        // Reality alone: the same number of real trials, by GFI.
        let target = alone.iteration() + cfg.executed as u64;
        drive_with(&mut alone, &mut real, target, None)?;
        alone_evals.push(evaluate(&alone, &mut truth, start, band)?);
        for (practice, arm) in &mut arms {
            // Each arm practises on its own stream: recipe r, round k, run i.
            let stream_index =
                (1u64 << 40) | ((arm.recipe as u64) << 36) | ((round as u64) << 32) | run as u64;
            let (mut summary, chosen) = match arm.recipe {
                Recipe::Paper => paper_round(cfg, &crude, practice, stream_index, band)?,
                Recipe::Ours => ours_round(
                    cfg,
                    &ours_model,
                    &mut ours_state,
                    practice,
                    stream_index,
                    band,
                    start,
                )?,
            };
            let mut executed = Vec::new();
            for ((a, predicted, sigma, _, model_mm), purpose, distance) in chosen {
                let id = practice.iteration() + 1;
                let outcome = real.trial(id, &a)?;
                let real_mm = outcome.as_ref().ok().map(|o| o.result[0]);
                practice.record_seed(a, outcome)?;
                executed.push(Executed {
                    predicted_mm: predicted,
                    model_mm,
                    sigma_mm: sigma.is_finite().then_some(sigma),
                    real_mm,
                    purpose,
                    distance,
                });
            }
            summarise_predictions(&mut summary, executed);
            arm.evaluations.push(evaluate(practice, &mut truth, start, band)?);
            arm.rounds.push(summary);
        }
    }
    let arms = arms.into_iter().map(|(_, a)| a).collect();
    Ok((Run { run, medium_band: band, alone: alone_evals, arms }, name))
}

fn summarise_predictions(round: &mut Round, executed: Vec<Executed>) {
    let landed: Vec<(f64, f64, f64)> = executed
        .iter()
        .filter_map(|x| x.real_mm.map(|r| (x.predicted_mm, r, x.distance)))
        .collect();
    let err = |xs: &[(f64, f64, f64)]| {
        if xs.is_empty() {
            f64::NAN
        } else {
            xs.iter().map(|(p, r, _)| (r - p).abs()).sum::<f64>() / xs.len() as f64 / 10.0
        }
    };
    let bias = if landed.is_empty() {
        f64::NAN
    } else {
        landed.iter().map(|(p, r, _)| r - p).sum::<f64>() / landed.len() as f64 / 10.0
    };
    let mut ds: Vec<f64> = landed.iter().map(|x| x.2).collect();
    ds.sort_by(f64::total_cmp);
    let median = ds.get(ds.len() / 2).copied().unwrap_or(0.0);
    let near: Vec<_> = landed.iter().copied().filter(|x| x.2 <= median).collect();
    let far: Vec<_> = landed.iter().copied().filter(|x| x.2 > median).collect();
    round.prediction_error_cm = err(&landed);
    round.prediction_bias_cm = bias;
    round.prediction_error_near_cm = err(&near);
    round.prediction_error_far_cm = err(&far);
    round.executed = executed;
}

/// The simulated throws of largest predicted gain: half by range (the longest predicted
/// landings beyond the real table's longest, at least 1 cm apart), half by effort (the largest
/// predicted saving against the real table's best entry for the same distance, within the
/// medium band). Returns (command, predicted landing, chosen for range).
fn pick_promising(
    real: &Learner<1, ACTION_DIM>,
    sim: &Learner<1, ACTION_DIM>,
    from: usize,
    count: usize,
    band: [f64; 2],
) -> Result<Vec<([f64; ACTION_DIM], f64, bool)>, ExperimentError> {
    let penalty = Penalty::default();
    let longest = real.table().extent(0);
    let fresh: Vec<_> = sim.table().entries()[from..]
        .iter()
        .filter_map(|e| e.result.map(|r| (e.action, r[0], e.effort)))
        .collect();
    let mut by_range: Vec<_> = fresh.iter().filter(|x| x.1 > longest).collect();
    by_range.sort_by(|x, y| y.1.total_cmp(&x.1));
    let mut out: Vec<([f64; ACTION_DIM], f64, bool)> = Vec::new();
    for x in by_range {
        if out.len() >= count / 2 {
            break;
        }
        if out.iter().all(|o| (o.1 - x.1).abs() >= 10.0) {
            out.push((x.0, x.1, true));
        }
    }
    let mut savings = Vec::new();
    for x in fresh.iter().filter(|x| x.1 >= band[0] && x.1 <= band[1]) {
        let b = query::best_entry(real.table(), &[x.1], &penalty)?;
        let saving = b.penalty - x.2;
        if saving > 0.0 {
            savings.push((saving, *x));
        }
    }
    savings.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (_, x) in savings {
        if out.len() >= count {
            break;
        }
        if out.iter().all(|o| (o.1 - x.1).abs() >= 10.0 || o.2) {
            out.push((x.0, x.1, false));
        }
    }
    // Fill up with the next longest when too few qualified.
    let mut rest: Vec<_> = fresh.iter().collect();
    rest.sort_by(|x, y| y.1.total_cmp(&x.1));
    for x in rest {
        if out.len() >= count {
            break;
        }
        // The same command twice would waste a real trial (bit patterns: entries are copies).
        if out.iter().all(|o| o.0.map(f64::to_bits) != x.0.map(f64::to_bits)) {
            out.push((x.0, x.1, true));
        }
    }
    Ok(out)
}

/// Number of runs (for a progress bar): every run on every reality.
pub fn job_count(cfg: &SimToRealConfig, realities: usize) -> u64 {
    (cfg.runs * realities.max(1)) as u64
}

/// Runs the experiment on every reality of `realities`, calling `progress` after each run.
pub fn run_with_progress(
    cfg: &SimToRealConfig,
    realities: &[RealityCommand],
    progress: &(dyn Fn() + Sync),
) -> Result<SimToReal, ExperimentError> {
    cfg.validate()?;
    if realities.is_empty() {
        return Err(ExperimentError::InvalidConfig {
            name: "realities",
            value: 0.0,
            reason: "at least one reality is needed".into(),
        });
    }
    let jobs: Vec<(usize, usize)> =
        (0..realities.len()).flat_map(|q| (0..cfg.runs).map(move |r| (q, r))).collect();
    let results =
        crate::runner::par_map(&jobs, |_, &(q, r)| one_run(cfg, &realities[q], r), progress)?;
    let mut out: Vec<RealityRuns> = realities
        .iter()
        .map(|c| RealityRuns { reality: String::new(), command: c.display(), runs: Vec::new() })
        .collect();
    for (&(q, _), (run, name)) in jobs.iter().zip(results) {
        out[q].reality = name;
        out[q].runs.push(run);
    }
    let mut verdict = BTreeMap::new();
    for r in &out {
        let mut per_recipe = BTreeMap::new();
        for (k, recipe) in cfg.recipes.iter().enumerate() {
            per_recipe.insert(recipe.name().to_string(), verdict_of(&r.runs, k));
        }
        verdict.insert(r.reality.clone(), per_recipe);
    }
    Ok(SimToReal { config: cfg.clone(), realities: out, verdict })
}

/// The quantile `p` of `v` (linear interpolation; NaN when empty).
fn quantile(mut v: Vec<f64>, p: f64) -> f64 {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let x = p * (v.len() - 1) as f64;
    let (i, f) = (x.floor() as usize, x - x.floor());
    if i + 1 < v.len() { v[i] * (1.0 - f) + v[i + 1] * f } else { v[i] }
}

fn paired(diffs: &[Option<f64>]) -> Paired {
    let (mut better, mut worse, mut tied) = (0, 0, 0);
    for d in diffs {
        match d {
            Some(x) if *x > 0.0 => better += 1,
            Some(x) if *x < 0.0 => worse += 1,
            _ => tied += 1,
        }
    }
    Paired { mean: f64::NAN, better, worse, tied }
}

/// The verdict of arm `k` over `runs` at every real budget.
pub fn verdict_of(runs: &[Run], k: usize) -> Vec<BudgetVerdict> {
    let evals = runs.first().map_or(0, |r| r.alone.len());
    (0..evals)
        .map(|e| {
            let pairs: Vec<(Evaluation, Evaluation)> = runs
                .iter()
                .filter_map(|r| Some((*r.alone.get(e)?, *r.arms.get(k)?.evaluations.get(e)?)))
                .collect();
            // Ranges and longest throws are compared to the millimetre (ranges are multiples
            // of the 10 mm grid from the same start), efforts to 0.1 %.
            let mm = |x: f64, y: f64| {
                let d = y - x;
                (d.abs() >= 1.0).then_some(d)
            };
            let range: Vec<Option<f64>> =
                pairs.iter().map(|(a, p)| mm(a.range_mm, p.range_mm)).collect();
            let longest: Vec<Option<f64>> =
                pairs.iter().map(|(a, p)| mm(a.longest_mm, p.longest_mm)).collect();
            let effort: Vec<Option<f64>> = pairs
                .iter()
                .map(|(a, p)| {
                    let d = (p.medium_effort - a.medium_effort) / a.medium_effort * 100.0;
                    // Less effort is better: the sign flips for the tally.
                    (d.abs() >= 0.1).then_some(-d)
                })
                .collect();
            let mut range_cm = paired(&range);
            range_cm.mean = mean(pairs.iter().map(|(a, p)| p.range_mm - a.range_mm)) / 10.0;
            let mut longest_cm = paired(&longest);
            longest_cm.mean = mean(pairs.iter().map(|(a, p)| p.longest_mm - a.longest_mm)) / 10.0;
            let mut medium_effort_pct = paired(&effort);
            medium_effort_pct.mean = mean(
                pairs
                    .iter()
                    .map(|(a, p)| (p.medium_effort - a.medium_effort) / a.medium_effort * 100.0),
            );
            // The executed throws of the rounds before this evaluation.
            let errors: Vec<f64> = runs
                .iter()
                .filter_map(|r| r.arms.get(k))
                .flat_map(|a| a.rounds.iter().take(e))
                .flat_map(|x| x.executed.iter())
                .filter_map(|x| x.real_mm.map(|r| (r - x.predicted_mm).abs() / 10.0))
                .collect();
            let prediction_median_cm = quantile(errors.clone(), 0.5);
            let prediction_p90_cm = quantile(errors, 0.9);
            let n = pairs.len();
            let goal_met = n > 0
                && range_cm.better * 5 >= n * 4
                && range_cm.mean >= 20.0
                && medium_effort_pct.mean <= 0.0
                && prediction_median_cm <= 10.0;
            BudgetVerdict {
                real_trials: pairs.first().map_or(0, |p| p.0.real_trials),
                range_cm,
                longest_cm,
                medium_effort_pct,
                prediction_median_cm,
                prediction_p90_cm,
                goal_met,
            }
        })
        .collect()
}

/// The cells over runs of one quantity at evaluation `k` of reality alone (`arm` `None`) or
/// of practice arm `arm`.
pub fn cell_of(runs: &[Run], arm: Option<usize>, k: usize, f: impl Fn(&Evaluation) -> f64) -> Cell {
    let v: Vec<f64> = runs
        .iter()
        .filter_map(|r| match arm {
            None => r.alone.get(k),
            Some(a) => r.arms.get(a)?.evaluations.get(k),
        })
        .map(f)
        .collect();
    Cell::of(&v)
}

fn fmt_cell(c: &Cell, unit: f64) -> String {
    format!("{:.1} ({:.1}–{:.1})", c.mean / unit, c.q25 / unit, c.q75 / unit)
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for x in v.filter(|x| x.is_finite()) {
        s += x;
        n += 1;
    }
    if n == 0 { f64::NAN } else { s / n as f64 }
}

fn purpose_name(p: Purpose) -> &'static str {
    match p {
        Purpose::Range => "range",
        Purpose::Hole => "hole",
        Purpose::Effort => "effort",
        Purpose::Explore => "explore",
        Purpose::Fill => "fill",
    }
}

fn paired_cell(p: &Paired, digits: usize) -> String {
    format!("{:+.*} ({} / {} / {})", digits, p.mean, p.better, p.worse, p.tied)
}

/// The Markdown report.
pub fn markdown(t: &SimToReal, revision: &str, wall_seconds: f64) -> String {
    use std::fmt::Write as _;
    let c = &t.config;
    let mut s = String::new();
    let _ = writeln!(s, "# Simulation and reality (the paper's §4.3)\n");
    let _ = writeln!(
        s,
        "{} realities, each another process speaking the plant protocol; {} runs on each. Per \
         run: {} real trials from the real plant's three teacher throws, then {} rounds of \
         calibrate → practise ({} simulated GFI trials from the real table) → execute {} \
         simulated throws on reality, for each recipe ({}); the comparison arm spends the same \
         real trials on GFI on reality alone. The paper's recipe: the crude model (N = 3, \
         variant P) with gravity, ball-mass and time scales fitted on {} real throws at evenly \
         spaced distances, the best {} executed. Ours: the {} model's structure fitted on the {} \
         most informative real throws, a residual model on every real throw, practice on the \
         corrected model, throws executed by the trust rule (σ ≤ {} cm, range targets {} mm \
         apart, {} % exploration). Cells: mean over runs (interquartile range); paired cells: mean of \
         practice − alone (runs better / worse / tied).\n",
        t.realities.len(),
        c.runs,
        c.real_trials,
        c.rounds,
        c.sim_trials,
        c.executed,
        c.recipes.iter().map(|r| r.name()).collect::<Vec<_>>().join(", "),
        c.calibration_throws,
        c.executed,
        c.ours.model.name(),
        c.ours.calibration_throws,
        c.ours.trust_cm,
        c.ours.range_step_mm,
        (c.ours.explore_share * 100.0).round(),
    );
    let _ = writeln!(s, "## Verdict: practice − alone at equal real trials\n");
    let _ = writeln!(
        s,
        "| reality | recipe | real trials | learned range (cm) | longest throw (cm) | medium effort (%) | executed: median error (cm) | p90 (cm) | goal |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for (reality, per) in &t.verdict {
        for (recipe, rows) in per {
            for v in rows.iter().skip(1) {
                let _ = writeln!(
                    s,
                    "| {reality} | {recipe} | {} | {} | {} | {} | {:.1} | {:.1} | {} |",
                    v.real_trials,
                    paired_cell(&v.range_cm, 1),
                    paired_cell(&v.longest_cm, 1),
                    paired_cell(&v.medium_effort_pct, 1),
                    v.prediction_median_cm,
                    v.prediction_p90_cm,
                    if v.goal_met { "met" } else { "missed" }
                );
            }
        }
    }
    let _ = writeln!(
        s,
        "\nThe goal (issue 25, after 175 real trials): range better in ≥ 8 of 10 runs and by ≥ 20 cm \
         on average, no effort cost on average, executed throws' prediction median ≤ 10 cm.\n"
    );
    for (q, r) in t.realities.iter().enumerate() {
        let _ = writeln!(s, "## Reality {}: {}\n", q + 1, r.reality);
        let _ = writeln!(s, "Started as `{}`.\n", r.command);
        let mut head = String::from("| real trials | learned range, alone (cm)");
        let mut rule = String::from("|---|---");
        for recipe in &c.recipes {
            let _ = write!(head, " | {} (cm)", recipe.name());
            rule.push_str("|---");
        }
        head.push_str(" | longest, alone (cm)");
        rule.push_str("|---");
        for recipe in &c.recipes {
            let _ = write!(head, " | {} (cm)", recipe.name());
            rule.push_str("|---");
        }
        head.push_str(" | effort, alone");
        rule.push_str("|---");
        for recipe in &c.recipes {
            let _ = write!(head, " | {}", recipe.name());
            rule.push_str("|---");
        }
        let _ = writeln!(s, "{head} |\n{rule}|");
        let evals = r.runs.first().map_or(0, |x| x.alone.len());
        for k in 0..evals {
            let mut line = format!("| {}", r.runs[0].alone[k].real_trials);
            for (f, unit) in [
                (&(|e: &Evaluation| e.range_mm) as &dyn Fn(&Evaluation) -> f64, 10.0),
                (&|e: &Evaluation| e.longest_mm, 10.0),
                (&|e: &Evaluation| e.medium_effort, 1.0),
            ] {
                let _ = write!(line, " | {}", fmt_cell(&cell_of(&r.runs, None, k, f), unit));
                for a in 0..c.recipes.len() {
                    let _ = write!(line, " | {}", fmt_cell(&cell_of(&r.runs, Some(a), k, f), unit));
                }
            }
            let _ = writeln!(s, "{line} |");
        }
        for (a, recipe) in c.recipes.iter().enumerate() {
            let rounds: Vec<&Round> =
                r.runs.iter().filter_map(|x| x.arms.get(a)).flat_map(|x| x.rounds.iter()).collect();
            let _ = writeln!(s, "\n### {} recipe\n", recipe.name());
            let cals: Vec<&Calibration> =
                rounds.iter().filter_map(|x| x.calibration.as_ref()).collect();
            if !cals.is_empty() {
                let _ = writeln!(
                    s,
                    "Calibration (3 scales): gravity × {:.3}, ball mass × {:.3}, time × {:.3} on \
                     average; calibration throws {:.1} → {:.1} cm, held-out throws {:.1} → {:.1} cm.",
                    mean(cals.iter().map(|c| c.scales.gravity)),
                    mean(cals.iter().map(|c| c.scales.ball_mass)),
                    mean(cals.iter().map(|c| c.scales.time)),
                    mean(cals.iter().map(|c| c.error_before_cm)),
                    mean(cals.iter().map(|c| c.error_after_cm)),
                    mean(cals.iter().map(|c| c.held_out_before_cm)),
                    mean(cals.iter().map(|c| c.held_out_after_cm)),
                );
            }
            let fits: Vec<&structural::StructuralFit> =
                rounds.iter().filter_map(|x| x.structural.as_ref()).collect();
            if !fits.is_empty() {
                let taken: Vec<&&structural::StructuralFit> =
                    fits.iter().filter(|f| f.fallback.is_none()).collect();
                let _ = writeln!(
                    s,
                    "Structural calibration ({} fits, {} fell back to the previous structure): \
                     calibration throws {:.1} → {:.1} cm, held-out throws {:.1} → {:.1} cm on \
                     average; {:.0} model throws per fit.\n",
                    fits.len(),
                    fits.len() - taken.len(),
                    mean(fits.iter().map(|f| f.error_before_cm)),
                    mean(fits.iter().map(|f| f.error_after_cm)),
                    mean(fits.iter().map(|f| f.held_out_before_cm)),
                    mean(fits.iter().map(|f| f.held_out_after_cm)),
                    mean(fits.iter().map(|f| f.evaluations as f64)),
                );
                let mut reasons: BTreeMap<String, usize> = BTreeMap::new();
                for f in &fits {
                    if let Some(fb) = &f.fallback {
                        let key = format!("{fb}");
                        let key = key.split(" (").next().unwrap_or("").to_string();
                        *reasons.entry(key).or_default() += 1;
                    }
                }
                if !reasons.is_empty() {
                    let list: Vec<String> =
                        reasons.iter().map(|(k, n)| format!("{k}: {n}")).collect();
                    let _ = writeln!(s, "Fallbacks: {}.\n", list.join("; "));
                }
                let _ = writeln!(
                    s,
                    "| parameter | nominal | fitted: mean (range) | std error (mean) | posterior/prior variance (mean) | seen in | RMS slice at −2, −1, +1, +2 prior widths (cm, mean) |"
                );
                let _ = writeln!(s, "|---|---|---|---|---|---|---|");
                let params: Vec<structural::Parameter> = taken
                    .first()
                    .map(|f| f.parameters.iter().map(|p| p.parameter).collect())
                    .unwrap_or_default();
                for p in params {
                    let reps: Vec<&structural::ParameterReport> = taken
                        .iter()
                        .filter_map(|f| f.parameters.iter().find(|x| x.parameter == p))
                        .collect();
                    let vals: Vec<f64> = reps.iter().map(|x| x.value).collect();
                    let (lo, hi) =
                        vals.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                            (l.min(*v), h.max(*v))
                        });
                    let slice: Vec<String> = (0..4)
                        .map(|i| format!("{:.1}", mean(reps.iter().map(|x| x.slice_cm[i]))))
                        .collect();
                    let _ = writeln!(
                        s,
                        "| {} ({}) | {:.4} | {:.4} ({:.4}–{:.4}) | {:.4} | {:.2} | {} of {} | {} |",
                        p.name(),
                        p.unit(),
                        p.nominal(),
                        mean(vals.iter().copied()),
                        lo,
                        hi,
                        mean(reps.iter().map(|x| x.std_error)),
                        mean(reps.iter().map(|x| x.variance_ratio)),
                        reps.iter().filter(|x| x.seen).count(),
                        reps.len(),
                        slice.join(" / ")
                    );
                }
                let sv: Vec<String> = (0..taken.first().map_or(0, |f| f.singular_values.len()))
                    .map(|i| {
                        let v =
                            mean(taken.iter().filter_map(|f| f.singular_values.get(i).copied()));
                        let d = taken
                            .first()
                            .and_then(|f| f.singular_directions.get(i))
                            .map_or("", |p| p.name());
                        format!("{v:.2} ({d})")
                    })
                    .collect();
                let _ = writeln!(
                    s,
                    "\nSingular values of the data's Jacobian (cm per prior width, mean over fits; \
                     in brackets the parameter the direction loads most on in the first fit): {}. \
                     The prior's weight is {} cm per prior width: directions with singular values \
                     below it are held by the prior, not by the throws.\n",
                    sv.join(", "),
                    c.ours.fit.prior_cm
                );
                let _ = writeln!(
                    s,
                    "Every real throw of the table before a round: the calibrated model misses by \
                     {:.1} cm on average; corrected by the residual model (leave-one-out) by {:.1} cm. \
                     Goals inside the range whose operation-mode answer the corrected model \
                     predicted to miss: {:.1} a round on average.\n",
                    mean(rounds.iter().map(|x| x.table_error_model_cm)),
                    mean(rounds.iter().map(|x| x.table_error_corrected_cm)),
                    mean(rounds.iter().map(|x| x.lookup_misses as f64)),
                );
            }
            let executed: Vec<&Executed> = rounds.iter().flat_map(|x| x.executed.iter()).collect();
            let mut by_purpose: BTreeMap<&'static str, (usize, Vec<f64>)> = BTreeMap::new();
            for x in &executed {
                let e = by_purpose.entry(purpose_name(x.purpose)).or_default();
                e.0 += 1;
                if let Some(r) = x.real_mm {
                    e.1.push((r - x.predicted_mm).abs() / 10.0);
                }
            }
            let list: Vec<String> = by_purpose
                .iter()
                .map(|(k, (n, errs))| {
                    format!("{k} {n} (median error {:.1} cm)", quantile(errs.clone(), 0.5))
                })
                .collect();
            let _ = writeln!(
                s,
                "Executed throws: mean |real − predicted| {:.1} cm (signed real − predicted {:+.1} \
                 cm; nearer the calibration throws than the median {:.1} cm, farther {:.1} cm); by \
                 purpose: {}. Simulated trials: {:.2} s a round on average.\n",
                mean(rounds.iter().map(|x| x.prediction_error_cm)),
                mean(rounds.iter().map(|x| x.prediction_bias_cm)),
                mean(rounds.iter().map(|x| x.prediction_error_near_cm)),
                mean(rounds.iter().map(|x| x.prediction_error_far_cm)),
                list.join(", "),
                mean(rounds.iter().map(|x| x.sim_seconds)),
            );
        }
    }
    let _ = writeln!(s, "## Figures\n");
    for (stem, what) in figure_list(t) {
        let _ = writeln!(s, "- {what}: [`{stem}.svg`]({stem}.svg)\n\n  ![{what}]({stem}.png)");
    }
    let _ = writeln!(
        s,
        "\n## Configuration\n\n```json\n{}\n```\n",
        serde_json::to_string_pretty(c).unwrap_or_default()
    );
    let _ = writeln!(s, "Revision: `{revision}`. Wall time: {wall_seconds:.1} s.");
    s
}

/// (file stem, caption) of every figure.
fn figure_list(t: &SimToReal) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for (q, r) in t.realities.iter().enumerate() {
        let n = q + 1;
        out.push((
            format!("sim2real_range_{n}"),
            format!("learned range against real trials, {}", r.reality),
        ));
        out.push((
            format!("sim2real_effort_{n}"),
            format!("medium-distance effort against real trials, {}", r.reality),
        ));
        out.push((
            format!("sim2real_predictions_{n}"),
            format!("predicted against real landing of the executed throws, {}", r.reality),
        ));
    }
    out
}

/// The figures.
pub fn write_plots(t: &SimToReal, dir: &std::path::Path) -> Result<(), ExperimentError> {
    for (stem, chart) in charts(t) {
        crate::plots::render(&chart, dir, &stem)?;
    }
    Ok(())
}

/// Every figure: (file stem, chart), in the order of [`figure_list`].
pub(crate) fn charts(t: &SimToReal) -> Vec<(String, crate::plots::Chart)> {
    use crate::plots::{Band, Chart, Kind, Marker, Series, Style, XAxis};
    let c = &t.config;
    let names = figure_list(t);
    let mut out = Vec::new();
    for (q, r) in t.realities.iter().enumerate() {
        let evals = r.runs.first().map_or(0, |x| x.alone.len());
        let trials: Vec<f64> = (0..evals).map(|k| r.runs[0].alone[k].real_trials as f64).collect();
        let arms: Vec<(String, Option<usize>)> =
            std::iter::once(("reality alone".to_string(), None))
                .chain(
                    c.recipes
                        .iter()
                        .enumerate()
                        .map(|(a, x)| (format!("practice, {}", x.name()), Some(a))),
                )
                .collect();
        for (f, unit, y_label, which) in [
            (
                &(|e: &Evaluation| e.range_mm) as &dyn Fn(&Evaluation) -> f64,
                10.0,
                "learned range (cm)",
                0,
            ),
            (&|e: &Evaluation| e.medium_effort, 1.0, "mean best-entry effort, medium distances", 1),
        ] {
            let mut bands = Vec::new();
            let mut series = Vec::new();
            for (i, (name, arm)) in arms.iter().enumerate() {
                let pts: Vec<(f64, Cell)> = (0..evals)
                    .map(|k| (trials[k], cell_of(&r.runs, *arm, k, |e| f(e) / unit)))
                    .collect();
                let style = Style::nth(i);
                bands.push(Band {
                    name: format!("{name}: middle half"),
                    points: pts.iter().map(|(x, c)| (*x, c.q25, c.q75)).collect(),
                    color: style.color,
                });
                series.push(Series {
                    name: format!("{name} (mean of {})", r.runs.len()),
                    points: pts.iter().map(|(x, c)| (*x, c.mean)).collect(),
                    style,
                    kind: Kind::Line,
                });
            }
            let (stem, title) = names[3 * q + which].clone();
            out.push((
                stem,
                Chart {
                    title,
                    x_label: "real trials, teachers included".into(),
                    y_label: y_label.into(),
                    x_axis: XAxis::Linear,
                    bands,
                    series,
                },
            ));
        }
        // Predicted against real landing of the executed throws: the model alone and, for
        // ours, corrected by the residual model; the diagonal for reference.
        let mut series = Vec::new();
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (a, recipe) in c.recipes.iter().enumerate() {
            let xs: Vec<&Executed> = r
                .runs
                .iter()
                .filter_map(|x| x.arms.get(a))
                .flat_map(|x| x.rounds.iter())
                .flat_map(|x| x.executed.iter())
                .filter(|x| x.real_mm.is_some())
                .collect();
            let mut add = |name: String, pts: Vec<(f64, f64)>, i: usize| {
                for (x, y) in &pts {
                    lo = lo.min(x.min(*y));
                    hi = hi.max(x.max(*y));
                }
                series.push(Series {
                    name,
                    points: pts,
                    style: Style { marker: Marker::nth(i), ..Style::nth(i) },
                    kind: Kind::Points,
                });
            };
            let pts = |f: &dyn Fn(&Executed) -> f64| -> Vec<(f64, f64)> {
                xs.iter().filter_map(|x| Some((f(x) / 10.0, x.real_mm? / 10.0))).collect()
            };
            add(format!("{}: model", recipe.name()), pts(&|x| x.model_mm), 2 * a);
            if *recipe == Recipe::Ours {
                add(format!("{}: corrected", recipe.name()), pts(&|x| x.predicted_mm), 2 * a + 1);
            }
        }
        if lo.is_finite() {
            series.push(Series {
                name: "real = predicted".into(),
                points: vec![(lo, lo), (hi, hi)],
                style: Style { dashed: true, ..Style::nth(7) },
                kind: Kind::Line,
            });
        }
        let (stem, title) = names[3 * q + 2].clone();
        out.push((
            stem,
            Chart {
                title,
                x_label: "predicted landing (cm)".into(),
                y_label: "real landing (cm)".into(),
                x_axis: XAxis::Linear,
                bands: Vec::new(),
                series,
            },
        ));
    }
    out
}

/// Writes results.json, the figures and report.md into `dir`, atomically, the report last.
pub fn write_outputs(
    t: &SimToReal,
    dir: &std::path::Path,
    revision: &str,
    wall_seconds: f64,
) -> Result<(), ExperimentError> {
    let out = crate::runner::OutputDir::prepare(dir)?;
    out.write_json("results.json", t)?;
    write_plots(t, dir)?;
    out.write_text("report.md", &markdown(t, revision, wall_seconds))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A real learner whose table holds throws landing at `landings` (mm), effort 20 each.
    fn real_table(landings: &[f64]) -> Learner<1, ACTION_DIM> {
        let cfg = SimToRealConfig::quick();
        let mut lc = LearnerConfig::new(
            Method::Gfi(cfg.gfi.clone()),
            Region::new(vec![1430.0], vec![6000.0]),
            1,
        );
        lc.goal = cfg.goal.clone();
        let bounds = ActionBounds::new(vec![-1.0; ACTION_DIM], vec![1.0; ACTION_DIM]).unwrap();
        let mut l = Learner::<1, ACTION_DIM>::new(lc, bounds).unwrap();
        for (i, d) in landings.iter().enumerate() {
            let mut a = [0.0; ACTION_DIM];
            a[0] = -0.9 + 0.01 * i as f64;
            l.record_seed(a, Ok(Outcome { result: [*d], effort: 20.0 })).unwrap();
        }
        l
    }

    fn candidate(i: usize, predicted: f64, sigma: f64, effort: f64) -> Candidate {
        let mut a = [0.0; ACTION_DIM];
        a[1] = 0.001 * i as f64;
        (a, predicted, sigma, effort, predicted)
    }

    #[test]
    fn the_trust_rule_executes_untrusted_throws_only_as_exploration() {
        // Real landings 1430–2000 mm every 10 mm but a hole at 1700; candidates: trusted ones
        // every 5 mm from 1430 to 2300 mm (σ 5 cm), untrusted ones beyond (σ 50 cm).
        let mut landings: Vec<f64> = (0..58).map(|k| 1430.0 + 10.0 * k as f64).collect();
        landings.retain(|d| (d - 1700.0).abs() > 15.0);
        let real = real_table(&landings);
        let mut candidates = Vec::new();
        for k in 0..175 {
            candidates.push(candidate(k, 1430.0 + 5.0 * k as f64, 50.0, 10.0 + k as f64 * 0.01));
        }
        for k in 0..40 {
            candidates.push(candidate(1000 + k, 2400.0 + 50.0 * k as f64, 500.0, 5.0));
        }
        let o = SimToRealConfig::full().ours;
        // The corrected model predicts the lookup to miss at 1850 mm too.
        let picked =
            pick_trusted(&real, &candidates, 25, [1600.0, 1800.0], 1430.0, &[1850.0], &o).unwrap();
        assert_eq!(picked.len(), 25);
        let count = |p| picked.iter().filter(|(_, q)| *q == p).count();
        // 20 % of 25: five exploration throws, all untrusted, nearest the frontier first.
        assert_eq!(count(Purpose::Explore), 5);
        let explored: Vec<f64> =
            picked.iter().filter(|(_, p)| *p == Purpose::Explore).map(|(c, _)| c.1).collect();
        assert_eq!(explored, vec![2400.0, 2450.0, 2500.0, 2550.0, 2600.0]);
        // Everything else trusted; the range targets 2 cm apart from the longest real throw.
        assert!(picked.iter().filter(|(_, p)| *p != Purpose::Explore).all(|(c, _)| c.2 <= 100.0));
        let longest = real.table().extent(0);
        let range: Vec<f64> =
            picked.iter().filter(|(_, p)| *p == Purpose::Range).map(|(c, _)| c.1).collect();
        // Holes first (1700 and 1850: two), then range targets up to the farthest trusted
        // candidate (2300 mm): 15 of them; the last 3 throws go to effort.
        assert_eq!(range.len(), 15);
        assert_eq!(count(Purpose::Effort), 3);
        for (j, d) in range.iter().enumerate() {
            assert!((d - (longest + 20.0 * (j + 1) as f64)).abs() <= 10.0, "{range:?}");
        }
        // The hole at 1700 mm is filled by a trusted throw within 5 mm of it.
        let holes: Vec<f64> =
            picked.iter().filter(|(_, p)| *p == Purpose::Hole).map(|(c, _)| c.1).collect();
        assert_eq!(holes.len(), 2, "{holes:?}");
        assert!((holes[0] - 1700.0).abs() <= 5.0 && (holes[1] - 1850.0).abs() <= 5.0, "{holes:?}");
        // No command twice.
        for (i, (a, _)) in picked.iter().enumerate() {
            assert!(
                picked[..i].iter().all(|(b, _)| b.0.map(f64::to_bits) != a.0.map(f64::to_bits))
            );
        }
    }

    #[test]
    fn the_real_tables_holes_are_the_uncovered_grid_goals() {
        let throws: Vec<RealThrow> =
            [1430.0, 1440.0, 1480.0, 1490.0].iter().map(|d| ([0.0; ACTION_DIM], *d)).collect();
        // 1450 is within 10 mm of 1440; 1460 and 1470 are not within 10 mm of any landing.
        assert_eq!(holes(&throws, 1430.0), vec![1460.0]);
    }
}
