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
}

impl SimToRealConfig {
    /// The paper's numbers: 100 real trials, 5 calibration throws, 2000 simulated trials, 25
    /// executed, here for 3 rounds and 10 seeds.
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
            rounds: 3,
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
        }
    }

    /// The quick variant for CI: 2 seeds, 40 real trials, 2 rounds of 300 simulated trials and
    /// 8 executed throws.
    pub fn quick() -> Self {
        Self { runs: 2, real_trials: 40, sim_trials: 300, executed: 8, rounds: 2, ..Self::full() }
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
        self.crude().validate()?;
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

/// What one round of mental practice did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Round {
    /// The calibration.
    pub calibration: Calibration,
    /// The executed throws: (model's predicted landing, real landing, chosen for range?, the
    /// action distance to the nearest calibration throw).
    pub executed: Vec<(f64, Option<f64>, bool, f64)>,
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

/// One seed's results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Run {
    /// Run index.
    pub run: usize,
    /// The medium distances (mm): the middle third of the range learned after the first phase.
    pub medium_band: [f64; 2],
    /// Reality alone, at every evaluation.
    pub alone: Vec<Evaluation>,
    /// With mental practice, at every evaluation (the first is shared).
    pub practice: Vec<Evaluation>,
    /// The rounds.
    pub rounds: Vec<Round>,
}

/// The whole experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimToReal {
    /// Configuration.
    pub config: SimToRealConfig,
    /// The reality's name, from its hello.
    pub reality: String,
    /// Every run.
    pub runs: Vec<Run>,
}

/// How to start the real plant.
#[derive(Debug, Clone, PartialEq)]
pub struct RealityCommand {
    /// The program (the `gfi-reality` binary).
    pub program: PathBuf,
    /// Extra arguments.
    pub args: Vec<String>,
}

impl RealityCommand {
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
    let mut practice = alone.clone();
    let mut alone_evals = vec![evaluate(&alone, &mut truth, start, band)?];
    let mut practice_evals = alone_evals.clone();
    let model = CrudeModel::new(cfg.crude());
    let mut rounds = Vec::new();
    for round in 0..cfg.rounds {
        // Reality alone: the same number of real trials, by GFI.
        let target = alone.iteration() + cfg.executed as u64;
        drive_with(&mut alone, &mut real, target, None)?;
        alone_evals.push(evaluate(&alone, &mut truth, start, band)?);
        // Mental practice: calibrate, practise, execute the most promising.
        let (cal_set, held) =
            calibration_sets(&practice, cfg.calibration_throws, cfg.calibration_choice);
        let calibration = calibrate(&model, &cal_set, &held, cfg.fit_damping, cfg.prior_cm)?;
        let mut sim_plant = model.thrower(&calibration.scales)?;
        let mut sc = practice.config().clone();
        sc.stream_index = (1u64 << 40) | ((round as u64) << 32) | run as u64;
        let mut sim = Learner::<1, ACTION_DIM>::new(sc, sim_plant.bounds())?;
        for e in practice.table().entries() {
            let outcome = match e.result {
                Some(r) => Ok(Outcome { result: r, effort: e.effort }),
                None => Err(PlantFailure { reason: "failed on reality".into() }),
            };
            sim.record_seed(e.action, outcome)?;
        }
        let base = sim.iteration();
        let t0 = std::time::Instant::now();
        sim.run(&mut sim_plant, cfg.sim_trials)?;
        let sim_seconds = t0.elapsed().as_secs_f64();
        let picks = pick_promising(&practice, &sim, base as usize, cfg.executed, band)?;
        let b = practice.bounds().clone();
        let mut executed = Vec::new();
        for (a, predicted, for_range) in picks {
            let id = practice.iteration() + 1;
            let outcome = real.trial(id, &a)?;
            let real_landing = outcome.as_ref().ok().map(|o| o.result[0]);
            practice.record_seed(a, outcome)?;
            let near =
                cal_set.iter().map(|c| action_distance(&b, &a, &c.0)).fold(f64::INFINITY, f64::min);
            executed.push((predicted, real_landing, for_range, near));
        }
        practice_evals.push(evaluate(&practice, &mut truth, start, band)?);
        rounds.push(round_summary(calibration, executed, sim_seconds));
    }
    Ok((Run { run, medium_band: band, alone: alone_evals, practice: practice_evals, rounds }, name))
}

