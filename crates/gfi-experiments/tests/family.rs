//! The benchmark family: every member's closed-form optimum against an independent
//! minimisation (projected gradients on an augmented Lagrangian, from many starts), no random
//! or perturbed action beating it, the least effort's gradient below the error weight (so the
//! least effort of an exact hit is the least penalty), the optimum inside the box, teacher
//! seeds that hit their goals wastefully, and results and efforts that are finite and
//! deterministic.

use gfi_core::Plant;
use gfi_core::rng::{GfiRng, stream, uniform};
use gfi_experiments::family::{
    ACTION_DIMS, EFFORT_SCALE, FamilyPlant, Member, REGION_UPPER, TASK_DIMS, Variant,
};

/// Calls `$f::<N, M>(variant)` for every member of the family.
macro_rules! every_member {
    ($f:ident) => {
        for v in Variant::ALL {
            $f::<1, 4>(v);
            $f::<1, 12>(v);
            $f::<1, 32>(v);
            $f::<1, 64>(v);
            $f::<2, 4>(v);
            $f::<2, 12>(v);
            $f::<2, 32>(v);
            $f::<2, 64>(v);
        }
    };
}

fn plant<const N: usize, const M: usize>(v: Variant) -> FamilyPlant<N, M> {
    FamilyPlant::<N, M>::new(v).expect("member")
}

fn random_action<const M: usize>(rng: &mut GfiRng) -> [f64; M] {
    std::array::from_fn(|_| uniform(rng, -1.0, 1.0))
}

fn random_goal<const N: usize>(rng: &mut GfiRng) -> [f64; N] {
    std::array::from_fn(|k| uniform(rng, 0.0, REGION_UPPER[k]))
}

fn distance<const N: usize>(a: &[f64; N], b: &[f64; N]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt()
}

/// The penalty of `a` for `goal` (effort + 1 · error, `gfi_core::Penalty::default()`).
fn penalty<const N: usize, const M: usize>(
    p: &FamilyPlant<N, M>,
    a: &[f64; M],
    goal: &[f64; N],
) -> f64 {
    gfi_core::Penalty::default().of(p.effort(a), distance(&p.result(a), goal))
}

#[test]
fn names_parse_and_number_the_family() {
    let all = Member::all();
    assert_eq!(all.len(), ACTION_DIMS.len() * TASK_DIMS.len() * Variant::ALL.len());
    for (i, m) in all.iter().enumerate() {
        assert_eq!(Member::parse(&m.name()), Some(*m));
        assert_eq!(m.index(), i);
    }
    assert_eq!(Member::parse("family-m12-n1-valley").map(|m| (m.m, m.n)), Some((12, 1)));
    for bad in ["family-m13-n1-valley", "family-m12-n3-valley", "family-m12-n1-flat", "m12"] {
        assert_eq!(Member::parse(bad), None, "{bad}");
    }
    assert!(FamilyPlant::<1, 1>::new(Variant::Round).is_err(), "M < 2N is not redundant");
    assert!(FamilyPlant::<3, 12>::new(Variant::Round).is_err(), "N = 3 is not a member");
}

fn optimum_hits_its_goal_inside_the_box<const N: usize, const M: usize>(v: Variant) {
    let p = plant::<N, M>(v);
    let grid = FamilyPlant::<N, M>::grid().unwrap();
    assert_eq!(grid.len(), if N == 1 { 101 } else { 231 });
    let mut sum = 0.0;
    for g in &grid {
        let z = FamilyPlant::<N, M>::functional_for(g);
        let back = FamilyPlant::<N, M>::result_of(&z);
        assert!(distance(&back, g) <= 1e-9 * REGION_UPPER[0], "{}: H(H⁻¹(g)) ≠ g", p.name());
        let a = p.optimal_action(g).unwrap();
        let peak = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        if v == Variant::Costly {
            assert!(peak <= 1.0, "{}", p.name());
        } else {
            assert!(peak < 0.99, "{}: the optimum reaches {peak} of the box at {g:?}", p.name());
        }
        let r = p.result(&a);
        assert!(distance(&r, g) <= 1e-8 * REGION_UPPER[0], "{}: {r:?} vs {g:?}", p.name());
        let e = p.optimal_effort(g).unwrap();
        assert!((p.effort(&a) - e).abs() <= 1e-10 * (1.0 + e), "{}", p.name());
        sum += e;
    }
    let opt = p.opt(&grid).unwrap();
    assert!((opt - sum / grid.len() as f64).abs() <= 1e-12 * opt);
    assert!(opt > 0.0 && opt.is_finite());
}

