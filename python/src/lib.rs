//! `gfi._gfi`: the Python bindings of `gfi-core` (the package `gfi` re-exports them).
//!
//! A [`Learner`] holds a `gfi_core::Learner<N, M>` of the dimensions given at run time (see
//! [`shape`]); numpy arrays come in and go out, the GIL is released while Rust computes, and
//! every refusal is a Python exception of `gfi._errors` that leaves the learner as it was.
//! States are the `gfi` tool's files: the same bytes, with the tool's metadata.

mod config;
mod convert;
mod error;
mod plants;
mod shape;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use gfi_core::{GfiError, Learner as CoreLearner, Plant, Region, peek_header, query};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyByteArray, PyBytes, PyDict, PyTuple};

use crate::error::{IntoPy, Kind, class, raise, to_py};
use crate::plants::{Rigid, RigidThrower};
use crate::shape::{
    Asked, FromBytes, MAX_ACTION_DIM, MAX_PENDING, MAX_TASK_DIM, New, Rule, Shaped, Told,
};

/// Proposals asked for together: their ids, actions, goals, origins and sources (row i of
/// each belongs to ``ids[i]``). The arrays are read-only: execute the actions as given.
///
/// ``goals`` holds NaN where a proposal has no goal (random fill-in). ``origins`` names how
/// each action was produced: ``"local-modification"``, ``"combination"``, ``"local-linear"``,
/// ``"uniform"`` or ``"random"``. ``sources`` is the table row (an index into
/// :meth:`Learner.table`'s arrays) a proposal's local candidates were built around, -1 where
/// none: the proposals of one batch aim at different goals from different entries.
#[pyclass(module = "gfi", frozen)]
pub struct Batch {
    ids: Py<PyArray1<i64>>,
    actions: Py<PyArray2<f64>>,
    goals: Py<PyArray2<f64>>,
    sources: Py<PyArray1<i64>>,
    origins: Vec<String>,
}

/// A read-only copy of `arr`.
fn frozen<'py, T>(arr: Bound<'py, T>) -> PyResult<Bound<'py, T>> {
    arr.as_any().call_method1("setflags", (false,))?;
    Ok(arr)
}

impl Batch {
    fn new(py: Python<'_>, asked: &[Asked], n: usize, m: usize) -> PyResult<Self> {
        let k = asked.len();
        let ids: Vec<i64> = asked.iter().map(|a| a.id as i64).collect();
        let sources: Vec<i64> = asked.iter().map(|a| a.source.map_or(-1, |s| s as i64)).collect();
        let mut actions = Vec::with_capacity(k * m);
        let mut goals = Vec::with_capacity(k * n);
        for a in asked {
            actions.extend_from_slice(&a.action);
            match &a.goal {
                Some(g) => goals.extend_from_slice(g),
                None => goals.extend(std::iter::repeat_n(f64::NAN, n)),
            }
        }
        Ok(Self {
            ids: frozen(PyArray1::from_vec(py, ids))?.unbind(),
            actions: frozen(PyArray1::from_vec(py, actions).reshape([k, m])?)?.unbind(),
            goals: frozen(PyArray1::from_vec(py, goals).reshape([k, n])?)?.unbind(),
            sources: frozen(PyArray1::from_vec(py, sources))?.unbind(),
            origins: asked.iter().map(|a| origin_name(a.origin)).collect(),
        })
    }
}

#[pymethods]
impl Batch {
    /// The proposals' ids (int64, k), to tell their outcomes with.
    #[getter]
    fn ids<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        self.ids.bind(py).clone()
    }

    /// The actions to execute (k × M).
    #[getter]
    fn actions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.actions.bind(py).clone()
    }

    /// The goals aimed at (k × N; NaN where a proposal has none).
    #[getter]
    fn goals<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.goals.bind(py).clone()
    }

    /// The table row each proposal was built around (int64, k; -1 where none).
    #[getter]
    fn sources<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        self.sources.bind(py).clone()
    }

    /// How each action was produced (k names).
    #[getter]
    fn origins(&self) -> Vec<String> {
        self.origins.clone()
    }

    fn __len__(&self) -> usize {
        self.origins.len()
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let ids: Vec<i64> = self.ids.bind(py).to_vec().unwrap_or_default();
        format!("Batch(ids={ids:?}, origins={:?})", self.origins)
    }
}

/// The kebab-case name of an origin (`LocalModification` → `"local-modification"`).
fn origin_name(o: gfi_core::Origin) -> String {
    let camel = serde_json::to_value(o)
        .ok()
        .and_then(|v| v.as_str().map(str::to_owned))
        .unwrap_or_else(|| format!("{o:?}"));
    let mut out = String::with_capacity(camel.len() + 4);
    for (i, ch) in camel.chars().enumerate() {
        if ch.is_ascii_uppercase() {
            if i > 0 {
                out.push('-');
            }
            out.push(ch.to_ascii_lowercase());
        } else {
            out.push(ch);
        }
    }
    out
}