fn round_summary(
    calibration: Calibration,
    executed: Vec<(f64, Option<f64>, bool, f64)>,
    sim_seconds: f64,
) -> Round {
    let landed: Vec<(f64, f64, f64)> =
        executed.iter().filter_map(|(p, r, _, d)| r.map(|r| (*p, r, *d))).collect();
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
    Round {
        calibration,
        prediction_error_cm: err(&landed),
        prediction_bias_cm: bias,
        prediction_error_near_cm: err(&near),
        prediction_error_far_cm: err(&far),
        executed,
        sim_seconds,
    }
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

/// Number of runs (for a progress bar).
pub fn job_count(cfg: &SimToRealConfig) -> u64 {
    cfg.runs as u64
}

/// Runs the experiment, calling `progress` after each run.
pub fn run_with_progress(
    cfg: &SimToRealConfig,
    reality: &RealityCommand,
    progress: &(dyn Fn() + Sync),
) -> Result<SimToReal, ExperimentError> {
    cfg.validate()?;
    let runs: Vec<usize> = (0..cfg.runs).collect();
    let results = crate::runner::par_map(&runs, |_, &r| one_run(cfg, reality, r), progress)?;
    let reality_name = results.first().map(|x| x.1.clone()).unwrap_or_default();
    Ok(SimToReal {
        config: cfg.clone(),
        reality: reality_name,
        runs: results.into_iter().map(|x| x.0).collect(),
    })
}

/// The cells over runs of one quantity at evaluation `k` of one arm.
pub fn cell_of(runs: &[Run], practice: bool, k: usize, f: impl Fn(&Evaluation) -> f64) -> Cell {
    let v: Vec<f64> = runs
        .iter()
        .filter_map(|r| if practice { r.practice.get(k) } else { r.alone.get(k) })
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

/// The Markdown report.
pub fn markdown(t: &SimToReal, revision: &str, wall_seconds: f64) -> String {
    use std::fmt::Write as _;
    let c = &t.config;
    let mut s = String::new();
    let _ = writeln!(s, "# Simulation and reality (the paper's §4.3)\n");
    let _ = writeln!(
        s,
        "Reality: `{}`, another process speaking the plant protocol. The crude model: thrower-flex \
         N = 3, variant P (the paper's), its default stick, ball and damping, a {} s horizon. {} runs; \
         per run {} real trials from the real plant's three teacher throws, then {} rounds of: \
         calibrate on {} real throws, {} simulated GFI trials from the real table, {} simulated \
         throws executed on reality. The comparison arm spends the same real trials on GFI on \
         reality alone. Cells: mean over runs (interquartile range).\n",
        t.reality,
        c.crude_horizon_s,
        c.runs,
        c.real_trials,
        c.rounds,
        c.calibration_throws,
        c.sim_trials,
        c.executed
    );
    // Calibration.
    let cals: Vec<&Calibration> =
        t.runs.iter().flat_map(|r| r.rounds.iter().map(|x| &x.calibration)).collect();
    let _ = writeln!(s, "## Calibration\n");
    let _ = writeln!(
        s,
        "Levenberg–Marquardt (crate levenberg-marquardt) over the log-scales of gravity, ball mass \
         and time{}, on {} real throws at evenly spaced quantiles of the distances reached; held \
         out: the {} other real throws farthest from them in action space. The paper: 5 throws, \
         33 → 10 cm, gravity × 0.5, ball mass × 0.8, time × 1.1.\n",
        if c.fit_damping { " and damping" } else { "" },
        c.calibration_throws,
        c.calibration_throws
    );
    let _ = writeln!(
        s,
        "| run | round | gravity × | ball mass × | time × | condition | calibration throws: error before → after (cm) | held out: before → after (cm) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for r in &t.runs {
        for (k, x) in r.rounds.iter().enumerate() {
            let cal = &x.calibration;
            let _ = writeln!(
                s,
                "| {} | {} | {:.3} ± {:.3} | {:.3} ± {:.3} | {:.3} ± {:.3} | {:.0} | {:.1} → {:.1} | {:.1} → {:.1} |",
                r.run,
                k + 1,
                cal.scales.gravity,
                cal.std_errors.gravity,
                cal.scales.ball_mass,
                cal.std_errors.ball_mass,
                cal.scales.time,
                cal.std_errors.time,
                cal.condition,
                cal.error_before_cm,
                cal.error_after_cm,
                cal.held_out_before_cm,
                cal.held_out_after_cm
            );
        }
    }
    let _ = writeln!(
        s,
        "\nMean over all calibrations: calibration throws {:.1} → {:.1} cm, held-out throws {:.1} → {:.1} cm.\n",
        mean(cals.iter().map(|c| c.error_before_cm)),
        mean(cals.iter().map(|c| c.error_after_cm)),
        mean(cals.iter().map(|c| c.held_out_before_cm)),
        mean(cals.iter().map(|c| c.held_out_after_cm)),
    );
    // The first round: the paper's single calibration, on throws GFI found on reality alone.
    let firsts: Vec<&Calibration> =
        t.runs.iter().filter_map(|r| r.rounds.first().map(|x| &x.calibration)).collect();
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
    };
    let _ = writeln!(
        s,
        "First round only (the paper's single calibration, on throws GFI found on reality alone): \
         calibration throws {:.1} → {:.1} cm (medians {:.1} → {:.1}), held-out throws {:.1} → {:.1} cm.\n",
        mean(firsts.iter().map(|c| c.error_before_cm)),
        mean(firsts.iter().map(|c| c.error_after_cm)),
        median(firsts.iter().map(|c| c.error_before_cm).collect()),
        median(firsts.iter().map(|c| c.error_after_cm).collect()),
        mean(firsts.iter().map(|c| c.held_out_before_cm)),
        mean(firsts.iter().map(|c| c.held_out_after_cm)),
    );
    // Predictions.
    let rounds: Vec<&Round> = t.runs.iter().flat_map(|r| r.rounds.iter()).collect();
    let _ = writeln!(s, "## How well the model predicted the executed throws\n");
    let _ = writeln!(
        s,
        "Mean |real − predicted| over the executed simulated throws: {:.1} cm (signed mean real − \
         predicted {:+.1} cm); for those nearer the calibration throws in action space than the \
         median, {:.1} cm; for the farther half, {:.1} cm. The paper: throws unlike the \
         calibration set were poorly predicted, and reality almost always threw shorter.\n",
        mean(rounds.iter().map(|r| r.prediction_error_cm)),
        mean(rounds.iter().map(|r| r.prediction_bias_cm)),
        mean(rounds.iter().map(|r| r.prediction_error_near_cm)),
        mean(rounds.iter().map(|r| r.prediction_error_far_cm)),
    );
    // The comparison.
    let _ = writeln!(s, "## Mental practice against reality alone, at equal real trials\n");
    let _ = writeln!(
        s,
        "| real trials | learned range, alone (cm) | with practice (cm) | longest throw, alone (cm) | with practice (cm) | medium-distance effort, alone | with practice |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    let evals = t.runs.first().map_or(0, |r| r.alone.len());
    for k in 0..evals {
        let n = t.runs[0].alone[k].real_trials;
        let _ = writeln!(
            s,
            "| {n} | {} | {} | {} | {} | {} | {} |",
            fmt_cell(&cell_of(&t.runs, false, k, |e| e.range_mm), 10.0),
            fmt_cell(&cell_of(&t.runs, true, k, |e| e.range_mm), 10.0),
            fmt_cell(&cell_of(&t.runs, false, k, |e| e.longest_mm), 10.0),
            fmt_cell(&cell_of(&t.runs, true, k, |e| e.longest_mm), 10.0),
            fmt_cell(&cell_of(&t.runs, false, k, |e| e.medium_effort), 1.0),
            fmt_cell(&cell_of(&t.runs, true, k, |e| e.medium_effort), 1.0),
        );
    }
    let last = evals.saturating_sub(1);
    let paired: Vec<(Evaluation, Evaluation)> =
        t.runs.iter().filter_map(|r| Some((*r.alone.get(last)?, *r.practice.get(last)?))).collect();
    let n = paired.len();
    // Ranges and longest throws are compared to the millimetre (ranges are multiples of the
    // 10 mm grid from the same start), efforts to 0.1 %.
    let tally = |better: &dyn Fn(&Evaluation, &Evaluation) -> Option<bool>| {
        paired.iter().fold((0usize, 0usize), |(w, l), (a, p)| match better(a, p) {
            Some(true) => (w + 1, l),
            Some(false) => (w, l + 1),
            None => (w, l),
        })
    };
    let longer = |x: f64, y: f64| ((y - x).abs() >= 1.0).then_some(y > x);
    let range = tally(&|a, p| longer(a.range_mm, p.range_mm));
    let reach = tally(&|a, p| longer(a.longest_mm, p.longest_mm));
    let effort = tally(&|a, p| {
        ((p.medium_effort - a.medium_effort).abs() >= 1e-3 * a.medium_effort)
            .then_some(p.medium_effort < a.medium_effort)
    });
    let d_range = mean(paired.iter().map(|(a, p)| p.range_mm - a.range_mm)) / 10.0;
    let d_reach = mean(paired.iter().map(|(a, p)| p.longest_mm - a.longest_mm)) / 10.0;
    let d_effort = mean(
        paired.iter().map(|(a, p)| (p.medium_effort - a.medium_effort) / a.medium_effort * 100.0),
    );
    let over_rounds = |f: &dyn Fn(&Evaluation) -> f64| {
        t.runs
            .iter()
            .map(|r| f(&r.practice[r.practice.len() - 1]) - f(&r.practice[0]))
            .collect::<Vec<_>>()
    };
    let max_of = |v: Vec<f64>| v.into_iter().fold(f64::NEG_INFINITY, f64::max);
    let max_range_gain = max_of(over_rounds(&|e| e.range_mm)) / 10.0;
    let max_reach_gain = max_of(over_rounds(&|e| e.longest_mm)) / 10.0;
    let max_saving = max_of(
        t.runs
            .iter()
            .map(|r| {
                let (p0, p1) = (&r.practice[0], &r.practice[r.practice.len() - 1]);
                (p0.medium_effort - p1.medium_effort) / p0.medium_effort * 100.0
            })
            .collect(),
    );
    let _ = writeln!(
        s,
        "\nAfter all rounds, mental practice against reality alone (same real trials, paired by seed; \
         better / worse / tied runs of {n}): learned range {d_range:+.1} cm on average ({} / {} / {}); \
         longest real throw {d_reach:+.1} cm ({} / {} / {}); medium-distance effort {d_effort:+.1} % \
         ({} / {} / {}). Over its rounds, the practice arm's executed throws gained at most \
         {max_range_gain:.1} cm of learned range and {max_reach_gain:.1} cm of longest throw, and saved \
         at most {max_saving:.0} % of the medium-distance effort (the paper: throws up to 8 cm farther, \
         up to 40 % less effort at medium distances).\n",
        range.0,
        range.1,
        n - range.0 - range.1,
        reach.0,
        reach.1,
        n - reach.0 - reach.1,
        effort.0,
        effort.1,
        n - effort.0 - effort.1,
    );
    let _ = writeln!(
        s,
        "**At an equal number of real trials, does mental practice beat GFI on reality alone?** \
         By the learned range, {}; by the longest throw, {}; by the effort at medium distances, {}.\n",
        verdict(range, n),
        verdict(reach, n),
        verdict(effort, n)
    );
    let sim_s = mean(rounds.iter().map(|r| r.sim_seconds));
    let _ = writeln!(
        s,
        "Simulated trials: {} per round in {:.2} s on one core on average ({:.0} trials/s; the paper: \
         2000 in about 45 minutes on a SPARC 10).\n",
        c.sim_trials,
        sim_s,
        c.sim_trials as f64 / sim_s
    );
    let _ = writeln!(s, "## Figures\n");
    for (stem, what) in [
        ("sim2real_range", "learned range against real trials"),
        ("sim2real_effort", "medium-distance effort against real trials"),
        ("sim2real_calibration", "the model's error before and after each calibration"),
    ] {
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

/// The figures.
pub fn write_plots(t: &SimToReal, dir: &std::path::Path) -> Result<(), ExperimentError> {
    for (stem, chart) in charts(t) {
        crate::plots::render(&chart, dir, stem)?;
    }
    Ok(())
}

/// Every figure: (file stem, chart), in the order written.
pub(crate) fn charts(t: &SimToReal) -> Vec<(&'static str, crate::plots::Chart)> {
    use crate::plots::{Band, COLORS, Chart, Kind, Marker, Series, Style, XAxis};
    let mut out = Vec::new();
    let evals = t.runs.first().map_or(0, |r| r.alone.len());
    let trials: Vec<f64> = (0..evals).map(|k| t.runs[0].alone[k].real_trials as f64).collect();
    let arm = |practice: bool, f: &dyn Fn(&Evaluation) -> f64, unit: f64| -> Vec<(f64, Cell)> {
        (0..evals).map(|k| (trials[k], cell_of(&t.runs, practice, k, |e| f(e) / unit))).collect()
    };
    for (stem, title, y_label, f, unit) in [
        (
            "sim2real_range",
            "learned range against real trials",
            "learned range (cm)",
            (&|e: &Evaluation| e.range_mm) as &dyn Fn(&Evaluation) -> f64,
            10.0,
        ),
        (
            "sim2real_effort",
            "medium-distance effort against real trials",
            "mean best-entry effort, medium distances",
            &|e: &Evaluation| e.medium_effort,
            1.0,
        ),
    ] {
        let mut bands = Vec::new();
        let mut series = Vec::new();
        for (i, (name, practice)) in
            [("reality alone", false), ("with mental practice", true)].into_iter().enumerate()
        {
            let pts = arm(practice, f, unit);
            let style = Style::nth(i);
            bands.push(Band {
                name: format!("{name}: middle half"),
                points: pts.iter().map(|(x, c)| (*x, c.q25, c.q75)).collect(),
                color: style.color,
            });
            series.push(Series {
                name: format!("{name} (mean of {})", t.runs.len()),
                points: pts.iter().map(|(x, c)| (*x, c.mean)).collect(),
                style,
                kind: Kind::Line,
            });
        }
        let chart = Chart {
            title: title.into(),
            x_label: "real trials, teachers included".into(),
            y_label: y_label.into(),
            x_axis: XAxis::Linear,
            bands,
            series,
        };
        out.push((stem, chart));
    }
    // Calibration: the model's error before and after each calibration.
    let cals: Vec<&Calibration> =
        t.runs.iter().flat_map(|r| r.rounds.iter().map(|x| &x.calibration)).collect();
    let at = |f: &dyn Fn(&Calibration) -> f64| -> Vec<(f64, f64)> {
        cals.iter().enumerate().map(|(i, c)| ((i + 1) as f64, f(c))).collect()
    };
    let series = vec![
        Series {
            name: "calibration throws, before".into(),
            points: at(&|c| c.error_before_cm),
            style: Style { color: COLORS[0], dashed: false, marker: Marker::Circle },
            kind: Kind::Points,
        },
        Series {
            name: "calibration throws, after".into(),
            points: at(&|c| c.error_after_cm),
            style: Style { color: COLORS[0], dashed: false, marker: Marker::Cross },
            kind: Kind::Points,
        },
        Series {
            name: "held-out throws, before".into(),
            points: at(&|c| c.held_out_before_cm),
            style: Style { color: COLORS[1], dashed: false, marker: Marker::Square },
            kind: Kind::Points,
        },
        Series {
            name: "held-out throws, after".into(),
            points: at(&|c| c.held_out_after_cm),
            style: Style { color: COLORS[1], dashed: false, marker: Marker::Triangle },
            kind: Kind::Points,
        },
    ];
    let chart = Chart {
        title: "the crude model's error on real throws, before and after calibration".into(),
        x_label: "calibration (run by run, round by round)".into(),
        y_label: "mean |model − real| (cm)".into(),
        x_axis: XAxis::Integer,
        bands: Vec::new(),
        series,
    };
    out.push(("sim2real_calibration", chart));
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

/// The answer for one measure from (runs where practice did better, did worse) of `n`.
fn verdict((better, worse): (usize, usize), n: usize) -> String {
    let tied = n - better - worse;
    if better * 2 > n {
        format!("yes (better in {better} of {n} runs)")
    } else if worse * 2 > n {
        format!("no (reality alone better in {worse} of {n} runs)")
    } else {
        format!("not clearly (better in {better}, worse in {worse}, tied in {tied} of {n} runs)")
    }
}
