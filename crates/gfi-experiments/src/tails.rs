//! Tails and asymptotes: every learner for many seeds on every Table 2 row and on members of
//! the benchmark family ([`crate::family`]), its performance recorded at a ladder of budgets
//! (executions, teacher seeds included) from one run per seed, and per task × learner × budget
//! the mean, median, 90th percentile and worst seed, each also as a ratio to the known optimum
//! (Table 2's Opt for its rows, the family's closed form for its members).
//!
//! Every run is a pure function of (master seed, task, learner, seed index): run r of learner m
//! on task t uses the ChaCha stream (t << 40) | (m << 32) | r under the master seed, with t the
//! Table 2 row index (0 to 3, so that with Table 2's master seed the first runs are Table 2's
//! own) or 16 + the member's index in [`Member::all`], and m the learner's field in Table 2's
//! stream index (0 GFI paper, 1 GFI paper + ARE, 2 Moore, 3 RFI, 4 GFI ours). The jobs run
//! through [`crate::runner::par_map`], so the results are bit-identical at any thread count.
//!
//! The worst seed of each task × learner at the largest budget is run again (the same stream
//! gives the same run) and its learner saved (`worst_<task>_<learner>.gfi`) for study; the rerun
//! must reproduce the recorded curve bit for bit.

use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};

use gfi_core::{
    ActionBounds, GfiConfig, GoalChoice, Learner, LearnerConfig, Method, MooreConfig, Penalty,
    Plant, Region, RfiConfig, query,
};
use thrower_rigid::optimum::{OptimumConfig, optimum_curve};
use thrower_rigid::{RigidConfig, Thrower1d, Thrower2d};

use crate::error::ExperimentError;
use crate::family::{FamilyPlant, Member};
use crate::single::Task;
use crate::state::StateInfo;
use crate::table2::{Learners, Table2Config, ramps, rfi_box, seeds_2d};

/// Everything a tails run depends on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TailsConfig {
    /// Master seed.
    pub master_seed: u64,
    /// Seeds (independent runs) per task × learner.
    pub runs: usize,
    /// The budgets at which performance is recorded (executions, teacher seeds included),
    /// strictly increasing: one run per seed goes to the largest.
    pub budgets: Vec<u64>,
    /// Table 2's rows, by their command-line names (1d-2.5k, 1d-5k, 1d-10k, 2d).
    pub rigid: Vec<String>,
    /// Members of the benchmark family, by name (`family-m12-n1-valley`, …).
    pub family: Vec<String>,
    /// The learners, in report order.
    pub learners: Vec<Learners>,
    /// GFI as the paper describes it ([`GfiConfig::paper`]).
    pub gfi_paper: GfiConfig,
    /// Our GFI ([`GfiConfig::default`]).
    pub gfi_ours: GfiConfig,
    /// The paper's ARE (for `GfiPaperAre`): the frontier's width as a fraction of the range.
    pub are_step_fraction: f64,
    /// Table 2's RFI box for shoulder and elbow (rad/s): [lo, hi]. The family's RFI samples
    /// its whole action box.
    pub rfi_arm_box: [f64; 2],
    /// Table 2's RFI box for the waist (rad/s).
    pub rfi_waist_box: [f64; 2],
    /// Table 2's teacher seeds: shoulder ramps v_k = c·k/6 for these c (rad/s).
    pub seed_ramps: Vec<f64>,
    /// The seeds' elbow ramp as a multiple of the shoulder ramp.
    pub seed_elbow_ratio: f64,
    /// Table 2's 2-d teacher seeds: lateral landing fractions (see [`Table2Config`]).
    pub seed_lateral_fractions: Vec<f64>,
}

/// The family members of the full run: the narrow valley at every action dimension (1-d
/// results), and at M = 12 the valley in 2-d and the two other hard variants in 1-d and 2-d.
pub const FULL_FAMILY: [&str; 9] = [
    "family-m4-n1-valley",
    "family-m12-n1-valley",
    "family-m32-n1-valley",
    "family-m64-n1-valley",
    "family-m12-n2-valley",
    "family-m12-n1-basins",
    "family-m12-n2-basins",
    "family-m12-n1-costly",
    "family-m12-n2-costly",
];