/// A learner of Guided Table Fill In (or of its two baselines) over runtime dimensions: N-d
/// results (1–3) and M-d actions (1–64), in the pycma/Optuna ask-and-tell style.
///
/// ``bounds=(lower, upper)`` is the action box (M values each), ``region=(goal_lower,
/// goal_upper)`` the desired region of results (N values each). ``method`` is ``"gfi"`` (ours),
/// ``"gfi-paper"`` (the paper's algorithm), ``"gfi-paper-are"`` (with its range expansion),
/// ``"gfi-open-range"`` (ours for a range not known in advance), ``"moore"`` or ``"rfi"``.
/// ``seed`` is the master seed (the same seed and the same answers give the same bits), and
/// ``error_weight`` the penalty's weight of a unit of result error against a unit of effort.
/// Any other keyword sets a field of the learner's configuration (``goal``, ``goodness_k``,
/// ``penalty``, ``stream_index``) or of the method's (``local_candidates``, ``screen``, ...;
/// nested mappings are merged): see :attr:`config` for every name and default.
///
/// Guided methods propose from successful entries: :meth:`seed` the table first (teacher
/// actions, or random ones that you executed).
///
/// >>> import numpy as np, gfi
/// >>> # A redundant plant: result = a0 + a1 + a2, effort = a0² + a1² + a2².
/// >>> learner = gfi.Learner(bounds=([-10.0] * 3, [10.0] * 3), region=([0.0], [10.0]),
/// ...                       seed=7, error_weight=100.0)
/// >>> seeds = np.array([[1.0, 0.0, 0.0], [2.0, 1.0, 0.0]])
/// >>> learner.seed(seeds, seeds.sum(axis=1), (seeds ** 2).sum(axis=1))
/// >>> for _ in range(60):
/// ...     batch = learner.ask()
/// ...     a = batch.actions
/// ...     learner.tell(batch.ids, a.sum(axis=1), (a ** 2).sum(axis=1))
/// >>> learner.iterations
/// 62
/// >>> action = learner.lookup([6.0])[0]   # the least effort for 6 is 12 (2 + 2 + 2)
/// >>> bool(abs(action.sum() - 6.0) < 0.5 and (action ** 2).sum() < 20.0)
/// True
#[pyclass(module = "gfi")]
pub struct Learner {
    inner: Box<dyn Shaped>,
    method: String,
}

/// Runs `f` on the learner without the GIL; if it fails and `undo` holds a copy taken before,
/// the learner is put back to that copy.
fn transact<T: Send>(
    py: Python<'_>,
    inner: &mut Box<dyn Shaped>,
    undo: Option<Box<dyn Shaped>>,
    f: impl FnOnce(&mut dyn Shaped) -> Result<T, GfiError> + Send,
) -> PyResult<T> {
    let result = py.detach(|| f(inner.as_mut()));
    if result.is_err()
        && let Some(copy) = undo
    {
        *inner = copy;
    }
    result.py_err()
}

/// An outcome a Python plant gave (or the failure it raised).
enum Answer {
    Success(Vec<f64>, f64),
    Failure(String),
}

/// What `learn_callable` did, in order, to replay it.
enum Op {
    /// Proposals asked for (their number is what was asked).
    Ask(Vec<Asked>),
    /// An outcome told.
    Tell(u64, Answer),
}

impl Answer {
    fn told(&self) -> Told<'_> {
        match self {
            Answer::Success(r, e) => Told::Success { result: r, effort: *e },
            Answer::Failure(reason) => Told::Failure(reason),
        }
    }
}

/// `OutcomeError` for the first NaN or infinite result or effort, or negative effort, naming
/// its row (and component) and value.
fn check_outcomes(results: &[f64], efforts: &[f64], n: usize) -> PyResult<()> {
    if let Some(i) = results.iter().position(|v| !v.is_finite()) {
        return Err(raise(
            Kind::Outcome,
            format!("results[{}, {}] = {}: results must be finite", i / n, i % n, results[i]),
        ));
    }
    if let Some(i) = efforts.iter().position(|v| !v.is_finite()) {
        return Err(raise(
            Kind::Outcome,
            format!("efforts[{i}] = {}: efforts must be finite", efforts[i]),
        ));
    }
    if let Some(i) = efforts.iter().position(|v| *v < 0.0) {
        return Err(raise(
            Kind::Outcome,
            format!("efforts[{i}] = {}: efforts must be >= 0", efforts[i]),
        ));
    }
    Ok(())
}

impl Learner {
    fn n(&self) -> usize {
        self.inner.task_dim()
    }

    fn m(&self) -> usize {
        self.inner.action_dim()
    }

    /// `ProposalError` unless every id is pending and none repeats (what `record` would say,
    /// checked for all before any is stored). Ids are issued in increasing order, the next
    /// being executions + pending + 1 (`docs/gfi-core.md`, *Batches*): an id not pending below
    /// that was told before, one at or above it was never asked for.
    fn check_pending(&self, ids: &[u64]) -> PyResult<()> {
        let pending: Vec<u64> = self.inner.pending().iter().map(|p| p.id).collect();
        let next = self.inner.iteration().saturating_add(pending.len() as u64 + 1);
        for (i, id) in ids.iter().enumerate() {
            if ids[..i].contains(id) {
                return Err(raise(Kind::Proposal, format!("id {id} is given twice")));
            }
            if pending.binary_search(id).is_err() {
                let e = if *id < next {
                    GfiError::AlreadyRecorded { id: *id }
                } else {
                    GfiError::UnknownProposal { id: *id, pending: pending.first().copied() }
                };
                return Err(to_py(e));
            }
        }
        Ok(())
    }

    /// A copy to fall back to when `k` changes are made in a row (one change fails whole).
    fn undo_copy(&self, k: usize) -> Option<Box<dyn Shaped>> {
        (k > 1).then(|| self.inner.clone_box())
    }

