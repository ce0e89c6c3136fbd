//! Serial arms in Denavit–Hartenberg form: the PUMA 560 and 760 models as data, forward
//! kinematics of every frame, and the tool point's position, velocity and acceleration.

use nalgebra::{Matrix4, Vector3};

use crate::error::PumaError;

/// Which Denavit–Hartenberg convention a link's parameters follow.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DhConvention {
    /// Standard (Paul / Robotics Toolbox `RevoluteDH`): A_i = Rz(θ_i)·Tz(d_i)·Tx(a_i)·Rx(α_i);
    /// joint i turns about the z axis of frame i − 1.
    Standard,
    /// Modified (Craig / `RevoluteMDH`): A_i = Rx(α_{i−1})·Tx(a_{i−1})·Rz(θ_i)·Tz(d_i), where
    /// the link stores α_{i−1} and a_{i−1}; joint i turns about the z axis of frame i.
    Modified,
}

/// One revolute joint and the link after it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DhLink {
    /// Link offset d (m).
    pub d: f64,
    /// Link length a (m).
    pub a: f64,
    /// Link twist α (rad).
    pub alpha: f64,
    /// Joint angle offset: θ = q + offset (rad).
    pub offset: f64,
    /// Lower position limit (rad).
    pub q_min: f64,
    /// Upper position limit (rad).
    pub q_max: f64,
    /// Velocity limit, |q̇| ≤ v_max (rad/s).
    pub v_max: f64,
}

impl DhLink {
    /// The homogeneous transform of this link at joint position `q`.
    #[inline]
    fn transform(&self, convention: DhConvention, q: f64) -> Matrix4<f64> {
        let (st, ct) = (q + self.offset).sin_cos();
        let (sa, ca) = self.alpha.sin_cos();
        let (a, d) = (self.a, self.d);
        match convention {
            DhConvention::Standard => Matrix4::new(
                ct,
                -st * ca,
                st * sa,
                a * ct, //
                st,
                ct * ca,
                -ct * sa,
                a * st, //
                0.0,
                sa,
                ca,
                d, //
                0.0,
                0.0,
                0.0,
                1.0,
            ),
            DhConvention::Modified => Matrix4::new(
                ct,
                -st,
                0.0,
                a, //
                st * ca,
                ct * ca,
                -sa,
                -sa * d, //
                st * sa,
                ct * sa,
                ca,
                ca * d, //
                0.0,
                0.0,
                0.0,
                1.0,
            ),
        }
    }
}

/// A serial arm of N revolute joints.
#[derive(Debug, Clone, PartialEq)]
pub struct Arm<const N: usize> {
    /// Model name.
    pub name: &'static str,
    /// DH convention of `links`.
    pub convention: DhConvention,
    /// The links, base to tip.
    pub links: [DhLink; N],
    /// The tool point in the last frame's coordinates (m): the ball, the cup, the flange.
    pub tool: Vector3<f64>,
}

/// Position, velocity and acceleration of the tool point, and the last frame's angular velocity
/// and acceleration, all in base coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolState {
    /// Base→last-frame transform.
    pub pose: Matrix4<f64>,
    /// Tool point position (m).
    pub position: Vector3<f64>,
    /// Tool point velocity (m/s).
    pub velocity: Vector3<f64>,
    /// Tool point acceleration (m/s²).
    pub acceleration: Vector3<f64>,
    /// Angular velocity of the last link (rad/s).
    pub angular_velocity: Vector3<f64>,
    /// Angular acceleration of the last link (rad/s²).
    pub angular_acceleration: Vector3<f64>,
}

