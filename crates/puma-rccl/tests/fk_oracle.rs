//! Forward kinematics against the Robotics Toolbox for Python 1.5.0
//! (`fixtures/puma_fk_oracle.json`): every joint vector, three models, positions, rotations and
//! every frame origin to 1e-9; the planar approach angle π/2 + q2 + q3 + q5.

use puma_rccl::{Arm, DhConvention, DhLink, puma560, puma560_no_pedestal};
use std::path::PathBuf;

fn oracle() -> serde_json::Value {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/puma_fk_oracle.json");
    serde_json::from_str(&std::fs::read_to_string(path).expect("fixture")).expect("JSON")
}

fn arr6(v: &serde_json::Value) -> [f64; 6] {
    let a: Vec<f64> = v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    a.try_into().unwrap()
}

/// The Craig (modified DH) model the oracle built from the same lengths.
fn craig(model: &serde_json::Value) -> Arm<6> {
    let links: Vec<DhLink> = model["dh"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| DhLink {
            d: l["d"].as_f64().unwrap(),
            a: l["a"].as_f64().unwrap(),
            alpha: l["alpha"].as_f64().unwrap(),
            offset: l["offset"].as_f64().unwrap(),
            q_min: -10.0,
            q_max: 10.0,
            v_max: 1.0,
        })
        .collect();
    Arm {
        name: "Craig",
        convention: DhConvention::Modified,
        links: links.try_into().unwrap(),
        tool: nalgebra::Vector3::zeros(),
    }
}

#[test]
fn dh_tables_equal_the_toolbox_model() {
    let o = oracle();
    for (name, arm) in
        [("rtb_Puma560_stdDH", puma560()), ("rtb_Puma560_stdDH_nopedestal", puma560_no_pedestal())]
    {
        let dh = o["models"][name]["dh"].as_array().unwrap();
        for (i, l) in dh.iter().enumerate() {
            let ours = arm.links[i];
            assert!((ours.d - l["d"].as_f64().unwrap()).abs() < 1e-15, "{name} d{i}");
            assert!((ours.a - l["a"].as_f64().unwrap()).abs() < 1e-15, "{name} a{i}");
            assert!((ours.alpha - l["alpha"].as_f64().unwrap()).abs() < 1e-15, "{name} alpha{i}");
            let lim = l["qlim"].as_array().unwrap();
            assert!((ours.q_min - lim[0].as_f64().unwrap()).abs() < 1e-12, "{name} qmin{i}");
            assert!((ours.q_max - lim[1].as_f64().unwrap()).abs() < 1e-12, "{name} qmax{i}");
        }
    }
}

#[test]
fn poses_and_frames_match_the_toolbox_to_1e9() {
    let o = oracle();
    let models = o["models"].as_object().unwrap();
    assert_eq!(models.len(), 3);
    let mut checked = 0;
    for (name, model) in models {
        let arm = match name.as_str() {
            "rtb_Puma560_stdDH" => puma560(),
            "rtb_Puma560_stdDH_nopedestal" => puma560_no_pedestal(),
            "craig_mDH_same_lengths" => craig(model),
            other => panic!("unexpected model {other}"),
        };
        for (pose, rec) in model["poses"].as_object().unwrap() {
            let q = arr6(&rec["q"]);
            let frames = arm.frames(&q).unwrap();
            let t = frames[5];
            let want = rec["T"].as_array().unwrap();
            for r in 0..4 {
                for c in 0..4 {
                    let w = want[r][c].as_f64().unwrap();
                    assert!(
                        (t[(r, c)] - w).abs() < 1e-9,
                        "{name} {pose} T[{r}][{c}] = {} vs {w}",
                        t[(r, c)]
                    );
                }
            }
            // fkine_all: base, then the frame after each link.
            let origins = rec["frame_origins"].as_array().unwrap();
            assert_eq!(origins.len(), 7);
            for (i, org) in origins.iter().enumerate().skip(1) {
                for k in 0..3 {
                    let w = org[k].as_f64().unwrap();
                    assert!((frames[i - 1][(k, 3)] - w).abs() < 1e-9, "{name} {pose} frame {i}");
                }
            }
            let st = arm.tool_state(&q, &[0.0; 6], &[0.0; 6]).unwrap();
            for k in 0..3 {
                assert!((st.position[k] - rec["p"][k].as_f64().unwrap()).abs() < 1e-9);
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 33);
}

#[test]
fn planar_approach_angle_is_half_pi_plus_q2_q3_q5() {
    let o = oracle();
    let poses = o["models"]["rtb_Puma560_stdDH"]["poses"].as_object().unwrap();
    let arm = puma560();
    let mut checked = 0;
    for (pose, rec) in poses {
        let q = arr6(&rec["q"]);
        if q[0] != 0.0 || q[3] != 0.0 || q[5] != 0.0 {
            continue;
        }
        // The oracle's approach vector (third column of T).
        let t = rec["T"].as_array().unwrap();
        let (ax, az) = (t[0][2].as_f64().unwrap(), t[2][2].as_f64().unwrap());
        let oracle_angle = az.atan2(ax);
        let planar = arm.planar_tool_state(0.0, &q, &[0.0; 6], &[0.0; 6]).unwrap();
        let closed = std::f64::consts::FRAC_PI_2 + q[1] + q[2] + q[4];
        let wrap = |a: f64| {
            (a + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI
        };
        assert!(wrap(planar.angle - oracle_angle).abs() < 1e-12, "{pose}");
        assert!(wrap(closed - oracle_angle).abs() < 1e-12, "{pose}: closed form vs oracle");
        // The wrist centre lies in the plane y = -d3.
        assert!((rec["p"][1].as_f64().unwrap() + 0.15005).abs() < 1e-12, "{pose}");
        assert!((planar.r - rec["p"][0].as_f64().unwrap()).abs() < 1e-9);
        assert!((planar.z - rec["p"][2].as_f64().unwrap()).abs() < 1e-9);
        // The angle rate is q2' + q3' + q5'.
        let qd = [0.0, 0.3, -0.7, 0.0, 1.1, 0.0];
        let p = arm.planar_tool_state(0.0, &q, &qd, &[0.0; 6]).unwrap();
        assert!((p.angle_rate - (0.3 - 0.7 + 1.1)).abs() < 1e-12, "{pose}");
        checked += 1;
    }
    assert!(checked >= 6, "only {checked} planar poses");
}