    /// `ConfigError` for a batch size above what the core holds pending.
    fn check_batch(k: u64, what: &str, pending: usize) -> PyResult<usize> {
        match usize::try_from(k) {
            Ok(k) if k <= MAX_PENDING => Ok(k),
            _ => Err(raise(
                Kind::Config,
                format!(
                    "{what} = {k}: at most {MAX_PENDING} proposals can be pending at once \
                     ({pending} are)"
                ),
            )),
        }
    }

    fn wrap(inner: Box<dyn Shaped>, method: String) -> Self {
        Self { inner, method }
    }

    fn decode(py: Python<'_>, bytes: &[u8]) -> PyResult<Self> {
        let header = peek_header(bytes).py_err()?;
        let (n, m) = (header.task_dim, header.action_dim);
        let inner = py
            .detach(|| shape::dispatch(n, m, FromBytes(bytes)))
            .ok_or_else(|| {
                raise(
                    Kind::State,
                    format!(
                        "the state holds a learner of {n}-d results and {m}-d actions; this \
                         package learns 1 to {MAX_TASK_DIM} and 1 to {MAX_ACTION_DIM} (read it \
                         with gfi inspect --state)"
                    ),
                )
            })?
            .py_err()?;
        let method = config::method_of(inner.metadata(), inner.config());
        Ok(Self::wrap(inner, method))
    }

    /// Calls the Python plant on one action, in this thread.
    fn call_plant(plant: &Bound<'_, PyAny>, asked: &Asked, n: usize) -> PyResult<Answer> {
        let py = plant.py();
        // A copy of its own: the plant may change it, the learner keeps what it proposed.
        let action = PyArray1::from_slice(py, &asked.action);
        Self::answer_of(py, plant.call1((action,)), asked, n)
    }

    /// What the plant's call gave (its return value or the exception it raised) as an answer:
    /// a `PlantFailure` is a failed trial, any other exception goes up, and a return value that
    /// is not `(result, effort)` with a finite result of `n` values and a finite effort >= 0 is
    /// an `OutcomeError` naming the proposal.
    fn answer_of(
        py: Python<'_>,
        called: PyResult<Bound<'_, PyAny>>,
        asked: &Asked,
        n: usize,
    ) -> PyResult<Answer> {
        let returned = match called {
            Ok(r) => r,
            Err(e) if e.is_instance(py, class(py, "PlantFailure")?.as_any()) => {
                let reason = e.value(py).str().map(|s| s.to_string()).unwrap_or_default();
                return Ok(Answer::Failure(reason));
            }
            Err(e) => return Err(e),
        };
        let garbage = |why: &str| {
            raise(
                Kind::Outcome,
                format!(
                    "the plant returned {} for proposal {} ({why}): a plant returns (result, \
                     effort), a result of {n} finite numbers and a finite effort >= 0, or \
                     raises gfi.PlantFailure",
                    convert::short_repr(&returned),
                    asked.id
                ),
            )
        };
        let pair = returned.cast::<PyTuple>().ok().filter(|t| t.len() == 2);
        let pair = match pair {
            Some(p) => p.clone(),
            None => match returned.extract::<(Bound<'_, PyAny>, Bound<'_, PyAny>)>() {
                Ok((r, e)) => PyTuple::new(py, [r, e])?,
                Err(_) => return Err(garbage("not a pair")),
            },
        };
        let result = convert::vector(&pair.get_item(0)?, Some(n), "result")
            .map_err(|_| garbage("the result is not a vector of the task's dimension"))?;
        let effort = convert::vector(&pair.get_item(1)?, Some(1), "effort")
            .map_err(|_| garbage("the effort is not a number"))?;
        if result.iter().any(|v| !v.is_finite()) {
            return Err(garbage("a result component is not finite"));
        }
        match effort[0] {
            e if !e.is_finite() => Err(garbage("the effort is not finite")),
            e if e < 0.0 => Err(garbage("the effort is negative")),
            e => Ok(Answer::Success(result, e)),
        }
    }

    /// `learn` on a Python callable, `workers` trials in flight.
    ///
    /// The protocol (the same for any timing, hence the same bits): before each tell, the
    /// pending proposals are topped up to `min(workers, trials left)` (`ask` of the
    /// difference), the oldest that many are running, and the oldest pending one is told once
    /// its plant call returns. So proposals already pending before the call are executed first,
    /// results that come back early wait for their turn, and `workers = 1` is ask(1) / call /
    /// tell, in this thread. With `workers > 1` the plant is called from a
    /// `concurrent.futures.ThreadPoolExecutor` of `workers` threads (the GIL released by Rust
    /// while the learner computes).
    ///
    /// A trial whose plant raises (anything but `PlantFailure`) or returns garbage must leave
    /// no trace, its proposal's random draws included. Copying the learner before every trial
    /// would cost O(table) per trial, so the learner is copied once, here, and on such an
    /// error it is rebuilt from that copy by replaying this call's asks and tells up to its
    /// last tell (the same state and the same answers give the same proposals, to the bit;
    /// checked as it goes). Proposals asked before that tell and not told (in flight with
    /// `workers > 1`, the failing one included) stay pending.
    fn learn_callable(
        &mut self,
        py: Python<'_>,
        plant: &Bound<'_, PyAny>,
        trials: u64,
        workers: usize,
    ) -> PyResult<()> {
        if trials == 0 {
            return Ok(());
        }
        let start = self.inner.clone_box();
        let pool = if workers > 1 {
            let kwargs = PyDict::new(py);
            kwargs.set_item("max_workers", workers)?;
            kwargs.set_item("thread_name_prefix", "gfi-plant")?;
            let futures = py.import("concurrent.futures")?;
            let executor = futures.getattr("ThreadPoolExecutor")?.call((), Some(&kwargs))?;
            Some((executor, futures.getattr("wait")?))
        } else {
            None
        };
        let mut ops: Vec<Op> = Vec::new();
        let run = self.run_trials(py, plant, trials, workers, pool.as_ref(), &mut ops);
        if let Some((executor, _)) = &pool {
            // Calls not started are cancelled, running ones finish: no thread outlives learn.
            let kwargs = PyDict::new(py);
            kwargs.set_item("wait", true)?;
            kwargs.set_item("cancel_futures", true)?;
            let shut = executor.call_method("shutdown", (), Some(&kwargs));
            if run.is_ok() {
                shut?;
            }
        }
        if let Err(e) = run {
            self.inner = start;
            let last_tell = ops.iter().rposition(|op| matches!(op, Op::Tell(..)));
            ops.truncate(last_tell.map_or(0, |i| i + 1));
            return Err(self.replay(py, &ops).err().unwrap_or(e));
        }
        Ok(())
    }

