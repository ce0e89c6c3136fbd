//! `gfi.plants`: the paper's rigid throwers (crate `thrower-rigid`) as Python plants.

use gfi_core::Plant;
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use thrower_rigid::{RigidConfig, STEPS, ThrowError, Thrower1d, Thrower2d};

use crate::convert;
use crate::error::{Kind, class, raise};

/// Results (k × N) and efforts (k) of k throws.
type Outcomes<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);

/// The thrower of either dimension.
#[derive(Debug, Clone)]
pub(crate) enum Rigid {
    /// 1-d: shoulder and elbow, 12-d actions, the landing distance.
    One(Thrower1d),
    /// 2-d: waist, shoulder and elbow, 18-d actions, the landing point.
    Two(Thrower2d),
}

impl Rigid {
    fn task_dim(&self) -> usize {
        match self {
            Rigid::One(_) => 1,
            Rigid::Two(_) => 2,
        }
    }

    fn action_dim(&self) -> usize {
        match self {
            Rigid::One(_) => 12,
            Rigid::Two(_) => 18,
        }
    }

    fn bounds(&self) -> gfi_core::ActionBounds {
        match self {
            Rigid::One(t) => t.bounds(),
            Rigid::Two(t) => t.bounds(),
        }
    }

    /// Landing point (mm) and effort of `action` (of the thrower's length, checked).
    fn throw(&self, action: &[f64]) -> Result<(Vec<f64>, f64), ThrowError> {
        match self {
            Rigid::One(t) => {
                let a: [f64; 12] = action.try_into().map_err(|_| bad_length(12, action.len()))?;
                let th = t.throw(&a)?;
                Ok((vec![th.landing_mm[0]], th.effort))
            }
            Rigid::Two(t) => {
                let a: [f64; 18] = action.try_into().map_err(|_| bad_length(18, action.len()))?;
                let th = t.throw(&a)?;
                Ok((th.landing_mm.to_vec(), th.effort))
            }
        }
    }

    fn predicted_effort(&self, action: &[f64]) -> Option<f64> {
        match self {
            Rigid::One(t) => t.predicted_effort(&action.try_into().ok()?),
            Rigid::Two(t) => t.predicted_effort(&action.try_into().ok()?),
        }
    }
}

fn bad_length(expected: usize, got: usize) -> ThrowError {
    ThrowError::InvalidConfig {
        name: "action length",
        value: got as f64,
        reason: if expected == 12 {
            "the 1-d thrower takes 12 values"
        } else {
            "the 2-d thrower takes 18 values"
        },
    }
}

/// The rigid ball thrower of the GFI paper (§3.1), in closed form: a two-link arm (PUMA
/// shoulder and elbow, on a rotating waist for ``dim=2``) driven by six 200 ms steps of joint
/// velocities, releasing the ball at the end of the motion.
///
/// Actions are joint-major velocities in rad/s within ±``v_max``: 1-d ``[shoulder × 6, elbow ×
/// 6]`` (12 values), 2-d ``[waist × 6, shoulder × 6, elbow × 6]`` (18). The result is the
/// landing distance in mm (1-d) or the landing point (2-d); the effort is the sum of squared
/// joint accelerations over the step transitions, the start from rest and the stop included,
/// in (rad/s²)². Calling it throws once and returns ``(result, effort)``; a throw that never
/// lands or an action beyond ``v_max`` raises :class:`gfi.PlantFailure`.
///
/// Passed to :meth:`gfi.Learner.learn`, it runs in Rust without the GIL and lends the learner
/// its effort model, as ``gfi run`` does.
///
/// >>> import numpy as np, gfi
/// >>> thrower = gfi.plants.RigidThrower()
/// >>> result, effort = thrower(np.zeros(12))   # at rest: the ball drops below the hand
/// >>> round(float(result[0]), 1), effort
/// (-1025.3, 0.0)
/// >>> thrower.bounds[0].shape, thrower.task_dim, thrower.action_dim
/// ((12,), 1, 12)
#[pyclass(module = "gfi.plants", frozen)]
#[derive(Debug, Clone)]
pub struct RigidThrower {
    pub(crate) plant: Rigid,
    v_max: f64,
    step_time: f64,
    gravity: f64,
}

#[pymethods]
impl RigidThrower {
    #[new]
    #[pyo3(signature = (dim = 1, *, v_max = 6.0, step_time = 0.2, gravity = 9.81))]
    fn new(dim: i128, v_max: f64, step_time: f64, gravity: f64) -> PyResult<Self> {
        let config = RigidConfig { v_max, step_time, gravity, ..RigidConfig::default() };
        let invalid = |e: ThrowError| raise(Kind::Config, e.to_string());
        let plant = match dim {
            1 => Rigid::One(Thrower1d::new(config).map_err(invalid)?),
            2 => Rigid::Two(Thrower2d::new(config).map_err(invalid)?),
            d => return Err(raise(Kind::Config, format!("dim = {d}: the thrower is 1-d or 2-d"))),
        };
        Ok(Self { plant, v_max, step_time, gravity })
    }