impl TailsConfig {
    /// The full run: 50 seeds, budgets 100 to 5000, Table 2's four rows and the family
    /// members of [`FULL_FAMILY`], four learners. (50 seeds, not 100: at 100 the run needs
    /// about 1700 CPU seconds, over 10 minutes on 2 cores; `docs/gfi-core.md`.)
    pub fn full() -> Self {
        let t2 = Table2Config::full();
        Self {
            master_seed: t2.master_seed,
            runs: 50,
            budgets: vec![100, 200, 500, 1000, 2000, 5000],
            rigid: ["1d-2.5k", "1d-5k", "1d-10k", "2d"].iter().map(|s| s.to_string()).collect(),
            family: FULL_FAMILY.iter().map(|s| s.to_string()).collect(),
            learners: vec![Learners::GfiOurs, Learners::GfiPaper, Learners::Moore, Learners::Rfi],
            gfi_paper: t2.gfi_paper,
            gfi_ours: t2.gfi_ours,
            are_step_fraction: t2.are_step_fraction,
            rfi_arm_box: t2.rfi_arm_box,
            rfi_waist_box: t2.rfi_waist_box,
            seed_ramps: t2.seed_ramps,
            seed_elbow_ratio: t2.seed_elbow_ratio,
            seed_lateral_fractions: t2.seed_lateral_fractions,
        }
    }

    /// The quick variant for tests: 3 seeds, budgets 20, 50 and 100, Table 2's first row and
    /// two small family members.
    pub fn quick() -> Self {
        Self {
            runs: 3,
            budgets: vec![20, 50, 100],
            rigid: vec!["1d-2.5k".into()],
            family: vec!["family-m4-n1-valley".into(), "family-m4-n2-basins".into()],
            ..Self::full()
        }
    }

    /// The Table 2 configuration whose helpers build the rigid rows' seeds and RFI boxes.
    fn table2(&self) -> Table2Config {
        let last = self.budgets.last().copied().unwrap_or(0);
        Table2Config {
            master_seed: self.master_seed,
            runs: self.runs,
            tries: last,
            catch_up_max: last,
            gfi_paper: self.gfi_paper.clone(),
            gfi_ours: self.gfi_ours.clone(),
            are_step_fraction: self.are_step_fraction,
            rfi_arm_box: self.rfi_arm_box,
            rfi_waist_box: self.rfi_waist_box,
            seed_ramps: self.seed_ramps.clone(),
            seed_elbow_ratio: self.seed_elbow_ratio,
            seed_lateral_fractions: self.seed_lateral_fractions.clone(),
            ..Table2Config::full()
        }
    }

    /// The rigid tasks, parsed (unknown names are `None`).
    fn rigid_tasks(&self) -> Vec<Option<Task>> {
        self.rigid.iter().map(|s| Task::parse(s)).collect()
    }

    /// Checks every setting before anything is written or learned; an error names the setting
    /// that is wrong and why (its own range first, then relations to other settings).
    pub fn validate(&self) -> Result<(), ExperimentError> {
        let bad = |name: &'static str, value: f64, reason: String| {
            Err(ExperimentError::InvalidConfig { name, value, reason })
        };
        let max_runs = 1usize << 20;
        if self.runs == 0 || self.runs > max_runs {
            return bad("runs", self.runs as f64, format!("must be from 1 to {max_runs}"));
        }
        let max_budgets = 64;
        if self.budgets.is_empty() || self.budgets.len() > max_budgets {
            return bad(
                "budgets",
                self.budgets.len() as f64,
                format!("the number of budgets must be from 1 to {max_budgets}"),
            );
        }
        let max_entries = gfi_core::limits::MAX_ENTRIES as u64;
        if let Some(&b) = self.budgets.iter().find(|&&b| b > max_entries) {
            return bad(
                "budgets",
                b as f64,
                format!("every budget must be at most the table size limit {max_entries}"),
            );
        }
        if let Some(w) = self.budgets.windows(2).find(|w| w[1] <= w[0]) {
            return bad(
                "budgets",
                w[1] as f64,
                format!("the budgets must increase strictly ({} then {})", w[0], w[1]),
            );
        }
        let seeds = self.seed_ramps.len().max(3) as u64;
        if self.budgets[0] < seeds + 1 {
            return bad(
                "budgets",
                self.budgets[0] as f64,
                format!(
                    "the smallest budget must be at least {}: the {seeds} teacher seeds count as \
                     executions, and one must be left to learn",
                    seeds + 1
                ),
            );
        }
        if self.rigid.is_empty() && self.family.is_empty() {
            return bad("rigid", 0.0, "rigid and family are both empty: no task to run".into());
        }
        for (i, (name, task)) in self.rigid.iter().zip(self.rigid_tasks()).enumerate() {
            if task.is_none() {
                return Err(ExperimentError::InvalidSetting {
                    name: "rigid",
                    value: name.clone(),
                    reason: "not a Table 2 row (1d-2.5k, 1d-5k, 1d-10k, 2d)".into(),
                });
            }
            if self.rigid[..i].contains(name) {
                return Err(ExperimentError::InvalidSetting {
                    name: "rigid",
                    value: name.clone(),
                    reason: "listed twice".into(),
                });
            }
        }
        for (i, name) in self.family.iter().enumerate() {
            if Member::parse(name).is_none() {
                return Err(ExperimentError::InvalidSetting {
                    name: "family",
                    value: name.clone(),
                    reason: "not a member of the family (family-m<4|12|32|64>-n<1|2>-\
                             <round|valley|basins|costly>)"
                        .into(),
                });
            }
            if self.family[..i].contains(name) {
                return Err(ExperimentError::InvalidSetting {
                    name: "family",
                    value: name.clone(),
                    reason: "listed twice".into(),
                });
            }
        }
        if self.learners.is_empty() {
            return bad("learners", 0.0, "at least one learner is needed".into());
        }
        for (i, l) in self.learners.iter().enumerate() {
            if self.learners[..i].contains(l) {
                return Err(ExperimentError::InvalidSetting {
                    name: "learners",
                    value: l.label().into(),
                    reason: "listed twice".into(),
                });
            }
        }
        // The settings shared with Table 2 (learner configurations, ARE, RFI boxes, teacher
        // seeds), by Table 2's own checks under the same names.
        self.table2().validate()?;
        // The learner configurations at every family member's shape.
        for member in self.family.iter().filter_map(|n| Member::parse(n)) {
            let region =
                Region::new(vec![0.0; member.n], crate::family::REGION_UPPER[..member.n].to_vec());
            for gfi in [&self.gfi_paper, &self.gfi_ours] {
                LearnerConfig::new(Method::Gfi(gfi.clone()), region.clone(), 0)
                    .validate(member.n, member.m)?;
            }
        }
        Ok(())
    }
}

