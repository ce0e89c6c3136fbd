//! The flexible thrower as a gfi-core plant: 12 joint-velocity setpoints (joints 3 and 5 × six
//! 200 ms steps) → the landing distance in mm, and the paper's effort.

use gfi_core::{ActionBounds, Outcome, Plant, PlantFailure};

use crate::error::FlexError;
use crate::throw::{ACTION_DIM, FlexThrower, STEPS};

/// ±the velocity limit of each joint on its six setpoints.
pub(crate) fn bounds_of(limits: [f64; 2]) -> Result<ActionBounds, FlexError> {
    let upper: Vec<f64> =
        (0..ACTION_DIM).map(|i| if i < STEPS { limits[0] } else { limits[1] }).collect();
    let lower = upper.iter().map(|v| -v).collect();
    ActionBounds::new(lower, upper).map_err(|_| FlexError::InvalidParameter {
        name: "velocity limits",
        value: limits[0].min(limits[1]),
        reason: "must give valid action bounds",
    })
}

impl<const N: usize> Plant<1, ACTION_DIM> for FlexThrower<N> {
    fn bounds(&self) -> ActionBounds {
        self.action_bounds().clone()
    }

    /// One throw: the landing distance (mm) and the effort. A throw that fails — never
    /// releases, does not land within the horizon, breaks a limit under the reject policy, or
    /// fails to integrate — is a failure carrying the reason; a result is never NaN.
    fn execute(&mut self, action: &[f64; ACTION_DIM]) -> Result<Outcome<1>, PlantFailure> {
        match self.throw(action) {
            Ok(r) if r.landing_mm.is_finite() && r.effort.is_finite() => {
                Ok(Outcome { result: [r.landing_mm], effort: r.effort })
            }
            Ok(r) => Err(PlantFailure {
                reason: format!(
                    "non-finite result: landing {} mm, effort {}",
                    r.landing_mm, r.effort
                ),
            }),
            Err(e) => Err(PlantFailure { reason: e.to_string() }),
        }
    }

    /// The effort of the schedule the throw would execute (after the limit policy); `None` when
    /// the command is not executable (non-finite, or outside the limits under the reject
    /// policy).
    fn predicted_effort(&self, action: &[f64; ACTION_DIM]) -> Option<f64> {
        self.effort(action).ok()
    }

    /// The gradient of the effort in closed form, 2/T²·(Δv_k − Δv_{k+1}) per setpoint, when the
    /// command is executed as given; `None` when it is not executable or the clip policy would
    /// change it (the effort of a clipped command is not this quadratic).
    fn effort_gradient(&self, action: &[f64; ACTION_DIM]) -> Option<[f64; ACTION_DIM]> {
        let (schedule, clipped) = self.schedule(action).ok()?;
        if clipped > 0 {
            return None;
        }
        let t = schedule.step_time();
        let c = 2.0 / (t * t);
        let sp = |j: usize, k: isize| {
            if k < 0 || k >= STEPS as isize { 0.0 } else { action[j * STEPS + k as usize] }
        };
        Some(std::array::from_fn(|i| {
            let (j, k) = (i / STEPS, (i % STEPS) as isize);
            let here = sp(j, k) - sp(j, k - 1);
            let next = sp(j, k + 1) - sp(j, k);
            c * (here - next)
        }))
    }
}
