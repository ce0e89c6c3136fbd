//! Our learner's defaults are scale-free: a plant whose results are scaled by 2^k and whose
//! efforts are scaled by 2^j (exact in floating point), learned over the region scaled by 2^k
//! with the penalty's error weight scaled by 2^(j−k), makes exactly the same decisions — the
//! same actions, bit for bit, and results and efforts that are exactly the scaled ones. This
//! holds with the plant's analytic effort gradient, with finite differences of its predicted
//! effort, and without any effort model. The paper's configuration, in absolute units, is not
//! scale-free (checked too, so the test would notice if the scaling were vacuous).

use gfi_core::{
    ActionBounds, GfiConfig, GoalChoice, Learner, LearnerConfig, Method, Outcome, Penalty, Plant,
    PlantFailure, Region,
};

/// A nonlinear redundant plant: result_i = Σ_c w_ic a_c + 0.05 (Σ_c w_ic a_c)³, effort = Σ
/// squared differences of consecutive components (like the throwers' accelerations).
#[derive(Clone, Copy)]
struct Bent<const N: usize, const M: usize> {
    /// Which effort model the plant offers: 0 analytic gradient, 1 predicted effort only, 2 none.
    effort_model: u8,
    /// Scale exponents for results and efforts.
    k: i32,
    j: i32,
}

impl<const N: usize, const M: usize> Bent<N, M> {
    fn raw(&self, a: &[f64; M]) -> ([f64; N], f64) {
        let r = std::array::from_fn(|i| {
            let s: f64 = (0..M).map(|c| a[c] * (0.3 + ((i * 5 + c * 3) % 7) as f64 / 7.0)).sum();
            s + 0.05 * s * s * s
        });
        let mut e = a[0] * a[0];
        for c in 1..M {
            e += (a[c] - a[c - 1]) * (a[c] - a[c - 1]);
        }
        (r, e)
    }
}

impl<const N: usize, const M: usize> Plant<N, M> for Bent<N, M> {
    fn bounds(&self) -> ActionBounds {
        ActionBounds::uniform(M, -2.0, 2.0).unwrap()
    }
    fn execute(&mut self, a: &[f64; M]) -> Result<Outcome<N>, PlantFailure> {
        let (r, e) = self.raw(a);
        let (rs, es) = (2f64.powi(self.k), 2f64.powi(self.j));
        Ok(Outcome { result: r.map(|v| v * rs), effort: e * es })
    }
    fn predicted_effort(&self, a: &[f64; M]) -> Option<f64> {
        (self.effort_model < 2).then(|| self.raw(a).1 * 2f64.powi(self.j))
    }
    fn effort_gradient(&self, a: &[f64; M]) -> Option<[f64; M]> {
        if self.effort_model != 0 {
            return None;
        }
        let es = 2f64.powi(self.j);
        Some(std::array::from_fn(|c| {
            let own = if c == 0 { 2.0 * a[0] } else { 2.0 * (a[c] - a[c - 1]) };
            let next = if c + 1 < M { -2.0 * (a[c + 1] - a[c]) } else { 0.0 };
            (own + next) * es
        }))
    }
}

fn learn<const N: usize, const M: usize>(
    gfi: GfiConfig,
    goal: GoalChoice,
    plant: Bent<N, M>,
    iterations: u64,
) -> Learner<N, M> {
    let rs = 2f64.powi(plant.k);
    let upper: Vec<f64> = (0..N).map(|i| [6.0, 3.0, 2.0][i.min(2)] * rs).collect();
    let mut cfg = LearnerConfig::new(Method::Gfi(gfi), Region::new(vec![0.0; N], upper), 17);
    cfg.goal = goal;
    cfg.penalty = Penalty { error_weight: 2f64.powi(plant.j - plant.k), effort_weight: 1.0 };
    let mut p = plant;
    let mut l = Learner::<N, M>::new(cfg, p.bounds()).unwrap();
    let seeds: Vec<[f64; M]> = (1..=3)
        .map(|s| std::array::from_fn(|c| 0.2 * s as f64 * (c + 1) as f64 / M as f64))
        .collect();
    l.seed(&mut p, &seeds).unwrap();
    l.run(&mut p, iterations).unwrap();
    l
}

/// Whether table `b` is table `a` with results scaled by 2^k and efforts by 2^j, bit for bit.
fn scaled_copy<const N: usize, const M: usize>(
    a: &Learner<N, M>,
    b: &Learner<N, M>,
    k: i32,
    j: i32,
) -> bool {
    let (rs, es) = (2f64.powi(k), 2f64.powi(j));
    a.table().len() == b.table().len()
        && a.table().entries().iter().zip(b.table().entries()).all(|(x, y)| {
            x.origin == y.origin
                && x.action.iter().zip(&y.action).all(|(u, v)| u.to_bits() == v.to_bits())
                && match (x.result, y.result) {
                    (Some(rx), Some(ry)) => {
                        rx.iter().zip(&ry).all(|(u, v)| (u * rs).to_bits() == v.to_bits())
                    }
                    (None, None) => true,
                    _ => false,
                }
                && (x.effort * es).to_bits() == y.effort.to_bits()
        })
}

#[test]
fn scaled_results_and_efforts_give_bit_identical_tables() {
    for effort_model in [0u8, 1, 2] {
        for (k, j) in [(3, -2), (-5, 4), (10, 10)] {
            let base = Bent::<1, 6> { effort_model, k: 0, j: 0 };
            let scaled = Bent::<1, 6> { effort_model, k, j };
            // The open frontier's scale is the explored width, which scales with the results
            // (its min_step is in result units, so it is 0 here).
            for goal in [
                GoalChoice::Uniform,
                GoalChoice::Frontier { axis: 0, step_fraction: 0.1 },
                GoalChoice::OpenFrontier {
                    axis: 0,
                    step_fraction: 0.05,
                    min_step: 0.0,
                    frontier_share: 0.5,
                },
            ] {
                let a = learn(GfiConfig::default(), goal.clone(), base, 120);
                let b = learn(GfiConfig::default(), goal, scaled, 120);
                assert!(
                    scaled_copy(&a, &b, k, j),
                    "1-d, effort model {effort_model}, 2^{k} / 2^{j}: the tables differ"
                );
                assert!(
                    a.table().entries().iter().any(|e| e.origin == gfi_core::Origin::LocalLinear)
                );
            }
        }
        let a = learn(
            GfiConfig::default(),
            GoalChoice::Uniform,
            Bent::<2, 8> { effort_model, k: 0, j: 0 },
            100,
        );
        let b = learn(
            GfiConfig::default(),
            GoalChoice::Uniform,
            Bent::<2, 8> { effort_model, k: -3, j: 6 },
            100,
        );
        assert!(scaled_copy(&a, &b, -3, 6), "2-d, effort model {effort_model}: the tables differ");
    }
}

#[test]
fn the_papers_absolute_units_are_not_scale_free() {
    let a = learn(
        GfiConfig::paper(),
        GoalChoice::Uniform,
        Bent::<1, 6> { effort_model: 0, k: 0, j: 0 },
        120,
    );
    let b = learn(
        GfiConfig::paper(),
        GoalChoice::Uniform,
        Bent::<1, 6> { effort_model: 0, k: 6, j: 6 },
        120,
    );
    assert!(!scaled_copy(&a, &b, 6, 6), "absolute tolerances should make a difference here");
}