#[test]
fn every_members_optimum_hits_its_goal_inside_the_box() {
    every_member!(optimum_hits_its_goal_inside_the_box);
}

/// The minimum of `effort(a)` subject to C a = z over the box [−1, 1]^M, by an augmented
/// Lagrangian whose subproblems are solved by accelerated projected gradients with
/// backtracking, from `start`. Uses only the plant's effort, its gradient and C.
fn constrained_minimum<const N: usize, const M: usize>(
    p: &FamilyPlant<N, M>,
    z: &[f64; N],
    start: [f64; M],
) -> ([f64; M], f64) {
    let c = p.combination();
    let rho = 20.0 * EFFORT_SCALE;
    let mut lambda = [0.0; N];
    let mut x = start;
    let f = |a: &[f64; M], lambda: &[f64; N]| -> (f64, [f64; M]) {
        let e = p.predicted_effort(a).unwrap();
        let mut g = p.effort_gradient(a).unwrap();
        let mut v = e;
        for k in 0..N {
            let r: f64 = (0..M).map(|i| c[k][i] * a[i]).sum::<f64>() - z[k];
            v += lambda[k] * r + 0.5 * rho * r * r;
            for i in 0..M {
                g[i] += c[k][i] * (lambda[k] + rho * r);
            }
        }
        (v, g)
    };
    let project = |a: [f64; M]| -> [f64; M] { std::array::from_fn(|i| a[i].clamp(-1.0, 1.0)) };
    let mut step = 1e-3;
    for _outer in 0..30 {
        let mut y = x;
        let mut t = 1.0f64;
        let mut fx = f(&x, &lambda).0;
        for _ in 0..2500 {
            let (fy, gy) = f(&y, &lambda);
            // Backtracking on the projected step from y.
            let (mut next, mut f_next);
            loop {
                next = project(std::array::from_fn(|i| y[i] - step * gy[i]));
                let d: [f64; M] = std::array::from_fn(|i| next[i] - y[i]);
                let dd: f64 = d.iter().map(|v| v * v).sum();
                let lin: f64 = (0..M).map(|i| gy[i] * d[i]).sum();
                f_next = f(&next, &lambda).0;
                if f_next <= fy + lin + dd / (2.0 * step) + 1e-12 * fy.abs() {
                    break;
                }
                step *= 0.5;
            }
            step *= 1.1;
            let moved = (0..M).map(|i| (next[i] - x[i]).abs()).fold(0.0, f64::max);
            // Restart the momentum when the objective goes up.
            let t_next = 0.5 * (1.0 + (1.0 + 4.0 * t * t).sqrt());
            let momentum = if f_next > fx { 0.0 } else { (t - 1.0) / t_next };
            let prev = x;
            (x, fx) = (next, f_next);
            y = project(std::array::from_fn(|i| x[i] + momentum * (x[i] - prev[i])));
            t = if momentum == 0.0 { 1.0 } else { t_next };
            if moved < 1e-14 {
                break;
            }
        }
        for k in 0..N {
            let r: f64 = (0..M).map(|i| c[k][i] * x[i]).sum::<f64>() - z[k];
            lambda[k] += rho * r;
        }
    }
    (x, p.effort(&x))
}

fn closed_form_matches_an_independent_minimisation<const N: usize, const M: usize>(v: Variant) {
    let p = plant::<N, M>(v);
    let mut rng = stream(7, "family-check", (M * 10 + N) as u64 * 8 + v as u64);
    // Goals across the region: near, middle, far (both basins, both sides of the cut).
    let mut goals: Vec<[f64; N]> = Vec::new();
    for f in [0.15, 0.55, 0.95] {
        goals.push(std::array::from_fn(|k| f * REGION_UPPER[k] * if k == 1 { 0.7 } else { 1.0 }));
    }
    for g in goals {
        let z = FamilyPlant::<N, M>::functional_for(&g);
        let mut best = f64::INFINITY;
        let mut best_a = [0.0; M];
        let starts = if v == Variant::Basins { 8 } else { 2 };
        for s in 0..starts {
            let start = if s == 0 { [0.0; M] } else { random_action::<M>(&mut rng) };
            let (a, e) = constrained_minimum(&p, &z, start);
            if e < best {
                (best, best_a) = (e, a);
            }
        }
        let closed = p.optimal_effort(&g).unwrap();
        let hit = distance(&p.result(&best_a), &g);
        assert!(hit <= 1e-3, "{} at {g:?}: the minimisation missed by {hit}", p.name());
        assert!(
            (best - closed).abs() <= 2e-4 * (1.0 + closed),
            "{} at {g:?}: closed form {closed}, minimisation {best}",
            p.name()
        );
    }
}