    /// The trials of `learn_callable`, each ask and tell logged in `ops`.
    fn run_trials(
        &mut self,
        py: Python<'_>,
        plant: &Bound<'_, PyAny>,
        trials: u64,
        workers: usize,
        pool: Option<&(Bound<'_, PyAny>, Bound<'_, PyAny>)>,
        ops: &mut Vec<Op>,
    ) -> PyResult<()> {
        let n = self.n();
        let mut running: std::collections::HashMap<u64, Bound<'_, PyAny>> = Default::default();
        for told in 0..trials {
            // Between trials the learner is whole: an interrupt leaves it as it is.
            py.check_signals()?;
            let want = usize::try_from(trials - told).map_or(workers, |left| left.min(workers));
            let have = self.inner.pending_count();
            if have < want {
                let inner = &mut self.inner;
                let asked = py.detach(|| inner.ask(want - have)).py_err()?;
                ops.push(Op::Ask(asked));
            }
            let pending = self.inner.pending();
            let Some(oldest) = pending.first().cloned() else {
                return Err(pyo3::exceptions::PyRuntimeError::new_err(
                    "internal error: learn() found no pending proposal after asking; please \
                     report it",
                ));
            };
            let answer = match pool {
                None => Self::call_plant(plant, &oldest, n)?,
                Some((executor, wait)) => {
                    for a in pending.iter().take(want) {
                        if let std::collections::hash_map::Entry::Vacant(slot) = running.entry(a.id)
                        {
                            let action = PyArray1::from_slice(py, &a.action);
                            slot.insert(executor.call_method1("submit", (plant, action))?);
                        }
                    }
                    let Some(future) = running.remove(&oldest.id) else {
                        return Err(pyo3::exceptions::PyRuntimeError::new_err(
                            "internal error: learn() lost a running trial; please report it",
                        ));
                    };
                    // Waits in slices, so that Ctrl-C is seen while the plant runs.
                    while !future.call_method0("done")?.is_truthy()? {
                        let kwargs = PyDict::new(py);
                        kwargs.set_item("timeout", 0.05)?;
                        wait.call((vec![future.clone()],), Some(&kwargs))?;
                        py.check_signals()?;
                    }
                    Self::answer_of(py, future.call_method0("result"), &oldest, n)?
                }
            };
            let inner = &mut self.inner;
            py.detach(|| inner.record(oldest.id, answer.told())).py_err()?;
            ops.push(Op::Tell(oldest.id, answer));
        }
        Ok(())
    }

    /// Does `ops` again, in order, each ask checked to propose what it proposed before (see
    /// `learn_callable`).
    fn replay(&mut self, py: Python<'_>, ops: &[Op]) -> PyResult<()> {
        let inner = &mut self.inner;
        let diverged = py.detach(|| {
            for op in ops {
                match op {
                    Op::Ask(was) => {
                        let again = inner.ask(was.len())?;
                        if again != *was {
                            return Ok(Some(was.first().map_or(0, |a| a.id)));
                        }
                    }
                    Op::Tell(id, answer) => {
                        inner.record(*id, answer.told())?;
                    }
                }
            }
            Ok(None)
        });
        match diverged.py_err()? {
            None => Ok(()),
            Some(id) => Err(pyo3::exceptions::PyRuntimeError::new_err(format!(
                "internal error: replaying the trials of learn() proposed another trial {id}; \
                 please report it"
            ))),
        }
    }

    /// `learn` on a native plant: the core's own loop (with the plant's effort model), in
    /// slices of about 50 ms without the GIL, Ctrl-C checked between them. `workers` = 1 is
    /// `step`; more run the protocol of `learn_callable` (pending topped up to `min(workers,
    /// trials left)` with `propose_batch(plant, ..)`, the oldest executed and recorded), in
    /// this thread: a throw takes microseconds, so there is nothing to run in parallel, and
    /// the table is the one `workers` equally fast plants would fill.
    fn learn_native<const N: usize, const M: usize, P: Plant<N, M> + Send>(
        py: Python<'_>,
        learner: &mut CoreLearner<N, M>,
        plant: &mut P,
        trials: u64,
        workers: usize,
    ) -> PyResult<()> {
        let trial = |learner: &mut CoreLearner<N, M>, plant: &mut P, left: u64| {
            if workers == 1 {
                return learner.step(plant).map(drop);
            }
            let want = usize::try_from(left).map_or(workers, |left| left.min(workers));
            let have = learner.pending_count();
            if have < want {
                learner.propose_batch(&*plant, want - have)?;
            }
            let Some(p) = learner.pending() else {
                return Err(GfiError::InvalidConfig {
                    name: "batch size",
                    value: want as f64,
                    reason: "internal error: no proposal pending after asking",
                });
            };
            let outcome = plant.execute(&p.action);
            learner.record(p.id, outcome).map(drop)
        };
        let mut done = 0;
        while done < trials {
            py.check_signals()?;
            let (steps, result) = py.detach(|| {
                let start = Instant::now();
                let mut steps = 0;
                while done + steps < trials {
                    if let Err(e) = trial(learner, plant, trials - done - steps) {
                        return (steps, Err(e));
                    }
                    steps += 1;
                    if start.elapsed() > Duration::from_millis(50) {
                        break;
                    }
                }
                (steps, Ok(()))
            });
            done += steps;
            result.py_err()?;
        }
        Ok(())
    }
}