/// The tool seen in the arm's vertical plane (the plane through the base z axis at waist angle
/// q1): horizontal distance r along the plane, height z, and the angle of the approach vector
/// (the last frame's z axis) measured from the plane's horizontal towards +z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarToolState {
    /// Horizontal coordinate in the plane (m).
    pub r: f64,
    /// Height (m).
    pub z: f64,
    /// d r / dt (m/s).
    pub r_dot: f64,
    /// d z / dt (m/s).
    pub z_dot: f64,
    /// d² r / dt² (m/s²).
    pub r_ddot: f64,
    /// d² z / dt² (m/s²).
    pub z_ddot: f64,
    /// Approach angle (rad), atan2 of its z and in-plane horizontal components.
    pub angle: f64,
    /// Its rate (rad/s): the angular velocity about the plane's normal.
    pub angle_rate: f64,
    /// Its second derivative (rad/s²).
    pub angle_accel: f64,
}

fn check_finite<const N: usize>(what: &'static str, v: &[f64; N]) -> Result<(), PumaError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(joint) => Err(PumaError::NonFiniteJoint { what, joint, value: v[joint] }),
        None => Ok(()),
    }
}

fn origin(t: &Matrix4<f64>) -> Vector3<f64> {
    Vector3::new(t[(0, 3)], t[(1, 3)], t[(2, 3)])
}

fn z_axis(t: &Matrix4<f64>) -> Vector3<f64> {
    Vector3::new(t[(0, 2)], t[(1, 2)], t[(2, 2)])
}

impl<const N: usize> Arm<N> {
    /// Checks the model: finite parameters, q_min ≤ q_max, v_max > 0, finite tool point.
    pub fn validate(&self) -> Result<(), PumaError> {
        for l in &self.links {
            for (name, v) in [("d", l.d), ("a", l.a), ("alpha", l.alpha), ("offset", l.offset)] {
                if !v.is_finite() {
                    return Err(PumaError::InvalidParameter {
                        name,
                        value: v,
                        reason: "must be finite",
                    });
                }
            }
            if l.q_min.is_nan() || l.q_max.is_nan() || l.q_min > l.q_max {
                return Err(PumaError::InvalidParameter {
                    name: "q_min",
                    value: l.q_min,
                    reason: "must not exceed q_max",
                });
            }
            if l.v_max.is_nan() || l.v_max <= 0.0 {
                return Err(PumaError::InvalidParameter {
                    name: "v_max",
                    value: l.v_max,
                    reason: "must be > 0",
                });
            }
        }
        if let Some(v) = self.tool.iter().find(|v| !v.is_finite()) {
            return Err(PumaError::InvalidParameter {
                name: "tool",
                value: *v,
                reason: "must be finite",
            });
        }
        Ok(())
    }

    /// The base→frame-i transforms for i = 1..=N (element i − 1). Frame 0, the base, is the
    /// identity.
    pub fn frames(&self, q: &[f64; N]) -> Result<[Matrix4<f64>; N], PumaError> {
        check_finite("position", q)?;
        let mut out = [Matrix4::identity(); N];
        let mut t = Matrix4::identity();
        for i in 0..N {
            t *= self.links[i].transform(self.convention, q[i]);
            out[i] = t;
        }
        Ok(out)
    }

    /// The base→last-frame transform.
    pub fn pose(&self, q: &[f64; N]) -> Result<Matrix4<f64>, PumaError> {
        Ok(self.frames(q)?.last().copied().unwrap_or_else(Matrix4::identity))
    }