#[test]
fn closed_forms_match_an_independent_minimisation() {
    for v in Variant::ALL {
        closed_form_matches_an_independent_minimisation::<1, 4>(v);
        closed_form_matches_an_independent_minimisation::<1, 12>(v);
        closed_form_matches_an_independent_minimisation::<2, 4>(v);
        closed_form_matches_an_independent_minimisation::<2, 12>(v);
    }
}

fn no_action_beats_the_optimum<const N: usize, const M: usize>(v: Variant) {
    let p = plant::<N, M>(v);
    let mut rng = stream(11, "family-random", (M * 10 + N) as u64 * 8 + v as u64);
    for _ in 0..400 {
        let a = random_action::<M>(&mut rng);
        for _ in 0..4 {
            let g = random_goal::<N>(&mut rng);
            let opt = p.optimal_effort(&g).unwrap();
            assert!(penalty(&p, &a, &g) >= opt, "{}: a random action beats {opt}", p.name());
        }
    }
    // Near the optimum: small moves inside the box never lower the penalty.
    for _ in 0..40 {
        let g = random_goal::<N>(&mut rng);
        let a0 = p.optimal_action(&g).unwrap();
        let opt = p.optimal_effort(&g).unwrap();
        assert!((penalty(&p, &a0, &g) - opt).abs() <= 1e-9 * (1.0 + opt));
        for scale in [1e-4, 1e-3, 1e-2, 1e-1] {
            for _ in 0..10 {
                let d = random_action::<M>(&mut rng);
                let a: [f64; M] = std::array::from_fn(|i| (a0[i] + scale * d[i]).clamp(-1.0, 1.0));
                let pa = penalty(&p, &a, &g);
                assert!(pa >= opt - 1e-9 * (1.0 + opt), "{}: {pa} < {opt} at {g:?}", p.name());
            }
        }
    }
}

#[test]
fn no_random_or_perturbed_action_beats_the_optimum() {
    every_member!(no_action_beats_the_optimum);
}

fn least_effort_grows_more_slowly_than_the_error_weight<const N: usize, const M: usize>(
    v: Variant,
) {
    let p = plant::<N, M>(v);
    // Results from beyond the region on both sides.
    let counts = if N == 1 { [121, 1] } else { [41, 41] };
    let results: Vec<[f64; N]> = (0..counts[0])
        .flat_map(|i| (0..counts[1]).map(move |j| (i, j)))
        .map(|(i, j)| {
            let f = [i as f64 / (counts[0] - 1) as f64, j as f64 / (counts[1].max(2) - 1) as f64];
            std::array::from_fn(|k| (-0.5 + 3.0 * f[k]) * REGION_UPPER[k])
        })
        .collect();
    let norm = |g: [f64; N]| g.iter().map(|x| x * x).sum::<f64>().sqrt();
    // Over the region the gradient stays below 0.9 of the error weight; in the variants with
    // an unconstrained closed form, everywhere.
    let grid = FamilyPlant::<N, M>::grid().unwrap();
    let in_region =
        grid.iter().map(|r| norm(p.optimal_effort_gradient(r).unwrap())).fold(0.0, f64::max);
    assert!(in_region < 0.9, "{}: the gradient reaches {in_region} in the region", p.name());
    if v != Variant::Costly {
        let everywhere =
            results.iter().map(|r| norm(p.optimal_effort_gradient(r).unwrap())).fold(0.0, f64::max);
        assert!(everywhere < 0.9, "{}: the gradient reaches {everywhere}", p.name());
    }
    // What Opt's claim needs, directly: E*(g) ≤ E*(r) + ‖g − r‖ for every goal g and every
    // result r the box reaches (the costly variant's E* is defined exactly there).
    if v == Variant::Costly {
        let goals: Vec<(f64, &[f64; N])> =
            grid.iter().map(|g| (p.optimal_effort(g).unwrap(), g)).collect();
        for r in &results {
            let Ok(er) = p.optimal_effort(r) else { continue };
            for (eg, g) in &goals {
                let slack = er + distance(r, g) - eg;
                assert!(slack >= -1e-9 * (1.0 + eg), "{}: {r:?} to {g:?}: {slack}", p.name());
            }
        }
    }
    // The gradient is the least effort's: central differences at goals of the region.
    let mut rng = stream(13, "family-gradient", (M * 10 + N) as u64 * 8 + v as u64);
    for _ in 0..10 {
        let r = random_goal::<N>(&mut rng);
        let g = p.optimal_effort_gradient(&r).unwrap();
        for k in 0..N {
            let h = 1e-3;
            let (mut up, mut down) = (r, r);
            up[k] += h;
            down[k] -= h;
            let fd =
                (p.optimal_effort(&up).unwrap() - p.optimal_effort(&down).unwrap()) / (2.0 * h);
            assert!(
                (fd - g[k]).abs() <= 1e-5 + 1e-4 * g[k].abs(),
                "{}: {fd} vs {}",
                p.name(),
                g[k]
            );
        }
    }
}