/// The field of a learner in the stream index (Table 2's).
fn learner_field(l: Learners) -> u64 {
    match l {
        Learners::GfiPaper => 0,
        Learners::GfiPaperAre => 1,
        Learners::Moore => 2,
        Learners::Rfi => 3,
        Learners::GfiOurs => 4,
    }
}

/// The learner's command-line name (as `gfi run --learner` spells it).
pub fn learner_name(l: Learners) -> &'static str {
    match l {
        Learners::GfiPaper => "gfi-paper",
        Learners::GfiPaperAre => "gfi-paper-are",
        Learners::Moore => "moore",
        Learners::Rfi => "rfi",
        Learners::GfiOurs => "gfi",
    }
}

/// The stream index of run `run` of learner `l` on the task with stream field `task`.
pub fn stream_of(task: u64, l: Learners, run: usize) -> u64 {
    (task << 40) | (learner_field(l) << 32) | run as u64
}

/// One budget's summary over the seeds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BudgetSummary {
    /// Executions, teacher seeds included.
    pub budget: u64,
    /// Mean performance (mean penalty over the grid, best-entry lookup).
    pub mean: f64,
    /// Median.
    pub median: f64,
    /// 90th percentile (linear interpolation between order statistics).
    pub p90: f64,
    /// The worst seed's performance.
    pub worst: f64,
    /// Which seed (run index; the lowest of equal values).
    pub worst_run: usize,
    /// Its stream index.
    pub worst_stream: u64,
    /// mean / Opt.
    pub mean_ratio: f64,
    /// median / Opt.
    pub median_ratio: f64,
    /// p90 / Opt.
    pub p90_ratio: f64,
    /// worst / Opt.
    pub worst_ratio: f64,
}

/// The quantile `p` of sorted values (linear interpolation), NaN for none.
fn quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let x = p * (sorted.len() - 1) as f64;
    let (i, f) = (x.floor() as usize, x - x.floor());
    if i + 1 < sorted.len() { sorted[i] * (1.0 - f) + sorted[i + 1] * f } else { sorted[i] }
}

impl BudgetSummary {
    /// The summary of `values` (one per seed, in run order) against `opt`.
    pub fn of(budget: u64, values: &[f64], opt: f64, stream: impl Fn(usize) -> u64) -> Self {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let mean = if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 };
        let mut worst_run = 0;
        for (i, x) in values.iter().enumerate() {
            if x.total_cmp(&values[worst_run]).is_gt() {
                worst_run = i;
            }
        }
        let worst = values.get(worst_run).copied().unwrap_or(f64::NAN);
        let (median, p90) = (quantile(&v, 0.5), quantile(&v, 0.9));
        Self {
            budget,
            mean,
            median,
            p90,
            worst,
            worst_run,
            worst_stream: stream(worst_run),
            mean_ratio: mean / opt,
            median_ratio: median / opt,
            p90_ratio: p90 / opt,
            worst_ratio: worst / opt,
        }
    }
}