#[pymethods]
impl Learner {
    #[new]
    #[pyo3(signature = (bounds, region, method = "gfi", seed = 0, error_weight = 1.0, **config))]
    fn new(
        py: Python<'_>,
        bounds: &Bound<'_, PyAny>,
        region: &Bound<'_, PyAny>,
        method: &str,
        seed: i128,
        error_weight: f64,
        config: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let seed = convert::at_least(seed, "seed", 0)?;
        let (lower, upper) = convert::pair(bounds, "bounds")?;
        let bounds = gfi_core::ActionBounds::new(lower, upper).py_err()?;
        let m = bounds.dim();
        if m > MAX_ACTION_DIM {
            return Err(raise(
                Kind::Config,
                format!("bounds: {m} action components; this package learns 1 to {MAX_ACTION_DIM}"),
            ));
        }
        let (lower, upper) = convert::pair(region, "region")?;
        let n = lower.len();
        if !(1..=MAX_TASK_DIM).contains(&n) {
            return Err(raise(
                Kind::Config,
                format!("region: {n} result components; this package learns 1 to {MAX_TASK_DIM}"),
            ));
        }
        let region = Region::new(lower, upper);
        region.validate(n).py_err()?;
        let mut cfg = config::base_config(method, region, &bounds, seed)
            .map_err(|e| raise(Kind::Config, e))?;
        cfg.penalty.error_weight = error_weight;
        if let Some(kw) = config.filter(|d| !d.is_empty()) {
            let text: String =
                py.import("gfi._support")?.getattr("config_json")?.call1((kw,))?.extract()?;
            let value: serde_json::Value = serde_json::from_str(&text)
                .map_err(|e| raise(Kind::Config, format!("configuration keywords: {e}")))?;
            cfg = config::with_overrides(cfg, method, value).map_err(|e| raise(Kind::Config, e))?;
        }
        let mut inner = shape::dispatch(n, m, New { config: cfg, bounds })
            .ok_or_else(|| raise(Kind::Config, format!("no learner of shape ({n}, {m})")))?
            .py_err()?;
        inner.set_metadata(Some(config::metadata(method))).py_err()?;
        Ok(Self::wrap(inner, method.to_owned()))
    }

    /// Proposes ``k`` new trials: a :class:`Batch` of ids and actions to execute, whose
    /// outcomes go back through :meth:`tell` or :meth:`tell_failure`, in any order. Every call
    /// adds ``k`` proposals to those already pending (see :attr:`pending`), made with the
    /// pending ones treated as in flight, so that they differ: different goals, built around
    /// different entries (``batch.sources``), not ``k`` perturbations of one entry. A
    /// proposal stays pending (and is saved with the state) until it is told. For ``k``
    /// workers: ``ask(k)`` once, then ``ask(1)`` after each outcome told. ``k`` < 1 and more
    /// than ``MAX_PENDING`` (4096) pending in all raise :class:`ConfigError`.
    ///
    /// >>> import gfi
    /// >>> thrower = gfi.plants.RigidThrower()
    /// >>> learner = gfi.Learner(bounds=thrower.bounds, region=([0.0], [2500.0]), seed=1)
    /// >>> teacher = thrower.teacher_actions()
    /// >>> learner.seed(teacher, *thrower.evaluate(teacher))
    /// >>> batch = learner.ask(4)                  # four trials for four workers
    /// >>> batch.ids.tolist()
    /// [4, 5, 6, 7]
    /// >>> len(set(batch.goals[:, 0].tolist()))    # four different goals
    /// 4
    /// >>> for i in (2, 0, 3, 1):                  # answered in any order
    /// ...     learner.tell(batch.ids[i], *thrower(batch.actions[i]))
    /// >>> learner.iterations, learner.pending
    /// (7, None)
    #[pyo3(signature = (k = 1))]
    fn ask(&mut self, py: Python<'_>, k: i128) -> PyResult<Batch> {
        let k = convert::at_least(k, "k", 1)?;
        let (n, m) = (self.n(), self.m());
        let inner = &mut self.inner;
        let asked = py.detach(|| inner.ask(usize::try_from(k).unwrap_or(usize::MAX))).py_err()?;
        Batch::new(py, &asked, n, m)
    }