    /// Throws once: ``(result, effort)``, the landing point (mm; an array of ``task_dim``
    /// values) and the effort. Raises :class:`gfi.PlantFailure` for a throw that never lands
    /// or an action beyond ``v_max``.
    fn __call__<'py>(
        &self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64)> {
        let action = convert::vector(action, Some(self.plant.action_dim()), "action")?;
        let plant = &self.plant;
        let (result, effort) = py.detach(|| plant.throw(&action)).map_err(plant_failure)?;
        Ok((PyArray1::from_vec(py, result), effort))
    }

    /// Throws each row of ``actions`` (k × ``action_dim``): ``(results, efforts)``, k ×
    /// ``task_dim`` and k. Raises :class:`gfi.PlantFailure` if a throw fails.
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<Outcomes<'py>> {
        let m = self.plant.action_dim();
        let (flat, k) = convert::rows(actions, None, m, "actions")?;
        let plant = &self.plant;
        let out = py.detach(|| {
            let mut results = Vec::with_capacity(k * plant.task_dim());
            let mut efforts = Vec::with_capacity(k);
            for a in flat.chunks_exact(m) {
                let (r, e) = plant.throw(a)?;
                results.extend(r);
                efforts.push(e);
            }
            Ok::<_, ThrowError>((results, efforts))
        });
        let (results, efforts) = out.map_err(plant_failure)?;
        let results = PyArray1::from_vec(py, results).reshape([k, plant.task_dim()])?;
        Ok((results, PyArray1::from_vec(py, efforts)))
    }

    /// The effort of ``action`` without throwing (a function of the action alone).
    fn predicted_effort(&self, action: &Bound<'_, PyAny>) -> PyResult<f64> {
        let action = convert::vector(action, Some(self.plant.action_dim()), "action")?;
        self.plant
            .predicted_effort(&action)
            .ok_or_else(|| raise(Kind::Config, "action: wrong length"))
    }

    /// The teacher seeds of ``gfi run`` (3 × ``action_dim``): shoulder ramps v_k = c·k/6 for
    /// c = −1, −1.5 and −2 rad/s (overarm throws landing near 1.0, 1.5 and 2.1 m), the other
    /// joints at rest. For ``dim=2`` these are the plain ramps (landing on y = 0), not the
    /// laterally spread seeds of ``gfi run --task 2d``.
    fn teacher_actions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let m = self.plant.action_dim();
        let shoulder = if m == 18 { STEPS } else { 0 };
        let mut flat = Vec::with_capacity(3 * m);
        for c in [-1.0, -1.5, -2.0] {
            let mut a = vec![0.0; m];
            for k in 0..STEPS {
                a[shoulder + k] = c * (k + 1) as f64 / STEPS as f64;
            }
            flat.extend(a);
        }
        PyArray1::from_vec(py, flat).reshape([3, m])
    }

    /// ``(lower, upper)``: the action bounds, ±``v_max`` on every component.
    #[getter]
    fn bounds<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let b = self.plant.bounds();
        (PyArray1::from_slice(py, b.lower()), PyArray1::from_slice(py, b.upper()))
    }

    /// The result dimension N (1 or 2).
    #[getter]
    fn task_dim(&self) -> usize {
        self.plant.task_dim()
    }

    /// The action dimension M (12 or 18).
    #[getter]
    fn action_dim(&self) -> usize {
        self.plant.action_dim()
    }

    fn __repr__(&self) -> String {
        format!(
            "RigidThrower(dim={}, v_max={}, step_time={}, gravity={})",
            self.plant.task_dim(),
            self.v_max,
            self.step_time,
            self.gravity
        )
    }
}

impl RigidThrower {
    /// (N, M) of the thrower.
    pub(crate) fn dims(&self) -> (usize, usize) {
        (self.plant.task_dim(), self.plant.action_dim())
    }

    /// Its text, as `repr` gives it.
    pub(crate) fn text(&self) -> String {
        self.__repr__()
    }
}

/// A failed throw as `gfi.PlantFailure`.
fn plant_failure(e: ThrowError) -> PyErr {
    Python::attach(|py| match class(py, "PlantFailure") {
        Ok(ty) => PyErr::from_type(ty, e.to_string()),
        Err(err) => err,
    })
}