/// One learner on one task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnerTails {
    /// The learner.
    pub learner: Learners,
    /// Per seed (run order): the performance at each budget.
    pub runs: Vec<Vec<f64>>,
    /// Per budget: the summary over the seeds.
    pub budgets: Vec<BudgetSummary>,
    /// Seeds that improved by less than 1 % from the second-largest budget to the largest
    /// (0 with a single budget).
    pub stalled: usize,
    /// The file the worst seed's learner was saved to (at the largest budget), if saved.
    pub worst_state: Option<String>,
}

/// One task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskTails {
    /// Its name in the configuration (`1d-2.5k`, `family-m12-n1-valley`).
    pub name: String,
    /// Its label in the report (Table 2's row label for the rigid rows).
    pub label: String,
    /// Task dimension.
    pub task_dim: usize,
    /// Action dimension.
    pub action_dim: usize,
    /// The optimal performance over the grid.
    pub opt: f64,
    /// Where Opt comes from.
    pub opt_source: String,
    /// Goals of the evaluation grid.
    pub grid_size: usize,
    /// Its stream field (t in the stream index).
    pub stream_task: u64,
    /// Every learner, in the configuration's order.
    pub learners: Vec<LearnerTails>,
}

/// The whole experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tails {
    /// The configuration.
    pub config: TailsConfig,
    /// Every task: Table 2's rows, then the family's members, in the configuration's order.
    pub tasks: Vec<TaskTails>,
}

/// What the jobs of one task share, whatever its dimensions.
trait TaskJob: Sync + Send {
    /// The task's description (without learners).
    fn info(&self) -> &TaskTails;
    /// One seed's performance at every budget.
    fn run_seed(
        &self,
        cfg: &TailsConfig,
        l: Learners,
        run: usize,
    ) -> Result<Vec<f64>, ExperimentError>;
    /// The same run, its learner saved to `path`; returns its curve.
    fn save_seed(
        &self,
        cfg: &TailsConfig,
        l: Learners,
        run: usize,
        path: &Path,
    ) -> Result<Vec<f64>, ExperimentError>;
}

/// A task of dimensions N × M on plant P.
struct Job<const N: usize, const M: usize, P> {
    info: TaskTails,
    plant: P,
    region: Region,
    grid: Vec<[f64; N]>,
    seeds: Vec<[f64; M]>,
    rfi: ActionBounds,
}

impl<const N: usize, const M: usize, P: Plant<N, M> + Clone + Sync + Send> Job<N, M, P> {
    fn learn(
        &self,
        cfg: &TailsConfig,
        which: Learners,
        run: usize,
    ) -> Result<(Vec<f64>, Learner<N, M>), ExperimentError> {
        let mut p = self.plant.clone();
        let method = match which {
            Learners::GfiPaper | Learners::GfiPaperAre => Method::Gfi(cfg.gfi_paper.clone()),
            Learners::GfiOurs => Method::Gfi(cfg.gfi_ours.clone()),
            Learners::Moore => Method::Moore(MooreConfig::default()),
            Learners::Rfi => Method::Rfi(RfiConfig { sampling: self.rfi.clone() }),
        };
        let mut lc = LearnerConfig::new(method, self.region.clone(), cfg.master_seed);
        lc.stream_index = stream_of(self.info.stream_task, which, run);
        if let Learners::GfiPaperAre = which {
            lc.goal = GoalChoice::Frontier { axis: 0, step_fraction: cfg.are_step_fraction };
        }
        let mut l = Learner::<N, M>::new(lc, p.bounds())?;
        l.seed(&mut p, &self.seeds)?;
        let penalty = Penalty::default();
        let mut curve = Vec::with_capacity(cfg.budgets.len());
        for &b in &cfg.budgets {
            if b > l.iteration() {
                l.run(&mut p, b - l.iteration())?;
            }
            curve.push(query::performance(l.table(), &self.grid, &penalty)?.penalty);
        }
        Ok((curve, l))
    }
}

impl<const N: usize, const M: usize, P: Plant<N, M> + Clone + Sync + Send> TaskJob
    for Job<N, M, P>
{
    fn info(&self) -> &TaskTails {
        &self.info
    }

    fn run_seed(
        &self,
        cfg: &TailsConfig,
        l: Learners,
        run: usize,
    ) -> Result<Vec<f64>, ExperimentError> {
        Ok(self.learn(cfg, l, run)?.0)
    }

    fn save_seed(
        &self,
        cfg: &TailsConfig,
        l: Learners,
        run: usize,
        path: &Path,
    ) -> Result<Vec<f64>, ExperimentError> {
        let (curve, mut learner) = self.learn(cfg, l, run)?;
        let info = StateInfo {
            command: "tails".into(),
            learner: learner_name(l).into(),
            task: Some(self.info.name.clone()),
            hello: None,
        };
        learner.set_metadata(Some(info.to_metadata()?))?;
        crate::persist::save_learner(&learner, path)?;
        Ok(curve)
    }
}