    /// Tells the outcomes of pending proposals: ``results`` (k × N; a vector when N = 1 or
    /// k = 1) and ``efforts`` (k), row i for ``ids[i]``, in any order. Everything is checked
    /// before anything is stored: an unknown id or one told before raises
    /// :class:`ProposalError`, a NaN, infinite or negative value :class:`OutcomeError`, a
    /// wrong shape :class:`ConfigError`, and the learner is left as it was.
    fn tell(
        &mut self,
        py: Python<'_>,
        ids: &Bound<'_, PyAny>,
        results: &Bound<'_, PyAny>,
        efforts: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let ids = convert::ids(ids)?;
        let k = ids.len();
        let n = self.n();
        let (results, _) = convert::rows(results, Some(k), n, "results")?;
        let efforts = convert::vector(efforts, Some(k), "efforts")?;
        check_outcomes(&results, &efforts, n)?;
        self.check_pending(&ids)?;
        // Every check `record` makes is made above for all ids, so no record below fails.
        transact(py, &mut self.inner, None, |l| {
            for (i, id) in ids.iter().enumerate() {
                let told =
                    Told::Success { result: &results[i * n..(i + 1) * n], effort: efforts[i] };
                l.record(*id, told)?;
            }
            Ok(())
        })
    }

    /// Tells that the trials of ``ids`` failed (no result: the ball never landed, a limit was
    /// hit); they are stored as failed entries. ``reasons``: one text for all, one per id, or
    /// none. Checked as :meth:`tell` checks.
    #[pyo3(signature = (ids, reasons = None))]
    fn tell_failure(
        &mut self,
        py: Python<'_>,
        ids: &Bound<'_, PyAny>,
        reasons: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let ids = convert::ids(ids)?;
        let reasons = convert::reasons(reasons, ids.len())?;
        self.check_pending(&ids)?;
        transact(py, &mut self.inner, None, |l| {
            for (id, reason) in ids.iter().zip(&reasons) {
                l.record(*id, Told::Failure(reason))?;
            }
            Ok(())
        })
    }

    /// Stores trials the caller executed outside the learner's proposals (teacher actions,
    /// or random ones): ``actions`` (k × M), ``results`` (k × N) and ``efforts`` (k). They
    /// count as executions. Refused whole (the learner unchanged) for an action outside the
    /// bounds, a bad outcome, a wrong shape or while a proposal is pending.
    fn seed(
        &mut self,
        py: Python<'_>,
        actions: &Bound<'_, PyAny>,
        results: &Bound<'_, PyAny>,
        efforts: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let efforts = convert::vector(efforts, None, "efforts")?;
        let k = efforts.len();
        if k == 0 {
            return Err(raise(Kind::Config, "efforts: empty (seed at least one trial)"));
        }
        let (n, m) = (self.n(), self.m());
        let (actions, _) = convert::rows(actions, Some(k), m, "actions")?;
        let (results, _) = convert::rows(results, Some(k), n, "results")?;
        check_outcomes(&results, &efforts, n)?;
        let bounds = self.inner.bounds();
        for (i, &v) in actions.iter().enumerate() {
            let (row, c) = (i / m, i % m);
            let (lower, upper) = (bounds.lower()[c], bounds.upper()[c]);
            let e = if !v.is_finite() {
                GfiError::NonFinite { what: "action", index: c, value: v }
            } else if v < lower || v > upper {
                GfiError::ActionOutOfBounds { index: c, value: v, lower, upper }
            } else {
                continue;
            };
            return Err(raise(Kind::Config, format!("actions[{row}]: {e}")));
        }
        if let Some(p) = self.inner.pending().first() {
            return Err(to_py(GfiError::ProposalPending { id: p.id }));
        }
        let undo = self.undo_copy(k);
        transact(py, &mut self.inner, undo, |l| {
            for i in 0..k {
                let told =
                    Told::Success { result: &results[i * n..(i + 1) * n], effort: efforts[i] };
                l.record_seed(&actions[i * m..(i + 1) * m], told)?;
            }
            Ok(())
        })
    }

    /// Runs ``trials`` more trials on ``plant``: ask, execute, tell. ``plant(action) ->
    /// (result, effort)`` is a Python callable (it may raise :class:`PlantFailure` for a
    /// failed trial, which is stored as one), or a plant of :mod:`gfi.plants`, which runs in
    /// Rust without the GIL and lends the learner its effort model (as ``gfi run`` does, to
    /// the bit). Proposals already pending are executed first (oldest first), then new ones.
    ///
    /// ``workers`` = k > 1 keeps k trials in flight, calling a Python plant from a
    /// ``concurrent.futures.ThreadPoolExecutor`` of k threads (the plant must be safe to call
    /// from several threads at once; the GIL is released while the learner computes, so a
    /// plant that waits — a simulator in another process, a robot, ``time.sleep`` — runs k at
    /// a time). The outcomes are told in id order, whatever order they come back in: before
    /// each tell the pending proposals are topped up to ``min(k, trials left)`` and the oldest
    /// is told once its call returns, so the same seed gives the same bits for any timing
    /// (those of ``ask(k)``, then tell the oldest and ``ask(1)``, by hand). A native plant
    /// runs the same protocol in Rust, one throw after another (a throw takes microseconds).
    ///
    /// If the plant raises anything else or returns garbage, the exception goes up and the
    /// learner is as it was after the last trial told: with ``workers`` = 1 the failed trial
    /// leaves no trace; with more, the trials then in flight (the failed one among them) stay
    /// pending, to be told or executed by the next ``learn``.
    #[pyo3(signature = (plant, trials, workers = 1))]
    fn learn(
        &mut self,
        py: Python<'_>,
        plant: &Bound<'_, PyAny>,
        trials: i128,
        workers: i128,
    ) -> PyResult<()> {
        let trials = convert::at_least(trials, "trials", 0)?;
        let workers = convert::at_least(workers, "workers", 1)?;
        let workers = Self::check_batch(workers, "workers", self.inner.pending_count())?;
        if let Ok(native) = plant.cast::<RigidThrower>() {
            let (n, m) = (self.n(), self.m());
            let mismatch = || {
                raise(
                    Kind::Config,
                    format!(
                        "{} has {}-d results and {}-d actions; this learner's are {n}-d and {m}-d",
                        native.get().text(),
                        native.get().dims().0,
                        native.get().dims().1
                    ),
                )
            };
            return match native.get().plant.clone() {
                Rigid::One(mut t) => {
                    let l = self.inner.as_any_mut().downcast_mut::<CoreLearner<1, 12>>();
                    Self::learn_native(py, l.ok_or_else(mismatch)?, &mut t, trials, workers)
                }
                Rigid::Two(mut t) => {
                    let l = self.inner.as_any_mut().downcast_mut::<CoreLearner<2, 18>>();
                    Self::learn_native(py, l.ok_or_else(mismatch)?, &mut t, trials, workers)
                }
            };
        }
        if !plant.is_callable() {
            return Err(raise(
                Kind::Config,
                format!("plant: {} is not callable", convert::short_repr(plant)),
            ));
        }
        self.learn_callable(py, plant, trials, workers)
    }

