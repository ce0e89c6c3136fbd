//! A counting global allocator: evaluating a schedule and the forward kinematics allocates
//! nothing. Counts are per thread (the shared `alloc-count` crate).

use puma_rccl::{Interpolation, PlanarArm, VelocitySchedule, puma560, puma760};

#[global_allocator]
static GLOBAL: alloc_count::Counting = alloc_count::Counting;

use alloc_count::count;

#[test]
fn evaluation_does_not_allocate() {
    let (v, n) = count(|| vec![0u8; 4]);
    assert_eq!((v.len(), n), (4, 1), "the counter works");

    let v = [1.0, -0.5, 2.0, 2.5, -1.0, 1.5, 0.3, 0.8, -1.2, 2.0, 1.0, -0.4];
    let schedules: Vec<VelocitySchedule> = [
        Interpolation::PiecewiseConstant,
        Interpolation::Cubic { tau: 0.05 },
        Interpolation::Quintic { tau: 0.05 },
    ]
    .into_iter()
    .map(|i| VelocitySchedule::paper_default(&[0.5, -0.2], &v, i).unwrap())
    .collect();
    let (arm560, arm760) = (puma560(), puma760());
    let planar = PlanarArm { shoulder_height: 1.5, upper_arm: 0.65, forearm: 0.8 };
    let (sum, n) = count(|| {
        let mut sum = 0.0;
        let (mut q, mut qd, mut qdd) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        for s in &schedules {
            for i in 0..200 {
                let t = -0.1 + i as f64 * 0.007;
                s.state_into(t, &mut q, &mut qd, &mut qdd).unwrap();
                let full = [0.0, q[0], q[1], 0.0, 0.3, 0.0];
                let fd = [0.0, qd[0], qd[1], 0.0, 0.0, 0.0];
                let fdd = [0.0, qdd[0], qdd[1], 0.0, 0.0, 0.0];
                sum += arm560.tool_state(&full, &fd, &fdd).unwrap().position.x;
                sum += arm760.planar_tool_state(0.0, &full, &fd, &fdd).unwrap().angle;
                sum += planar.hand([0.0, q[0], q[1]], [0.0, qd[0], qd[1]], [0.0; 3]).position[2];
                sum += s.discrete_effort();
            }
        }
        sum
    });
    assert!(sum.is_finite());
    assert_eq!(n, 0, "evaluation allocated {n} times");
}

#[test]
fn reusing_a_schedule_does_not_allocate() {
    let v = [1.0, -0.5, 2.0, 2.5, -1.0, 1.5, 0.3, 0.8, -1.2, 2.0, 1.0, -0.4];
    let w = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, -0.1, -0.2, -0.3, -0.4, -0.5, -0.6];
    let mut s =
        VelocitySchedule::paper_default(&[-1.5, 0.7], &v, Interpolation::default()).unwrap();
    let limits = puma_rccl::JointLimits::of_arm(&puma760(), &[2, 4]).unwrap();
    let (changed, n) = count(|| {
        let mut changed = 0;
        for k in 0..100 {
            s.set_setpoints(if k % 2 == 0 { &w } else { &v }).unwrap();
            // Clipping changes setpoints (v exceeds the joint-5 limit) without a record.
            changed += s.enforce_limits_counted(&limits, puma_rccl::LimitPolicy::Clip).unwrap();
        }
        changed
    });
    assert!(changed > 0, "the clip path ran");
    assert_eq!(n, 0, "reuse allocated {n} times");
}