/// The task's description before its runs.
fn info(
    name: &str,
    label: &str,
    (n, m): (usize, usize),
    opt: f64,
    opt_source: &str,
    grid_size: usize,
    stream_task: u64,
) -> TaskTails {
    TaskTails {
        name: name.into(),
        label: label.into(),
        task_dim: n,
        action_dim: m,
        opt,
        opt_source: opt_source.into(),
        grid_size,
        stream_task,
        learners: Vec::new(),
    }
}

/// Table 2's Opt over `grid` (the per-goal SQP optimum, as `table2` computes it).
fn rigid_opt<const N: usize, const A: usize, T: thrower_rigid::optimum::Differentiable<N, A>>(
    t: &T,
    grid: &[[f64; N]],
) -> Result<f64, ExperimentError> {
    let sols = optimum_curve(t, grid, &[], &OptimumConfig::default())?;
    let found: Vec<f64> = sols.iter().flatten().map(|s| s.effort).collect();
    if found.len() != grid.len() {
        return Err(ExperimentError::InvalidConfig {
            name: "unreachable goals in grid",
            value: (grid.len() - found.len()) as f64,
            reason: format!(
                "the optimum search found no action for these goals of the {}-goal grid",
                grid.len()
            ),
        });
    }
    Ok(found.iter().sum::<f64>() / found.len() as f64)
}

/// One task to build: a Table 2 row or a family member.
#[derive(Debug, Clone, Copy)]
enum Spec {
    Rigid(Task),
    Family(Member),
}

/// Table 2's row index and label of a rigid task.
fn rigid_row(t: Task) -> (u64, &'static str, f64) {
    match t {
        Task::OneD2500 => (0, "1d 2.5k", 2500.0),
        Task::OneD5000 => (1, "1d 5k", 5000.0),
        Task::OneD10000 => (2, "1d 10k", 10000.0),
        Task::TwoD => (3, "2d 2.5,1.2k", 2500.0),
    }
}

/// The stream field of family member `m`.
fn family_field(m: &Member) -> u64 {
    16 + m.index() as u64
}

fn family_job<const N: usize, const M: usize>(
    member: &Member,
) -> Result<Box<dyn TaskJob>, ExperimentError> {
    let plant = FamilyPlant::<N, M>::new(member.variant)?;
    let grid = FamilyPlant::<N, M>::grid()?;
    let opt = plant.opt(&grid)?;
    let name = member.name();
    Ok(Box::new(Job {
        info: info(&name, &name, (N, M), opt, "closed form", grid.len(), family_field(member)),
        seeds: plant.teacher_seeds()?,
        rfi: FamilyPlant::<N, M>::action_bounds()?,
        region: FamilyPlant::<N, M>::region(),
        grid,
        plant,
    }))
}

fn build(spec: Spec, cfg: &TailsConfig) -> Result<Box<dyn TaskJob>, ExperimentError> {
    match spec {
        Spec::Rigid(task) => {
            let t2 = cfg.table2();
            let (row, label, range) = rigid_row(task);
            if task == Task::TwoD {
                let t = Thrower2d::new(RigidConfig::default())?;
                let region = Region::new(vec![0.0, 0.0], vec![2500.0, 1200.0]);
                let grid = query::grid(&region, [26, 13])?;
                let opt = rigid_opt(&t, &grid)?;
                let seeds = seeds_2d(&t2, &t, region.upper[1] - region.lower[1])?;
                Ok(Box::new(Job {
                    info: info(task.name(), label, (2, 18), opt, "SQP (Table 2)", grid.len(), row),
                    plant: t,
                    region,
                    grid,
                    seeds,
                    rfi: rfi_box::<18>(&t2, true)?,
                }))
            } else {
                let t = Thrower1d::new(RigidConfig::default())?;
                let region = Region::new(vec![0.0], vec![range]);
                let grid = query::grid(&region, [101])?;
                let opt = rigid_opt(&t, &grid)?;
                Ok(Box::new(Job {
                    info: info(task.name(), label, (1, 12), opt, "SQP (Table 2)", grid.len(), row),
                    plant: t,
                    region,
                    grid,
                    seeds: ramps::<12>(&t2.seed_ramps, t2.seed_elbow_ratio, false),
                    rfi: rfi_box::<12>(&t2, false)?,
                }))
            }
        }
        Spec::Family(m) => match (m.n, m.m) {
            (1, 4) => family_job::<1, 4>(&m),
            (1, 12) => family_job::<1, 12>(&m),
            (1, 32) => family_job::<1, 32>(&m),
            (1, 64) => family_job::<1, 64>(&m),
            (2, 4) => family_job::<2, 4>(&m),
            (2, 12) => family_job::<2, 12>(&m),
            (2, 32) => family_job::<2, 32>(&m),
            (2, 64) => family_job::<2, 64>(&m),
            (n, a) => Err(ExperimentError::InvalidConfig {
                name: "family",
                value: a as f64,
                reason: format!("no plant of {n}-d results and {a}-d actions"),
            }),
        },
    }
}