    /// The operation-mode answer for each goal of ``goals`` (g × N; a vector when N = 1 or
    /// g = 1): a g × M array of actions. ``rule="best"`` takes the lowest-penalty entry's
    /// action (the paper's lookup); ``"bracketing"`` blends it convexly with entries on the
    /// other side of the goal, from the ``pool`` lowest-penalty entries (1-d and 2-d tasks;
    /// else the best entry's action).
    #[pyo3(signature = (goals, rule = "best", pool = 32))]
    fn lookup<'py>(
        &self,
        py: Python<'py>,
        goals: &Bound<'py, PyAny>,
        rule: &str,
        pool: i128,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (n, m) = (self.n(), self.m());
        let (goals, g) = convert::rows(goals, None, n, "goals")?;
        let rule = match rule {
            "best" => Rule::Best,
            "bracketing" => Rule::Bracketing { pool: convert::at_least(pool, "pool", 1)? as usize },
            other => {
                return Err(raise(
                    Kind::Config,
                    format!("rule = {other:?}: expected \"best\" or \"bracketing\""),
                ));
            }
        };
        let inner = &self.inner;
        let penalty = inner.config().penalty;
        let out = py
            .detach(|| {
                let mut out = Vec::new();
                inner.lookup(&goals, rule, &penalty, &mut out).map(|()| out)
            })
            .py_err()?;
        PyArray1::from_vec(py, out).reshape([g, m])
    }

    /// The paper's performance measure over ``goals`` (g × N): the mean penalty of each goal's
    /// lowest-penalty entry, with its error and effort parts, as a dict ``{"penalty",
    /// "error", "effort"}``, under the learner's penalty. Without goals, over the grid ``gfi
    /// evaluate`` uses (101 goals in 1-d, 26 × 13 in 2-d, about 20 000 in 3-d), so that with
    /// the default penalty (``error_weight=1``) the numbers are the tool's.
    #[pyo3(signature = (goals = None))]
    fn performance<'py>(
        &self,
        py: Python<'py>,
        goals: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let n = self.n();
        let goals = match goals.filter(|g| !g.is_none()) {
            Some(g) => convert::rows(g, None, n, "goals")?.0,
            None => query::grid_of(&self.inner.config().region, &config::grid_counts(n))
                .py_err()?
                .concat(),
        };
        let inner = &self.inner;
        let penalty = inner.config().penalty;
        let p = py.detach(|| inner.performance(&goals, &penalty)).py_err()?;
        let d = PyDict::new(py);
        d.set_item("penalty", p.penalty)?;
        d.set_item("error", p.error)?;
        d.set_item("effort", p.effort)?;
        Ok(d)
    }

    /// The table as a dict of numpy arrays, one row per execution in order: ``actions`` (n ×
    /// M), ``results`` (n × N, NaN for a failed trial), ``efforts`` (n, inf for a failed
    /// trial), ``origins`` (n names: ``"seed"``, ``"local-modification"``, ...),
    /// ``iterations`` (n: the execution that stored each, from 1), ``in_range`` (n: the result
    /// lies in the region) and ``goodness`` (n).
    fn table<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let (n, m) = (self.n(), self.m());
        let inner = &self.inner;
        let c = py.detach(|| inner.columns());
        let rows = c.efforts.len();
        let d = PyDict::new(py);
        d.set_item("actions", PyArray1::from_vec(py, c.actions).reshape([rows, m])?)?;
        d.set_item("results", PyArray1::from_vec(py, c.results).reshape([rows, n])?)?;
        d.set_item("efforts", PyArray1::from_vec(py, c.efforts))?;
        let names: Vec<String> = c.origins.iter().map(|o| origin_name(*o)).collect();
        let kwargs = PyDict::new(py);
        kwargs.set_item("dtype", "str")?;
        d.set_item(
            "origins",
            py.import("numpy")?.getattr("array")?.call((names,), Some(&kwargs))?,
        )?;
        let iterations: Vec<i64> = (1..=rows as i64).collect();
        d.set_item("iterations", PyArray1::from_vec(py, iterations))?;
        d.set_item("in_range", PyArray1::from_vec(py, c.in_range))?;
        d.set_item("goodness", PyArray1::from_vec(py, c.goodness))?;
        Ok(d)
    }

    /// The whole state as bytes: the format of the ``gfi`` tool's state files (magic, version,
    /// checksum), every pending proposal and the metadata included.
    fn to_bytes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let inner = &self.inner;
        let bytes = py.detach(|| inner.to_bytes()).py_err()?;
        Ok(PyBytes::new(py, &bytes))
    }

    /// A learner from :meth:`to_bytes` output or a ``gfi`` state file's bytes, of any shape
    /// the package learns. Truncated, corrupted or senseless bytes raise :class:`StateError`.
    #[staticmethod]
    fn from_bytes(py: Python<'_>, data: &Bound<'_, PyAny>) -> PyResult<Self> {
        if let Ok(b) = data.cast::<PyBytes>() {
            return Self::decode(py, b.as_bytes());
        }
        if let Ok(b) = data.cast::<PyByteArray>() {
            return Self::decode(py, &b.to_vec());
        }
        Err(raise(
            Kind::Config,
            format!("from_bytes: expected bytes, got {}", convert::short_repr(data)),
        ))
    }

    /// Saves the state to ``path`` atomically (a temporary sibling, synced, renamed over the
    /// target): a file ``gfi evaluate``, ``gfi inspect`` and ``gfi plant`` read.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let inner = &self.inner;
        let bytes = py.detach(|| inner.to_bytes()).py_err()?;
        py.detach(|| write_atomic(&path, &bytes)).map_err(PyErr::from)
    }

    /// Loads a state file written by :meth:`save` or by the ``gfi`` tool (``gfi run``, ``gfi
    /// plant``).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let bytes = py.detach(|| std::fs::read(&path)).map_err(|e| {
            PyErr::from(std::io::Error::new(e.kind(), format!("{}: {e}", path.display())))
        })?;
        Self::decode(py, &bytes)
    }

    /// The result (task) dimension N.
    #[getter]
    fn task_dim(&self) -> usize {
        self.n()
    }

    /// The action dimension M.
    #[getter]
    fn action_dim(&self) -> usize {
        self.m()
    }

    /// The learner's name (``"gfi"``, ``"gfi-paper"``, ...; for a state written by the ``gfi``
    /// tool, the name it stored).
    #[getter]
    fn method(&self) -> String {
        self.method.clone()
    }

    /// Executions so far (seeds and failed trials included).
    #[getter]
    fn iterations(&self) -> u64 {
        self.inner.iteration()
    }

    /// The pending proposals (asked, not yet told), oldest first, as a :class:`Batch`, or
    /// ``None``: after a load, the trials to execute (or re-execute) and tell.
    #[getter]
    fn pending(&self, py: Python<'_>) -> PyResult<Option<Batch>> {
        let pending = self.inner.pending();
        if pending.is_empty() {
            return Ok(None);
        }
        Batch::new(py, &pending, self.n(), self.m()).map(Some)
    }

    /// ``(lower, upper)``: the action bounds.
    #[getter]
    fn bounds<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let b = self.inner.bounds();
        (PyArray1::from_slice(py, b.lower()), PyArray1::from_slice(py, b.upper()))
    }

    /// ``(goal_lower, goal_upper)``: the desired region of results.
    #[getter]
    fn region<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let r = &self.inner.config().region;
        (PyArray1::from_slice(py, &r.lower), PyArray1::from_slice(py, &r.upper))
    }

    /// The whole configuration as a dict (what ``gfi inspect`` prints as ``config``): every
    /// keyword :class:`Learner` accepts, with its value.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = serde_json::to_string(self.inner.config())
            .map_err(|e| raise(Kind::Config, e.to_string()))?;
        py.import("json")?.getattr("loads")?.call1((text,))
    }

    /// The metadata text stored with the state (JSON: the command that started it, the
    /// learner's name, and ``gfi``'s task or plant hello), if any.
    #[getter]
    fn metadata(&self) -> Option<String> {
        self.inner.metadata().map(str::to_owned)
    }

    fn __reduce__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyBytes>,))> {
        let from_bytes = py.get_type::<Learner>().getattr("from_bytes")?;
        Ok((from_bytes, (self.to_bytes(py)?,)))
    }

    fn __repr__(&self) -> String {
        format!(
            "Learner(method={:?}, task_dim={}, action_dim={}, iterations={}, successes={})",
            self.method,
            self.n(),
            self.m(),
            self.inner.iteration(),
            self.inner.successes()
        )
    }
}

/// Writes `bytes` to `path` atomically: a temporary sibling, synced, renamed over `path`, the
/// directory synced (as the `gfi` tool writes its states). On failure `path` is untouched.
fn write_atomic(path: &std::path::Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
    let context =
        |e: std::io::Error| std::io::Error::new(e.kind(), format!("{}: {e}", path.display()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)?;
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::File::open(dir)?.sync_all()?;
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(context)
}

/// The module `gfi._gfi`.
#[pymodule]
fn _gfi(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Learner>()?;
    m.add_class::<Batch>()?;
    m.add_class::<RigidThrower>()?;
    m.add("MAX_TASK_DIM", MAX_TASK_DIM)?;
    m.add("MAX_ACTION_DIM", MAX_ACTION_DIM)?;
    m.add("MAX_PENDING", MAX_PENDING)?;
    m.add("METHODS", config::METHODS.to_vec())?;
    m.add("FORMAT_VERSION", gfi_core::FORMAT_VERSION)?;
    Ok(())
}