    /// Tool point position, velocity and acceleration, and the last link's angular velocity
    /// and acceleration, from joint positions, velocities and accelerations.
    ///
    /// Recursion over the joint axes: ω_i = ω_{i−1} + q̇_i ẑ_i,
    /// α_i = α_{i−1} + q̈_i ẑ_i + q̇_i ω_{i−1} × ẑ_i, and for points c on consecutive joint axes
    /// (fixed in link i), v_{c_{i+1}} = v_{c_i} + ω_i × r, a_{c_{i+1}} = a_{c_i} + α_i × r +
    /// ω_i × (ω_i × r), r = c_{i+1} − c_i.
    pub fn tool_state(
        &self,
        q: &[f64; N],
        qd: &[f64; N],
        qdd: &[f64; N],
    ) -> Result<ToolState, PumaError> {
        check_finite("velocity", qd)?;
        check_finite("acceleration", qdd)?;
        let frames = self.frames(q)?;
        let pose = frames.last().copied().unwrap_or_else(Matrix4::identity);
        let tool = pose * self.tool.push(1.0);
        let p = Vector3::new(tool[0], tool[1], tool[2]);
        // Axis point and direction of joint i.
        let axis = |i: usize| -> (Vector3<f64>, Vector3<f64>) {
            match self.convention {
                DhConvention::Standard => {
                    if i == 0 {
                        (Vector3::zeros(), Vector3::z())
                    } else {
                        (origin(&frames[i - 1]), z_axis(&frames[i - 1]))
                    }
                }
                DhConvention::Modified => (origin(&frames[i]), z_axis(&frames[i])),
            }
        };
        let mut w = Vector3::zeros();
        let mut dw = Vector3::zeros();
        let (mut c, _) = if N > 0 { axis(0) } else { (Vector3::zeros(), Vector3::z()) };
        let mut v = Vector3::zeros();
        let mut a = Vector3::zeros();
        for i in 0..N {
            let (_, z) = axis(i);
            let w_prev = w;
            w = w_prev + z * qd[i];
            dw = dw + z * qdd[i] + w_prev.cross(&z) * qd[i];
            let next = if i + 1 < N { axis(i + 1).0 } else { p };
            let r = next - c;
            v += w.cross(&r);
            a += dw.cross(&r) + w.cross(&w.cross(&r));
            c = next;
        }
        Ok(ToolState {
            pose,
            position: p,
            velocity: v,
            acceleration: a,
            angular_velocity: w,
            angular_acceleration: dw,
        })
    }

    /// The tool in the arm's vertical plane at waist angle `plane_angle` (q1 for a PUMA).
    /// The rate and acceleration of the approach angle are the components of the last link's
    /// angular velocity and acceleration along the plane's normal, exact when the plane does
    /// not turn (q̇1 = 0), as in the planar reductions.
    pub fn planar_tool_state(
        &self,
        plane_angle: f64,
        q: &[f64; N],
        qd: &[f64; N],
        qdd: &[f64; N],
    ) -> Result<PlanarToolState, PumaError> {
        if !plane_angle.is_finite() {
            return Err(PumaError::InvalidParameter {
                name: "plane_angle",
                value: plane_angle,
                reason: "must be finite",
            });
        }
        let s = self.tool_state(q, qd, qdd)?;
        let (sp, cp) = plane_angle.sin_cos();
        let e_r = Vector3::new(cp, sp, 0.0);
        // Rotating e_r towards +z is a rotation about e_r × z.
        let normal = e_r.cross(&Vector3::z());
        let approach = z_axis(&s.pose);
        Ok(PlanarToolState {
            r: s.position.dot(&e_r),
            z: s.position.z,
            r_dot: s.velocity.dot(&e_r),
            z_dot: s.velocity.z,
            r_ddot: s.acceleration.dot(&e_r),
            z_ddot: s.acceleration.z,
            angle: approach.z.atan2(approach.dot(&e_r)),
            angle_rate: s.angular_velocity.dot(&normal),
            angle_accel: s.angular_acceleration.dot(&normal),
        })
    }

    /// Whether every joint position lies within its range; the first that does not, as an error.
    pub fn check_positions(&self, q: &[f64; N]) -> Result<(), PumaError> {
        check_finite("position", q)?;
        for (j, (l, &v)) in self.links.iter().zip(q).enumerate() {
            if v < l.q_min || v > l.q_max {
                return Err(PumaError::PositionLimit {
                    joint: j,
                    step: 0,
                    t: 0.0,
                    value: v,
                    min: l.q_min,
                    max: l.q_max,
                });
            }
        }
        Ok(())
    }
}

const DEG: f64 = std::f64::consts::PI / 180.0;