fn specs(cfg: &TailsConfig) -> Vec<Spec> {
    let mut out: Vec<Spec> = cfg.rigid_tasks().into_iter().flatten().map(Spec::Rigid).collect();
    out.extend(cfg.family.iter().filter_map(|n| Member::parse(n)).map(Spec::Family));
    out
}

/// Number of learner runs [`run_with_progress`] performs (for a progress bar): every seed,
/// then each task × learner's worst seed again.
pub fn job_count(cfg: &TailsConfig) -> u64 {
    let cells = (specs(cfg).len() * cfg.learners.len()) as u64;
    cells * cfg.runs as u64 + cells
}

/// The file a worst seed's learner is saved to.
pub fn worst_state_file(task: &str, l: Learners) -> String {
    format!("worst_{}_{}.gfi", crate::plots::slug(task), learner_name(l))
}

/// Runs the experiment without saving states.
pub fn run(cfg: &TailsConfig) -> Result<Tails, ExperimentError> {
    run_with_progress(cfg, None, &|| {})
}

/// Runs the experiment, calling `progress` after each of the [`job_count`] learner runs (from
/// worker threads, in any order; the results do not depend on it). With `states`, each task ×
/// learner's worst seed at the largest budget is run again and its learner saved there (the
/// directory must be prepared); without, only the seeds are run.
pub fn run_with_progress(
    cfg: &TailsConfig,
    states: Option<&Path>,
    progress: &(dyn Fn() + Sync),
) -> Result<Tails, ExperimentError> {
    cfg.validate()?;
    let specs = specs(cfg);
    let jobs: Vec<Box<dyn TaskJob>> =
        crate::runner::par_map(&specs, |_, s| build(*s, cfg), &|| {})?;
    let seeds: Vec<(usize, Learners, usize)> = (0..jobs.len())
        .flat_map(|t| cfg.learners.iter().flat_map(move |&l| (0..cfg.runs).map(move |r| (t, l, r))))
        .collect();
    let curves =
        crate::runner::par_map(&seeds, |_, &(t, l, r)| jobs[t].run_seed(cfg, l, r), progress)?;
    let last = cfg.budgets.len() - 1;
    let mut tasks: Vec<TaskTails> = Vec::with_capacity(jobs.len());
    let mut chunks = curves.chunks(cfg.runs);
    for job in &jobs {
        let mut task = job.info().clone();
        for &l in &cfg.learners {
            let runs: Vec<Vec<f64>> = chunks.next().map(|c| c.to_vec()).unwrap_or_default();
            let budgets = cfg
                .budgets
                .iter()
                .enumerate()
                .map(|(k, &b)| {
                    let at: Vec<f64> = runs.iter().map(|c| c[k]).collect();
                    BudgetSummary::of(b, &at, task.opt, |r| stream_of(task.stream_task, l, r))
                })
                .collect();
            let stalled = if last == 0 {
                0
            } else {
                runs.iter().filter(|c| c[last] > 0.99 * c[last - 1]).count()
            };
            task.learners.push(LearnerTails {
                learner: l,
                runs,
                budgets,
                stalled,
                worst_state: None,
            });
        }
        tasks.push(task);
    }
    if let Some(dir) = states {
        let cells: Vec<(usize, usize)> =
            (0..tasks.len()).flat_map(|t| (0..cfg.learners.len()).map(move |k| (t, k))).collect();
        let files = crate::runner::par_map(
            &cells,
            |_, &(t, k)| {
                let lt = &tasks[t].learners[k];
                let worst = lt.budgets[last].worst_run;
                let file = worst_state_file(&tasks[t].name, lt.learner);
                let curve = jobs[t].save_seed(cfg, lt.learner, worst, &dir.join(&file))?;
                let same = curve.len() == lt.runs[worst].len()
                    && curve.iter().zip(&lt.runs[worst]).all(|(a, b)| a.to_bits() == b.to_bits());
                if !same {
                    return Err(ExperimentError::InvalidConfig {
                        name: "runs",
                        value: worst as f64,
                        reason: format!(
                            "the rerun of the worst seed of {} on {} did not reproduce its \
                             curve (a run is not a pure function of its stream)",
                            lt.learner.label(),
                            tasks[t].name
                        ),
                    });
                }
                Ok(file)
            },
            progress,
        )?;
        for (&(t, k), f) in cells.iter().zip(files) {
            tasks[t].learners[k].worst_state = Some(f);
        }
    }
    Ok(Tails { config: cfg.clone(), tasks })
}