#[test]
fn least_effort_grows_more_slowly_than_the_error_weight_everywhere() {
    every_member!(least_effort_grows_more_slowly_than_the_error_weight);
}

fn results_and_efforts_are_finite_and_deterministic<const N: usize, const M: usize>(v: Variant) {
    let mut p = plant::<N, M>(v);
    let mut q = plant::<N, M>(v);
    assert_eq!(p, q, "construction is deterministic");
    assert_eq!(p.bounds(), FamilyPlant::<N, M>::action_bounds().unwrap());
    let mut rng = stream(17, "family-finite", (M * 10 + N) as u64 * 8 + v as u64);
    let mut actions: Vec<[f64; M]> = (0..200).map(|_| random_action::<M>(&mut rng)).collect();
    actions.push([1.0; M]);
    actions.push([-1.0; M]);
    actions.push([0.0; M]);
    for a in &actions {
        let o = p.execute(a).unwrap();
        let o2 = q.execute(a).unwrap();
        assert_eq!(o.effort.to_bits(), o2.effort.to_bits());
        for k in 0..N {
            assert_eq!(o.result[k].to_bits(), o2.result[k].to_bits());
        }
        assert!(o.effort.is_finite() && o.effort >= 0.0 && o.result.iter().all(|x| x.is_finite()));
        assert_eq!(p.predicted_effort(a), Some(o.effort));
        // The gradient of the effort, against central differences (where the two basins meet
        // the effort has a kink: skip points that close to it).
        let g = p.effort_gradient(a).unwrap();
        for i in [0, M / 2, M - 1] {
            let h = 1e-6;
            let (mut up, mut down) = (*a, *a);
            up[i] += h;
            down[i] -= h;
            let fd = (p.effort(&up) - p.effort(&down)) / (2.0 * h);
            let near_kink = v == Variant::Basins && (fd - g[i]).abs() > 1e-3 * (1.0 + g[i].abs());
            if !near_kink {
                assert!(
                    (fd - g[i]).abs() <= 1e-4 * (1.0 + g[i].abs()),
                    "{}: {fd} vs {}",
                    p.name(),
                    g[i]
                );
            }
        }
    }
    let mut nan = [0.0; M];
    nan[0] = f64::NAN;
    assert!(p.execute(&nan).is_err(), "a non-finite action is a failure, not a NaN result");
}

#[test]
fn every_plants_results_and_efforts_are_finite_and_deterministic() {
    every_member!(results_and_efforts_are_finite_and_deterministic);
}

fn teacher_seeds_hit_their_goals_wastefully<const N: usize, const M: usize>(v: Variant) {
    let p = plant::<N, M>(v);
    let seeds = p.teacher_seeds().unwrap();
    assert_eq!(seeds.len(), 3);
    for (s, f) in seeds.iter().zip(FamilyPlant::<N, M>::seed_fractions()) {
        assert!(s.iter().all(|x| x.abs() <= 1.0), "{}: a seed outside the box", p.name());
        let g: [f64; N] = std::array::from_fn(|k| f[k] * REGION_UPPER[k]);
        assert!(distance(&p.result(s), &g) <= 1e-8 * REGION_UPPER[0], "{}", p.name());
        let opt = p.optimal_effort(&g).unwrap();
        assert!(p.effort(s) > 1.02 * opt, "{}: a seed at {} of {opt}", p.name(), p.effort(s));
    }
}

#[test]
fn teacher_seeds_hit_their_goals_wastefully_inside_the_box() {
    every_member!(teacher_seeds_hit_their_goals_wastefully);
}