/// Joint velocity limits [100, 95, 100, 150, 130, 110] deg/s: the widely reused PUMA benchmark
/// values (Lin, Chang & Luh, IEEE T-AC 28(12), 1983, for a PUMA 600). **Approximate**: no
/// PUMA 560 or 760 catalogue table was found.
pub const PUMA_VELOCITY_LIMITS: [f64; 6] =
    [100.0 * DEG, 95.0 * DEG, 100.0 * DEG, 150.0 * DEG, 130.0 * DEG, 110.0 * DEG];

/// PUMA 560 joint ranges (deg), Robotics Toolbox for Python 1.5.0 after Wang & Chen, IEEE T-RA
/// 7(4), 1991.
const PUMA560_RANGES_DEG: [(f64, f64); 6] = [
    (-160.0, 160.0),
    (-45.0, 225.0),
    (-225.0, 45.0),
    (-110.0, 170.0),
    (-100.0, 100.0),
    (-266.0, 266.0),
];

fn puma_links(d: [f64; 6], a: [f64; 6]) -> [DhLink; 6] {
    let alpha = [90.0 * DEG, 0.0, -90.0 * DEG, 90.0 * DEG, -90.0 * DEG, 0.0];
    std::array::from_fn(|i| DhLink {
        d: d[i],
        a: a[i],
        alpha: alpha[i],
        offset: 0.0,
        q_min: PUMA560_RANGES_DEG[i].0 * DEG,
        q_max: PUMA560_RANGES_DEG[i].1 * DEG,
        v_max: PUMA_VELOCITY_LIMITS[i],
    })
}

/// PUMA 560 in standard (Paul) DH, as the Robotics Toolbox for Python 1.5.0 models it
/// (`rtb.models.DH.Puma560`), after Corke & Armstrong-Hélouvry, "A search for consensus among
/// model parameters reported for the PUMA 560 robot", ICRA 1994: d1 = 0.67183 m (the 26.45 in
/// pedestal), a2 = 0.4318 m, d3 = 0.15005 m, a3 = 0.0203 m, d4 = 0.4318 m; α = 90°, 0, −90°,
/// 90°, −90°, 0. Joint ranges from Wang & Chen 1991; velocity limits
/// [`PUMA_VELOCITY_LIMITS`] (approximate). No tool: the tool point is the wrist centre.
pub fn puma560() -> Arm<6> {
    Arm {
        name: "PUMA 560",
        convention: DhConvention::Standard,
        links: puma_links(
            [0.67183, 0.0, 0.15005, 0.4318, 0.0, 0.0],
            [0.0, 0.4318, 0.0203, 0.0, 0.0, 0.0],
        ),
        tool: Vector3::zeros(),
    }
}

/// [`puma560`] without the pedestal (d1 = 0, origin on the shoulder axis), as in the MATLAB
/// toolbox and most textbooks.
pub fn puma560_no_pedestal() -> Arm<6> {
    let mut arm = puma560();
    arm.name = "PUMA 560 (no pedestal)";
    arm.links[0].d = 0.0;
    arm
}

/// PUMA 760 in the same standard-DH layout as [`puma560`], with the lengths of Dolinsky (2001)
/// and the Unimation PUMA 761/762 equipment manual (1986) as collected in PascPeli's
/// Puma-Robot-Simulation: a2 = 0.650 m, shoulder offset d3 = 0.190 m, a3 = 0, d4 = 0.600 m,
/// and the flange d6 = 0.125 m as the tool point along the last z axis; reach a2 + d4 = 1.25 m.
/// No pedestal (d1 = 0). Joint ranges and velocity limits are the PUMA 560's, **approximate**
/// for this arm.
pub fn puma760() -> Arm<6> {
    Arm {
        name: "PUMA 760",
        convention: DhConvention::Standard,
        links: puma_links([0.0, 0.0, 0.190, 0.600, 0.0, 0.0], [0.0, 0.650, 0.0, 0.0, 0.0, 0.0]),
        tool: Vector3::new(0.0, 0.0, 0.125),
    }
}