fn num(v: f64) -> String {
    if v.abs() >= 100.0 { format!("{v:.0}") } else { format!("{v:.1}") }
}

/// The compact table of one task: a row per learner, a column per budget, each cell mean /
/// median / p90 / worst as multiples of Opt.
pub fn compact_table(task: &TaskTails, budgets: &[u64]) -> String {
    let mut s = String::new();
    let _ = write!(s, "| learner |");
    for b in budgets {
        let _ = write!(s, " {b} |");
    }
    let _ = writeln!(s, " stalled |");
    let _ = write!(s, "|---|");
    for _ in budgets {
        let _ = write!(s, "---|");
    }
    let _ = writeln!(s, "---|");
    for lt in &task.learners {
        let _ = write!(s, "| {} |", lt.learner.label());
        for b in &lt.budgets {
            let _ = write!(
                s,
                " {:.2} / {:.2} / {:.2} / {:.2} |",
                b.mean_ratio, b.median_ratio, b.p90_ratio, b.worst_ratio
            );
        }
        let _ = writeln!(s, " {} |", lt.stalled);
    }
    s
}

/// The Markdown report.
pub fn markdown(t: &Tails, revision: &str, wall_seconds: f64) -> String {
    let c = &t.config;
    let mut s = String::new();
    let _ = writeln!(s, "# Tails and asymptotes\n");
    let _ = writeln!(
        s,
        "Each learner ran {} seeds per task, its performance (the mean over the grid of the \
         best entry's penalty, effort + 1 · error, as Table 2's best-entry scoring) recorded at \
         {} executions (teacher seeds included) from one run per seed. Opt: Table 2's SQP \
         optimum for its rows, the closed form for the family's members (`docs/gfi-core.md`, \
         \"Tails and asymptotes\"). \"stalled\": seeds that improved by less than 1 % from the \
         second-largest budget to the largest.\n",
        c.runs,
        c.budgets.iter().map(|b| b.to_string()).collect::<Vec<_>>().join(", ")
    );
    let _ = writeln!(s, "## Summary (× Opt: mean / median / p90 / worst)\n");
    for task in &t.tasks {
        let _ = writeln!(
            s,
            "### {} (N = {}, M = {}; Opt {} from {}, {} goals)\n",
            task.label,
            task.task_dim,
            task.action_dim,
            num(task.opt),
            task.opt_source,
            task.grid_size
        );
        let _ = writeln!(s, "{}", compact_table(task, &c.budgets));
    }
    let _ = writeln!(s, "## Every cell\n");
    let _ = writeln!(
        s,
        "| task | learner | budget | mean | median | p90 | worst (seed) | mean/Opt | median/Opt | p90/Opt | worst/Opt |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|");
    for task in &t.tasks {
        for lt in &task.learners {
            for b in &lt.budgets {
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} | {} | {} ({}) | {:.2} | {:.2} | {:.2} | {:.2} |",
                    task.label,
                    lt.learner.label(),
                    b.budget,
                    num(b.mean),
                    num(b.median),
                    num(b.p90),
                    num(b.worst),
                    b.worst_run,
                    b.mean_ratio,
                    b.median_ratio,
                    b.p90_ratio,
                    b.worst_ratio
                );
            }
        }
    }
    let saved: Vec<&str> = t
        .tasks
        .iter()
        .flat_map(|task| task.learners.iter().filter_map(|l| l.worst_state.as_deref()))
        .collect();
    if !saved.is_empty() {
        let _ = writeln!(
            s,
            "\n## Worst seeds' learners\n\nAt the largest budget, saved beside this report (`gfi \
             evaluate --state FILE`, `gfi inspect --state FILE`): {}.",
            saved.iter().map(|f| format!("`{f}`")).collect::<Vec<_>>().join(", ")
        );
    }
    let _ = writeln!(s, "\n## Figures\n");
    let _ = writeln!(
        s,
        "Each seed's performance against the budget (log₂ of penalty / Opt: 0 is the optimum, 1 \
         twice it), a strip of points per learner with its median as a line; PNG and SVG beside \
         this report.\n"
    );
    for (stem, what) in figure_list(t) {
        let _ = writeln!(s, "- {what}: [`{stem}.svg`]({stem}.svg)\n\n  ![{what}]({stem}.png)");
    }
    let _ = writeln!(
        s,
        "\n## Seeds and configuration\n\nMaster seed {}; run r of learner m on task t uses \
         stream (t << 40) | (m << 32) | r (t: Table 2's row index, or 16 + the member's index in \
         the family; m: 0 GFI paper, 1 GFI paper + ARE, 2 Moore, 3 RFI, 4 GFI ours).\n",
        c.master_seed
    );
    let _ = writeln!(s, "```json\n{}\n```\n", serde_json::to_string_pretty(c).unwrap_or_default());
    let _ = writeln!(s, "Revision: `{revision}`. Wall time: {wall_seconds:.1} s.");
    s
}

/// The figures: (file stem, what it shows), in the order written.
pub fn figure_list(t: &Tails) -> Vec<(String, String)> {
    t.tasks
        .iter()
        .map(|task| {
            (
                format!("tails_{}", crate::plots::slug(&task.name)),
                format!("{}: every seed against the budget", task.label),
            )
        })
        .collect()
}

/// The per-seed distribution of one task against the budget.
fn chart(task: &TaskTails, runs: usize) -> crate::plots::Chart {
    use crate::plots::{COLORS, Chart, Kind, Marker, Series, Style, XAxis};
    let k = task.learners.len().max(1) as f64;
    let mut series = Vec::new();
    for (i, lt) in task.learners.iter().enumerate() {
        let style = Style::nth(i);
        // Each learner's strip sits at its own offset around the budget (a log axis: factors),
        // its seeds spread over a narrow band by rank.
        let centre = (i as f64 - (k - 1.0) / 2.0) * 0.05;
        let mut points = Vec::new();
        for (r, curve) in lt.runs.iter().enumerate() {
            let spread = if runs > 1 { (r as f64 / (runs - 1) as f64 - 0.5) * 0.03 } else { 0.0 };
            for (b, v) in lt.budgets.iter().zip(curve) {
                points.push((b.budget as f64 * 10f64.powf(centre + spread), (v / task.opt).log2()));
            }
        }
        series.push(Series {
            name: format!("{}: each of {} seeds", lt.learner.label(), lt.runs.len()),
            points,
            style: Style { color: style.color, dashed: false, marker: style.marker },
            kind: Kind::Points,
        });
        series.push(Series {
            name: format!("{}: median", lt.learner.label()),
            points: lt
                .budgets
                .iter()
                .map(|b| (b.budget as f64 * 10f64.powf(centre), b.median_ratio.log2()))
                .collect(),
            style: Style { color: style.color, dashed: style.dashed, marker: Marker::None },
            kind: Kind::Line,
        });
    }
    if let Some(first) = task.learners.first() {
        let lo = first.budgets.first().map_or(1.0, |b| b.budget as f64);
        let hi = first.budgets.last().map_or(10.0, |b| b.budget as f64);
        series.push(Series {
            name: "Opt".into(),
            points: vec![(lo * 0.8, 0.0), (hi * 1.25, 0.0)],
            style: Style { color: COLORS[6], dashed: true, marker: Marker::None },
            kind: Kind::Line,
        });
    }
    Chart {
        title: format!("{}: every seed's performance against the budget", task.label),
        x_label: "executions, teacher seeds included (log scale)".into(),
        y_label: "log2(penalty / Opt): 0 optimal, 1 twice".into(),
        x_axis: XAxis::Log,
        bands: Vec::new(),
        series,
    }
}

/// Writes every figure into `dir` as PNG and SVG.
pub fn write_plots(t: &Tails, dir: &Path) -> Result<(), ExperimentError> {
    for (task, (stem, _)) in t.tasks.iter().zip(figure_list(t)) {
        crate::plots::render(&chart(task, t.config.runs), dir, &stem)?;
    }
    Ok(())
}

/// Writes `results.json`, the figures and `report.md` (last) into `dir`, each atomically. The
/// worst seeds' states are written by [`run_with_progress`]; the caller prepares the result
/// directory (`persist::prepare_result_dir`) before the run.
pub fn write_outputs(
    t: &Tails,
    dir: &Path,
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

    /// Every figure of a quick run keeps its legend whole inside the canvas.
    #[test]
    fn tails_figures_keep_their_legends_whole() {
        let t = run(&TailsConfig { rigid: Vec::new(), ..TailsConfig::quick() }).unwrap();
        for task in &t.tasks {
            crate::plots::tests::assert_whole(&task.name, &chart(task, t.config.runs));
        }
    }
}
