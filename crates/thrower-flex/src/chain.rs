//! The fixed-size chain: the equations of motion of notes §2.3 for a const number of segments
//! N, on the stack, allocation-free — the thrower's hot path.
//!
//! With Φ = Θ̇ and the clamp moving as (r₀(t), φ(t)):
//!
//! A(Θ) Φ̇ = b(Θ, Φ, t),  A_jk = h² a_jk cos(θ_j − θ_k),
//! b_j = −h² Σ_k a_jk sin(θ_j − θ_k) Φ_k² + h s_j e⊥(θ_j)·(g − r̈₀)
//!       − k (κ_j Δ_j − κ_{j+1} Δ_{j+1}) − c (κ_j Δ̇_j − κ_{j+1} Δ̇_{j+1}),
//!
//! Δ_j = θ_j − θ_{j−1} (θ₀ ≡ φ), κ₁ the clamp factor, κ_{N+1} = 0. A is symmetric positive
//! definite and is solved by Cholesky. Variant P keeps rows 2..N with θ₁ = φ, Φ₁ = φ̇, Φ̇₁ = φ̈
//! known (the column of θ̈₁ moves to the right-hand side), so the integrated state has
//! 2(N − 1) components (4 at N = 3, the paper's).

use gfi_ode::State;
use nalgebra::SMatrix;

use crate::base::BaseState;
use crate::error::FlexError;
use crate::model::ChainSpec;
use crate::params::{CupFace, MassModel};
use crate::trig::{sin_cos, sin_cos_from};

/// The integrated state: the free angles θ and their rates Φ (rad, rad/s).
///
/// Stored as one contiguous buffer of 2N numbers; variant P leaves the first two unused and
/// shows the integrator only the 2(N − 1) free components.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainState<const N: usize> {
    buf: SMatrix<f64, N, 2>,
    first: usize,
}

impl<const N: usize> ChainState<N> {
    /// A state from all N angles and rates; components before `first` (the imposed segment of
    /// variant P) are ignored.
    pub fn new(first: usize, theta: &[f64; N], omega: &[f64; N]) -> Self {
        let mut s = Self { buf: SMatrix::zeros(), first };
        for j in first..N {
            s.set_theta(j, theta[j]);
            s.set_omega(j, omega[j]);
        }
        s
    }

    /// Index of the first free segment.
    pub fn first(&self) -> usize {
        self.first
    }

    /// Angle of free segment `j` (0-based, `j ≥ first`).
    #[inline(always)]
    pub fn theta(&self, j: usize) -> f64 {
        self.buf.as_slice()[j + self.first]
    }

    /// Rate of free segment `j`.
    #[inline(always)]
    pub fn omega(&self, j: usize) -> f64 {
        self.buf.as_slice()[N + j]
    }

    /// Sets the angle of free segment `j`.
    #[inline(always)]
    pub fn set_theta(&mut self, j: usize, v: f64) {
        let f = self.first;
        self.buf.as_mut_slice()[j + f] = v;
    }

    /// Sets the rate of free segment `j`.
    #[inline(always)]
    pub fn set_omega(&mut self, j: usize, v: f64) {
        self.buf.as_mut_slice()[N + j] = v;
    }

    /// The buffer from `skip` on (the integrator's view with a constant offset).
    #[inline(always)]
    pub(crate) fn tail(&self, skip: usize) -> &[f64] {
        &self.buf.as_slice()[skip..]
    }

    /// The buffer from `skip` on, writable.
    #[inline(always)]
    pub(crate) fn tail_mut(&mut self, skip: usize) -> &mut [f64] {
        &mut self.buf.as_mut_slice()[skip..]
    }

    /// All N angles and rates, the imposed ones taken from the clamp.
    #[inline(always)]
    pub fn full(&self, base: &BaseState) -> ([f64; N], [f64; N]) {
        let mut th = [0.0; N];
        let mut om = [0.0; N];
        for j in 0..N {
            if j < self.first {
                th[j] = base.phi;
                om[j] = base.phi_dot;
            } else {
                th[j] = self.theta(j);
                om[j] = self.omega(j);
            }
        }
        (th, om)
    }
}

impl<const N: usize> State for ChainState<N> {
    #[inline(always)]
    fn as_slice(&self) -> &[f64] {
        &self.buf.as_slice()[2 * self.first..]
    }
    #[inline(always)]
    fn as_mut_slice(&mut self) -> &mut [f64] {
        let f = 2 * self.first;
        &mut self.buf.as_mut_slice()[f..]
    }
}

/// Where the ball is, for the equations of motion (ours: the cup with walls,
/// `docs/thrower-flex.md`). The ball is a point mass M at r_N + ζ n, n = σ e⊥(θ_N) the cup
/// axis: seated, it is rigid with the last segment (the base and the wall hold it); sliding, it
/// moves along n on a frictionless prismatic joint (the wall holds it against tangential
/// motion, the base does not touch it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BallMode {
    /// Not on the stick (it flies, or there is no ball).
    Free,
    /// Seated on the cup's base, its centre ζ (m) along n from the tip node (the ball radius;
    /// 0 is the paper's point ball in the cup).
    Seated {
        /// ζ (m), ≥ 0.
        zeta: f64,
    },
    /// Sliding along the cup axis at ζ (m) from the tip node with rate ζ̇ (m/s).
    Sliding {
        /// ζ (m).
        zeta: f64,
        /// ζ̇ (m/s).
        zeta_dot: f64,
    },
}

/// The integrated state while the ball slides in the cup: the free angles θ, the ball's
/// coordinate ζ along the cup axis, and their rates (rad, m, rad/s, m/s).
///
/// One contiguous buffer, (θ_first … θ_N, ζ, Φ_first … Φ_N, ζ̇): the positions, then the
/// velocities, of 2(N − first) + 2 components (the second-order structure Radau5 uses).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlideState<const N: usize> {
    buf: SMatrix<f64, N, 4>,
    first: usize,
}

impl<const N: usize> SlideState<N> {
    /// The stick's state `y` with the ball at ζ with rate ζ̇.
    pub fn new(y: &ChainState<N>, zeta: f64, zeta_dot: f64) -> Self {
        let first = y.first();
        let m = N - first;
        let mut buf = SMatrix::<f64, N, 4>::zeros();
        {
            let b = buf.as_mut_slice();
            for j in first..N {
                b[j - first] = y.theta(j);
                b[m + 1 + j - first] = y.omega(j);
            }
            b[m] = zeta;
            b[2 * m + 1] = zeta_dot;
        }
        Self { buf, first }
    }

    /// Index of the first free segment.
    pub fn first(&self) -> usize {
        self.first
    }

    /// The number of components: 2(N − first) + 2.
    #[inline(always)]
    fn len(&self) -> usize {
        2 * (N - self.first) + 2
    }

    /// ζ (m).
    #[inline(always)]
    pub fn zeta(&self) -> f64 {
        self.buf.as_slice()[N - self.first]
    }

    /// ζ̇ (m/s).
    #[inline(always)]
    pub fn zeta_dot(&self) -> f64 {
        self.buf.as_slice()[2 * (N - self.first) + 1]
    }

    /// The stick's part as a [`ChainState`].
    pub fn chain_state(&self) -> ChainState<N> {
        let m = N - self.first;
        let b = self.buf.as_slice();
        let mut y = ChainState { buf: SMatrix::zeros(), first: self.first };
        for j in self.first..N {
            y.set_theta(j, b[j - self.first]);
            y.set_omega(j, b[m + 1 + j - self.first]);
        }
        y
    }

    /// All N angles and rates, the imposed ones taken from the clamp.
    #[inline(always)]
    pub fn full(&self, base: &BaseState) -> ([f64; N], [f64; N]) {
        let m = N - self.first;
        let b = self.buf.as_slice();
        let mut th = [0.0; N];
        let mut om = [0.0; N];
        for j in 0..N {
            if j < self.first {
                th[j] = base.phi;
                om[j] = base.phi_dot;
            } else {
                th[j] = b[j - self.first];
                om[j] = b[m + 1 + j - self.first];
            }
        }
        (th, om)
    }

    /// The buffer's first `len` components (the integrator's view with a constant length).
    #[inline(always)]
    pub(crate) fn head(&self, len: usize) -> &[f64] {
        &self.buf.as_slice()[..len]
    }

    /// The same, writable.
    #[inline(always)]
    pub(crate) fn head_mut(&mut self, len: usize) -> &mut [f64] {
        &mut self.buf.as_mut_slice()[..len]
    }
}

impl<const N: usize> State for SlideState<N> {
    fn as_slice(&self) -> &[f64] {
        let n = self.len();
        self.head(n)
    }
    fn as_mut_slice(&mut self) -> &mut [f64] {
        let n = self.len();
        self.head_mut(n)
    }
}

/// The ball's terms in the chain's equations (a point mass at r_N + ζ n on the last segment):
/// the Jacobian rows n·∂p/∂θ_k and e·∂p/∂θ_k, and n·(G − a_b), e·(G − a_b), where a_b is the
/// ball's acceleration at Θ̈ = 0, ζ̈ = 0 (relative to the clamp) and G = g − r̈₀.
struct BallTerms<const N: usize> {
    nk: [f64; N],
    tk: [f64; N],
    qn: f64,
    qt: f64,
}

/// In-place square-root-free Cholesky factorisation A = L D Lᵀ of the block [first, N) of a
/// symmetric matrix: the lower triangle is read; the unit lower factor L overwrites it below
/// the diagonal and 1/D_jj overwrites the diagonal. Returns `false` when the block is not
/// positive definite (a pivot D_jj ≤ 0 or non-finite).
#[inline(always)]
pub(crate) fn cholesky_in_place<const N: usize>(a: &mut SMatrix<f64, N, N>, first: usize) -> bool {
    if first == 1 { ldlt::<N, 1>(a) } else { ldlt::<N, 0>(a) }
}

/// [`cholesky_in_place`] with the first index a constant (the loops unroll).
#[inline(always)]
fn ldlt<const N: usize, const F: usize>(a: &mut SMatrix<f64, N, N>) -> bool {
    let first = F;
    let mut d = [0.0; N];
    for j in first..N {
        let mut dj = a[(j, j)];
        for k in first..j {
            dj -= a[(j, k)] * a[(j, k)] * d[k];
        }
        if !(dj > 0.0 && dj.is_finite()) {
            return false;
        }
        d[j] = dj;
        let inv = 1.0 / dj;
        a[(j, j)] = inv;
        for i in j + 1..N {
            let mut s = a[(i, j)];
            for k in first..j {
                s -= a[(i, k)] * a[(j, k)] * d[k];
            }
            a[(i, j)] = s * inv;
        }
    }
    true
}

/// Solves L D Lᵀ x = b on the block [first, N) with the factor of [`cholesky_in_place`]; `b` is
/// overwritten by x.
#[inline(always)]
pub(crate) fn cholesky_solve<const N: usize>(
    l: &SMatrix<f64, N, N>,
    b: &mut [f64; N],
    first: usize,
) {
    if first == 1 { ldlt_solve::<N, 1>(l, b) } else { ldlt_solve::<N, 0>(l, b) }
}

/// [`cholesky_solve`] with the first index a constant.
#[inline(always)]
fn ldlt_solve<const N: usize, const F: usize>(l: &SMatrix<f64, N, N>, b: &mut [f64; N]) {
    let first = F;
    for i in first..N {
        let mut s = b[i];
        for k in first..i {
            s -= l[(i, k)] * b[k];
        }
        b[i] = s;
    }
    for i in (first..N).rev() {
        let mut s = b[i] * l[(i, i)];
        for k in i + 1..N {
            s -= l[(k, i)] * b[k];
        }
        b[i] = s;
    }
}

/// Energies of a chain state, in the inertial frame (J).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Energy {
    /// Kinetic energy of the stick and, when attached, the ball.
    pub kinetic: f64,
    /// Spring energy ½ k Σ κᵢ Δᵢ².
    pub spring: f64,
    /// Gravitational energy of the stick and, when attached, the ball (zero at y = 0).
    pub gravity: f64,
    /// The Rayleigh function F = ½ c Σ κᵢ Δ̇ᵢ² (W); dE/dt = −2F on a fixed base.
    pub rayleigh: f64,
}

impl Energy {
    /// T + V_s + V_g.
    pub fn total(&self) -> f64 {
        self.kinetic + self.spring + self.gravity
    }
}

/// What one evaluation of the equations of motion produced besides the derivative.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation<const N: usize> {
    /// All N angular accelerations (for P the first is φ̈).
    pub acc: [f64; N],
    /// F·n, the cup's push on the ball along the cup axis (N): the base's reaction while the
    /// ball is seated; 0 when it slides or flies.
    pub normal_force: f64,
    /// The wall's push on the ball along the stick's direction e(θ_N) (N), either sign, while
    /// the ball is in the cup (seated: with the flat face it is the grip that keeps the ball
    /// from sliding off); 0 when it flies.
    pub wall_force: f64,
    /// ζ̈ (m/s²), the ball's acceleration along the cup axis relative to the cup while it
    /// slides; 0 otherwise.
    pub zeta_ddot: f64,
    /// Whether the mass matrix was positive definite (else `acc` is NaN).
    pub ok: bool,
    /// cos θ_j of all N angles at the state (for reuse: the tip, the cup frame).
    pub cos: [f64; N],
    /// sin θ_j of all N angles.
    pub sin: [f64; N],
}

/// The equations of motion for N segments with precomputed coefficients.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain<const N: usize> {
    spec: ChainSpec,
    first: usize,
    h: f64,
    k: f64,
    c: f64,
    kappa1: f64,
    /// The clamp block's damper (0 for a rigid clamp).
    cb: f64,
    g: f64,
    /// h² a_jk: index 0 without the ball (flying), 1 with it (attached).
    ah2: [SMatrix<f64, N, N>; 2],
    /// h s_j, likewise.
    hs: [[f64; N]; 2],
    /// σ·M for F·n = σM(...), the cup face sign times the ball mass.
    sigma_m: f64,
    sigma: f64,
    /// The bodies of the recursive (articulated-body) evaluation: segment mass, distance of
    /// its centre of mass from its proximal joint, centroidal inertia (rods: μh, h/2, μh³/12;
    /// lumped: the node's mass at the distal end, no inertia).
    body: [Body; N],
    /// The ball's mass M (at the tip while attached).
    ball: f64,
    /// ζ of the seated ball: its centre's distance from the tip node along n (the ball radius;
    /// 0, the paper's point ball, by default).
    offset: f64,
    /// The springs' rest angles θ̄ⱼ (rad; all 0 for a straight stick).
    rest: [f64; N],
    /// Solve for the accelerations by the O(N) recursion instead of the dense mass matrix
    /// (from [`RECURSIVE_FROM`] segments on).
    recursive: bool,
}

/// The number of segments from which [`Chain`] solves for the accelerations by the O(N)
/// articulated-body recursion rather than by the dense LDLᵀ of the mass matrix (O(N³)). Below
/// it the dense path is as fast (measured: `docs/thrower-flex.md`, "Stiff integration") and
/// keeps the bits of the paper's N = 3 runs.
pub const RECURSIVE_FROM: usize = 8;

/// One rigid segment of the recursion: mass (kg), centre-of-mass offset from the proximal
/// joint along the segment (m), centroidal moment of inertia (kg·m²).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Body {
    m: f64,
    c: f64,
    ic: f64,
}

impl<const N: usize> Chain<N> {
    /// Precomputes the coefficients of `spec` (whose segment count must be N) with the cup on
    /// `face`.
    pub fn new(spec: &ChainSpec, face: CupFace) -> Result<Self, FlexError> {
        if spec.n() != N {
            return Err(FlexError::InvalidSegments {
                segments: spec.n(),
                reason: "the fixed-size chain is built for another N",
            });
        }
        spec.stick.validate()?;
        let h = spec.h();
        let mut ah2 = [SMatrix::<f64, N, N>::zeros(); 2];
        let mut hs = [[0.0; N]; 2];
        for (w, with_ball) in [false, true].into_iter().enumerate() {
            for j in 0..N {
                hs[w][j] = h * spec.s(j, with_ball);
                for k in 0..N {
                    ah2[w][(j, k)] = h * h * spec.a(j, k, with_ball);
                }
            }
        }
        let sigma = face.sign();
        let mh = spec.stick.mu * h;
        let body = std::array::from_fn(|j| match spec.stick.mass_model {
            MassModel::Rods => Body { m: mh, c: 0.5 * h, ic: mh * h * h / 12.0 },
            MassModel::Lumped => Body { m: if j + 1 == N { 0.5 * mh } else { mh }, c: h, ic: 0.0 },
        });
        Ok(Self {
            rest: std::array::from_fn(|j| spec.stick.rest_angle(j)),
            body,
            ball: spec.ball_mass,
            offset: 0.0,
            recursive: N >= RECURSIVE_FROM,
            spec: *spec,
            first: spec.first(),
            h,
            k: spec.k(),
            c: spec.c,
            kappa1: spec.stick.clamp_spring_factor(),
            cb: spec.stick.clamp_damping(),
            g: spec.gravity,
            ah2,
            hs,
            sigma_m: sigma * spec.ball_mass,
            sigma,
        })
    }

    /// The specification it was built from.
    pub fn spec(&self) -> &ChainSpec {
        &self.spec
    }

    /// The same chain with the seated ball's centre `offset` (m, finite, ≥ 0) along the cup
    /// axis from the tip node: a ball of that radius on the cup's base (ours). `attached` in
    /// [`Chain::rhs`], [`Chain::evaluate`] and [`Chain::energy`] then means
    /// [`BallMode::Seated`] at this ζ; 0 (the default) is the paper's point ball at the tip.
    pub fn with_ball_offset(mut self, offset: f64) -> Result<Self, FlexError> {
        crate::params::non_negative("ball offset", offset)?;
        self.offset = offset;
        Ok(self)
    }

    /// The seated ball's ζ ([`Chain::with_ball_offset`]).
    pub fn ball_offset(&self) -> f64 {
        self.offset
    }

    /// The ball mode `attached` stands for: seated at the ball offset, or free.
    #[inline(always)]
    pub fn attached_mode(&self, attached: bool) -> BallMode {
        if attached { BallMode::Seated { zeta: self.offset } } else { BallMode::Free }
    }

    /// Index of the first free segment.
    pub fn first(&self) -> usize {
        self.first
    }

    /// The integrated state's dimension: 2(N − first).
    pub fn state_dim(&self) -> usize {
        2 * (N - self.first)
    }

    /// Cosines and sines of all N angles (the imposed one from the clamp).
    #[inline(always)]
    fn trig(&self, base: &BaseState, th: &[f64; N]) -> ([f64; N], [f64; N]) {
        if self.first == 1 {
            Self::trig_with::<1>(base, th)
        } else {
            Self::trig_with::<0>(base, th)
        }
    }

    /// [`Chain::trig`] with the first free segment a constant.
    #[inline(always)]
    fn trig_with<const F: usize>(base: &BaseState, th: &[f64; N]) -> ([f64; N], [f64; N]) {
        let (mut sn, mut cs) = sin_cos_from::<N, F>(th);
        for j in 0..F.min(N) {
            cs[j] = base.cos_phi;
            sn[j] = base.sin_phi;
        }
        (cs, sn)
    }

    /// The accelerations and the contact forces at one state.
    #[inline(always)]
    fn evaluate_full(
        &self,
        base: &BaseState,
        th: &[f64; N],
        om: &[f64; N],
        cs: &[f64; N],
        sn: &[f64; N],
        mode: BallMode,
    ) -> Evaluation<N> {
        if self.first == 1 {
            self.evaluate_with::<1>(base, th, om, cs, sn, mode)
        } else {
            self.evaluate_with::<0>(base, th, om, cs, sn, mode)
        }
    }

    /// [`Chain::evaluate_full`] with the first free segment a constant (the loops unroll). The
    /// flying ball and the point ball seated at the tip (ζ = 0, the paper's) take the original
    /// path, whose bits the paper's runs keep; a seated ball off the tip and a sliding one the
    /// general path of [`Chain::evaluate_ball`].
    #[inline(always)]
    fn evaluate_with<const F: usize>(
        &self,
        base: &BaseState,
        th: &[f64; N],
        om: &[f64; N],
        cs: &[f64; N],
        sn: &[f64; N],
        mode: BallMode,
    ) -> Evaluation<N> {
        let attached = match mode {
            BallMode::Free => false,
            BallMode::Seated { zeta: 0.0 } => true,
            BallMode::Seated { .. } | BallMode::Sliding { .. } => {
                return self.evaluate_ball::<F>(base, th, om, cs, sn, mode);
            }
        };
        let w = usize::from(attached);
        // G = g − r̈₀, with g = (0, −g).
        let gx = -base.a[0];
        let gy = -self.g - base.a[1];
        let (acc, ok) = if self.recursive {
            self.accelerations_recursive::<F>(base, th, om, cs, sn, attached, [gx, gy])
        } else {
            self.accelerations_dense::<F>(base, th, om, cs, sn, w, [gx, gy])
        };
        let (normal_force, wall_force) = if attached {
            // F·n = σM [(r̈₀ − g)·e⊥_N + h Σ_k (θ̈_k cos(θ_k − θ_N) − θ̇_k² sin(θ_k − θ_N))];
            // F·e = M [(r̈₀ − g)·e_N + h Σ_k (−θ̈_k sin(θ_k − θ_N) − θ̇_k² cos(θ_k − θ_N))].
            let (cn, sn_n) = (cs[N - 1], sn[N - 1]);
            let mut sum = 0.0;
            let mut tsum = 0.0;
            for k in 0..N {
                let ckn = cs[k] * cn + sn[k] * sn_n;
                let skn = sn[k] * cn - cs[k] * sn_n;
                sum += acc[k] * ckn - (om[k] * om[k]) * skn;
                tsum -= acc[k] * skn + (om[k] * om[k]) * ckn;
            }
            (
                self.sigma_m * ((gx * sn_n - gy * cn) + self.h * sum),
                self.ball * (self.h * tsum - (gx * cn + gy * sn_n)),
            )
        } else {
            (0.0, 0.0)
        };
        Evaluation { acc, normal_force, wall_force, zeta_ddot: 0.0, ok, cos: *cs, sin: *sn }
    }

    /// The ball's terms at ζ, ζ̇ (see [`BallTerms`]): with c_k = cos(θ_k − θ_N),
    /// s_k = sin(θ_k − θ_N), n·∂p/∂θ_k = σh c_k, e·∂p/∂θ_k = −h s_k (−σζ for k = N),
    /// n·a_b = −σh Σ θ̇_k² s_k − ζθ̇_N², e·a_b = −h Σ θ̇_k² c_k − 2σζ̇θ̇_N.
    #[inline(always)]
    fn ball_terms(
        &self,
        om: &[f64; N],
        cs: &[f64; N],
        sn: &[f64; N],
        zeta: f64,
        zeta_dot: f64,
        [gx, gy]: [f64; 2],
    ) -> BallTerms<N> {
        let (cn, snn) = (cs[N - 1], sn[N - 1]);
        let (sg, h) = (self.sigma, self.h);
        let mut nk = [0.0; N];
        let mut tk = [0.0; N];
        let (mut wc, mut ws) = (0.0, 0.0);
        for k in 0..N - 1 {
            let ckn = cs[k] * cn + sn[k] * snn;
            let skn = sn[k] * cn - cs[k] * snn;
            nk[k] = sg * h * ckn;
            tk[k] = -h * skn;
            let w2 = om[k] * om[k];
            wc += w2 * ckn;
            ws += w2 * skn;
        }
        let wn = om[N - 1];
        nk[N - 1] = sg * h;
        tk[N - 1] = -sg * zeta;
        wc += wn * wn;
        let na_b = -sg * h * ws - zeta * wn * wn;
        let ea_b = -h * wc - 2.0 * sg * zeta_dot * wn;
        let ng = sg * (cn * gy - snn * gx);
        let eg = cn * gx + snn * gy;
        BallTerms { nk, tk, qn: ng - na_b, qt: eg - ea_b }
    }

    /// The general path: the ball seated at ζ (rigid with the last segment) or sliding along
    /// the cup axis. Accelerations by the dense solve with the ball's rank-one terms or by the
    /// recursion with the ball on the last body; then the forces from
    /// M(p̈ − g) = N_b n + F_w e: N_b = −M(n·(G − a_b) − Σ n·∂p/∂θ_k θ̈_k) (seated) and
    /// ζ̈ = n·(G − a_b) − Σ n·∂p/∂θ_k θ̈_k (sliding), F_w likewise along e.
    #[inline(always)]
    fn evaluate_ball<const F: usize>(
        &self,
        base: &BaseState,
        th: &[f64; N],
        om: &[f64; N],
        cs: &[f64; N],
        sn: &[f64; N],
        mode: BallMode,
    ) -> Evaluation<N> {
        let (zeta, zeta_dot, seated) = match mode {
            BallMode::Seated { zeta } => (zeta, 0.0, true),
            BallMode::Sliding { zeta, zeta_dot } => (zeta, zeta_dot, false),
            BallMode::Free => (0.0, 0.0, false),
        };
        let gx = -base.a[0];
        let gy = -self.g - base.a[1];
        let bt = self.ball_terms(om, cs, sn, zeta, zeta_dot, [gx, gy]);
        let (acc, ok) = if self.recursive {
            self.accelerations_recursive_ball::<F>(
                base,
                th,
                om,
                cs,
                sn,
                (zeta, zeta_dot, seated),
                [gx, gy],
            )
        } else {
            self.accelerations_dense_ball::<F>(base, th, om, cs, sn, &bt, seated, [gx, gy])
        };
        let (mut na, mut ta) = (0.0, 0.0);
        for k in 0..N {
            na += bt.nk[k] * acc[k];
            ta += bt.tk[k] * acc[k];
        }
        let rel = bt.qn - na;
        let wall_force = -self.ball * (bt.qt - ta);
        let (normal_force, zeta_ddot) = if seated { (-self.ball * rel, 0.0) } else { (0.0, rel) };
        Evaluation { acc, normal_force, wall_force, zeta_ddot, ok, cos: *cs, sin: *sn }
    }

    /// The accelerations with the ball's terms from the dense mass matrix: the stick's
    /// A_s Θ̈ = b_s plus, seated, M(n̂ n̂ᵀ + t̂ t̂ᵀ) on the left and M(n̂ q_n + t̂ q_t) on the
    /// right (n̂_k = n·∂p/∂θ_k, t̂_k = e·∂p/∂θ_k, q = (G − a_b)·), sliding only the tangential
    /// pair (ζ̈ eliminated: the ball on its frictionless guide resists only along e).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn accelerations_dense_ball<const F: usize>(
        &self,
        base: &BaseState,
        th: &[f64; N],
        om: &[f64; N],
        cs: &[f64; N],
        sn: &[f64; N],
        bt: &BallTerms<N>,
        seated: bool,
        [gx, gy]: [f64; 2],
    ) -> ([f64; N], bool) {
        let ah2 = &self.ah2[0];
        let hs = &self.hs[0];
        let m = self.ball;
        let sw = if seated { 1.0 } else { 0.0 };
        let (nk, tk) = (&bt.nk, &bt.tk);
        let mut a = SMatrix::<f64, N, N>::zeros();
        let mut rhs = [0.0; N];
        for j in F..N {
            let mut cen = 0.0;
            for k in 0..N {
                if k != j {
                    let s_jk = sn[j] * cs[k] - cs[j] * sn[k];
                    cen += ah2[(j, k)] * s_jk * (om[k] * om[k]);
                }
            }
            let grav = hs[j] * (cs[j] * gy - sn[j] * gx);
            let (spring, damp) = self.joint_terms(base, th, om, j);
            rhs[j] = grav - cen - spring - damp + m * (tk[j] * bt.qt + sw * nk[j] * bt.qn);
            for k in F..j {
                a[(j, k)] = ah2[(j, k)] * (cs[j] * cs[k] + sn[j] * sn[k])
                    + m * (tk[j] * tk[k] + sw * nk[j] * nk[k]);
            }
            a[(j, j)] = ah2[(j, j)] + m * (tk[j] * tk[j] + sw * nk[j] * nk[j]);
        }
        let mut acc = rhs;
        if F == 1 {
            for j in 1..N {
                let a_j0 = ah2[(j, 0)] * (cs[j] * cs[0] + sn[j] * sn[0])
                    + m * (tk[j] * tk[0] + sw * nk[j] * nk[0]);
                acc[j] -= a_j0 * base.phi_ddot;
            }
            acc[0] = base.phi_ddot;
        }
        let ok = ldlt::<N, F>(&mut a);
        if ok {
            ldlt_solve::<N, F>(&a, &mut acc);
        } else {
            for v in acc.iter_mut().skip(F) {
                *v = f64::NAN;
            }
        }
        (acc, ok)
    }

    /// The spring and the damper terms of segment j (N·m): k(κ_j Δ_j − Δ_{j+1}) and
    /// c(κ_j Δ̇_j − Δ̇_{j+1}) (plus the clamp block's damper on segment 0); the torque on the
    /// segment is minus their sum.
    #[inline(always)]
    fn joint_terms(&self, base: &BaseState, th: &[f64; N], om: &[f64; N], j: usize) -> (f64, f64) {
        let (prev_th, prev_om, kap) = if j == 0 {
            (base.phi, base.phi_dot, self.kappa1)
        } else {
            (th[j - 1], om[j - 1], 1.0)
        };
        let (next_d, next_dd) = if j + 1 < N {
            (th[j + 1] - th[j] - self.rest[j + 1], om[j + 1] - om[j])
        } else {
            (0.0, 0.0)
        };
        let spring = self.k * (kap * (th[j] - prev_th - self.rest[j]) - next_d);
        let mut damp = self.c * (kap * (om[j] - prev_om) - next_dd);
        if j == 0 && self.cb != 0.0 {
            damp += self.cb * (om[0] - prev_om);
        }
        (spring, damp)
    }

    /// The accelerations from the dense mass matrix: A(Θ) Φ̇ = b by LDLᵀ (O(N³)).
    #[inline(always)]
    fn accelerations_dense<const F: usize>(
        &self,
        base: &BaseState,
        th: &[f64; N],
        om: &[f64; N],
        cs: &[f64; N],
        sn: &[f64; N],
        w: usize,
        [gx, gy]: [f64; 2],
    ) -> ([f64; N], bool) {
        let ah2 = &self.ah2[w];
        let hs = &self.hs[w];
        let first = F;
        let mut a = SMatrix::<f64, N, N>::zeros();
        let mut rhs = [0.0; N];
        for j in first..N {
            let mut cen = 0.0;
            for k in 0..N {
                if k != j {
                    let s_jk = sn[j] * cs[k] - cs[j] * sn[k];
                    cen += ah2[(j, k)] * s_jk * (om[k] * om[k]);
                }
            }
            let grav = hs[j] * (cs[j] * gy - sn[j] * gx);
            let (spring, damp) = self.joint_terms(base, th, om, j);
            rhs[j] = grav - cen - spring - damp;
            for k in first..j {
                a[(j, k)] = ah2[(j, k)] * (cs[j] * cs[k] + sn[j] * sn[k]);
            }
            a[(j, j)] = ah2[(j, j)];
        }
        let mut acc = rhs;
        if first == 1 {
            // θ̈₁ = φ̈ is known: its column moves to the right-hand side.
            for j in 1..N {
                acc[j] -= ah2[(j, 0)] * (cs[j] * cs[0] + sn[j] * sn[0]) * base.phi_ddot;
            }
            acc[0] = base.phi_ddot;
        }
        let ok = ldlt::<N, F>(&mut a);
        if ok {
            ldlt_solve::<N, F>(&a, &mut acc);
        } else {
            for v in acc.iter_mut().skip(first) {
                *v = f64::NAN;
            }
        }
        (acc, ok)
    }

    /// The accelerations by the articulated-body recursion for a planar chain of pinned rigid
    /// segments (O(N); Featherstone's algorithm reduced to point joints in the plane), in the
    /// clamp's translating frame, where the clamp point does not accelerate and gravity is
    /// G = g − r̈₀.
    ///
    /// Tip to clamp, the rest of the chain beyond the proximal joint of segment j answers an
    /// acceleration a of that joint with the force F = Î_j a + f̂_j (2×2 symmetric Î, 2-vector
    /// f̂; beyond the tip: the attached ball, Î = M·1, f̂ = −M·G, or nothing). With e = (cos θ,
    /// sin θ), e⊥ = (−sin θ, cos θ), the segment's angular acceleration is
    /// α = (u − v·a)/D with v = m c e⊥ + h Î e⊥, D = I_c + m c² + h² e⊥·Î e⊥ and
    /// u = τ + m c e⊥·G + h² ω² e⊥·Î e − h e⊥·f̂, and
    /// Î_j = m·1 + Î − v vᵀ/D, f̂_j = v u/D − m c ω² e − m G − h ω² Î e + f̂. Clamp to tip,
    /// a₀ = 0 (or, for P, the imposed segment's tip acceleration) gives every α in turn.
    /// Equal to the dense solve to rounding (`tests` below), with the same mass matrix.
    #[inline(always)]
    fn accelerations_recursive<const F: usize>(
        &self,
        base: &BaseState,
        th: &[f64; N],
        om: &[f64; N],
        cs: &[f64; N],
        sn: &[f64; N],
        attached: bool,
        g: [f64; 2],
    ) -> ([f64; N], bool) {
        let h = self.h;
        // Î as (xx, xy, yy); f̂.
        let (mut ixx, mut ixy, mut iyy, mut fx, mut fy) = if attached {
            let m = self.ball;
            (m, 0.0, m, -m * g[0], -m * g[1])
        } else {
            (0.0, 0.0, 0.0, 0.0, 0.0)
        };
        let mut vx = [0.0; N];
        let mut vy = [0.0; N];
        let mut uu = [0.0; N];
        let mut dd = [0.0; N];
        let mut ok = true;
        for j in (F..N).rev() {
            let b = self.body[j];
            let (ex, ey) = (cs[j], sn[j]);
            let (px, py) = (-ey, ex);
            // Î e and Î e⊥.
            let (iex, iey) = (ixx * ex + ixy * ey, ixy * ex + iyy * ey);
            let (ipx, ipy) = (ixx * px + ixy * py, ixy * px + iyy * py);
            let mc = b.m * b.c;
            let d = b.ic + mc * b.c + h * h * (px * ipx + py * ipy);
            let v = (mc * px + h * ipx, mc * py + h * ipy);
            let w2 = om[j] * om[j];
            let (spring, damp) = self.joint_terms(base, th, om, j);
            let u =
                -spring - damp + mc * (px * g[0] + py * g[1]) + h * h * w2 * (px * iex + py * iey)
                    - h * (px * fx + py * fy);
            ok &= d > 0.0 && d.is_finite();
            let inv = 1.0 / d;
            let k = u * inv;
            fx += v.0 * k - mc * w2 * ex - b.m * g[0] - h * w2 * iex;
            fy += v.1 * k - mc * w2 * ey - b.m * g[1] - h * w2 * iey;
            ixx = b.m + ixx - v.0 * v.0 * inv;
            ixy -= v.0 * v.1 * inv;
            iyy = b.m + iyy - v.1 * v.1 * inv;
            vx[j] = v.0;
            vy[j] = v.1;
            uu[j] = u;
            dd[j] = d;
        }
        let mut acc = [0.0; N];
        // The acceleration of segment F's proximal joint.
        let (mut ax, mut ay) = (0.0, 0.0);
        if F == 1 {
            acc[0] = base.phi_ddot;
            let w2 = base.phi_dot * base.phi_dot;
            ax = h * (-sn[0] * base.phi_ddot - w2 * cs[0]);
            ay = h * (cs[0] * base.phi_ddot - w2 * sn[0]);
        }
        for j in F..N {
            let alpha = (uu[j] - (vx[j] * ax + vy[j] * ay)) / dd[j];
            acc[j] = alpha;
            let w2 = om[j] * om[j];
            ax += h * (-sn[j] * alpha - w2 * cs[j]);
            ay += h * (cs[j] * alpha - w2 * sn[j]);
        }
        if !ok {
            for v in acc.iter_mut().skip(F) {
                *v = f64::NAN;
            }
        }
        (acc, ok)
    }

    /// [`Chain::accelerations_recursive`] with the ball on the last body at ρ = h e + ζ n from
    /// its proximal joint (ρ⊥ = h e⊥ − σζ e), nothing beyond the tip. Seated (rigid with the
    /// body): D = I_c + m c² + M(h² + ζ²), v = m c e⊥ + M ρ⊥, u = τ + v·G,
    /// Î = (m + M)·1 − v vᵀ/D, f̂ = v u/D − m c ω² e − M ω² ρ − (m + M) G. Sliding (the ball
    /// pushes only along e): D = I_c + m c² + M ζ², v = m c e⊥ − σζM e,
    /// u = τ + v·G − σζM h ω² − 2Mζωζ̇, Î = m·1 + M e eᵀ − v vᵀ/D,
    /// f̂ = v u/D − m c ω² e − m G − M e (h ω² + 2σωζ̇ + e·G). The segments inside are
    /// unchanged. Equal to [`Chain::accelerations_dense_ball`] to rounding (`tests` below).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn accelerations_recursive_ball<const F: usize>(
        &self,
        base: &BaseState,
        th: &[f64; N],
        om: &[f64; N],
        cs: &[f64; N],
        sn: &[f64; N],
        (zeta, zeta_dot, seated): (f64, f64, bool),
        g: [f64; 2],
    ) -> ([f64; N], bool) {
        let h = self.h;
        let mb = self.ball;
        let sz = self.sigma * zeta;
        let mut vx = [0.0; N];
        let mut vy = [0.0; N];
        let mut uu = [0.0; N];
        let mut dd = [0.0; N];
        // The last body with the ball.
        let (mut ixx, mut ixy, mut iyy, mut fx, mut fy);
        let mut ok;
        {
            let j = N - 1;
            let b = self.body[j];
            let (ex, ey) = (cs[j], sn[j]);
            let (px, py) = (-ey, ex);
            let mc = b.m * b.c;
            let w = om[j];
            let w2 = w * w;
            let (spring, damp) = self.joint_terms(base, th, om, j);
            let (d, v, u);
            if seated {
                let (rx, ry) = (h * ex + sz * px, h * ey + sz * py);
                let (rpx, rpy) = (h * px - sz * ex, h * py - sz * ey);
                d = b.ic + mc * b.c + mb * (h * h + zeta * zeta);
                v = (mc * px + mb * rpx, mc * py + mb * rpy);
                u = -spring - damp + (v.0 * g[0] + v.1 * g[1]);
                ok = d > 0.0 && d.is_finite();
                let inv = 1.0 / d;
                let k = u * inv;
                let mt = b.m + mb;
                fx = v.0 * k - mc * w2 * ex - mb * w2 * rx - mt * g[0];
                fy = v.1 * k - mc * w2 * ey - mb * w2 * ry - mt * g[1];
                ixx = mt - v.0 * v.0 * inv;
                ixy = -v.0 * v.1 * inv;
                iyy = mt - v.1 * v.1 * inv;
            } else {
                d = b.ic + mc * b.c + mb * zeta * zeta;
                v = (mc * px - sz * mb * ex, mc * py - sz * mb * ey);
                u = -spring - damp + (v.0 * g[0] + v.1 * g[1])
                    - sz * mb * h * w2
                    - 2.0 * mb * zeta * w * zeta_dot;
                ok = d > 0.0 && d.is_finite();
                let inv = 1.0 / d;
                let k = u * inv;
                let tang = h * w2 + 2.0 * self.sigma * w * zeta_dot + (ex * g[0] + ey * g[1]);
                fx = v.0 * k - mc * w2 * ex - b.m * g[0] - mb * ex * tang;
                fy = v.1 * k - mc * w2 * ey - b.m * g[1] - mb * ey * tang;
                ixx = b.m + mb * ex * ex - v.0 * v.0 * inv;
                ixy = mb * ex * ey - v.0 * v.1 * inv;
                iyy = b.m + mb * ey * ey - v.1 * v.1 * inv;
            }
            vx[j] = v.0;
            vy[j] = v.1;
            uu[j] = u;
            dd[j] = d;
        }
        for j in (F..N - 1).rev() {
            let b = self.body[j];
            let (ex, ey) = (cs[j], sn[j]);
            let (px, py) = (-ey, ex);
            let (iex, iey) = (ixx * ex + ixy * ey, ixy * ex + iyy * ey);
            let (ipx, ipy) = (ixx * px + ixy * py, ixy * px + iyy * py);
            let mc = b.m * b.c;
            let d = b.ic + mc * b.c + h * h * (px * ipx + py * ipy);
            let v = (mc * px + h * ipx, mc * py + h * ipy);
            let w2 = om[j] * om[j];
            let (spring, damp) = self.joint_terms(base, th, om, j);
            let u =
                -spring - damp + mc * (px * g[0] + py * g[1]) + h * h * w2 * (px * iex + py * iey)
                    - h * (px * fx + py * fy);
            ok &= d > 0.0 && d.is_finite();
            let inv = 1.0 / d;
            let k = u * inv;
            fx += v.0 * k - mc * w2 * ex - b.m * g[0] - h * w2 * iex;
            fy += v.1 * k - mc * w2 * ey - b.m * g[1] - h * w2 * iey;
            ixx = b.m + ixx - v.0 * v.0 * inv;
            ixy -= v.0 * v.1 * inv;
            iyy = b.m + iyy - v.1 * v.1 * inv;
            vx[j] = v.0;
            vy[j] = v.1;
            uu[j] = u;
            dd[j] = d;
        }
        let _ = (ixx, ixy, iyy, fx, fy);
        let mut acc = [0.0; N];
        let (mut ax, mut ay) = (0.0, 0.0);
        if F == 1 {
            acc[0] = base.phi_ddot;
            let w2 = base.phi_dot * base.phi_dot;
            ax = h * (-sn[0] * base.phi_ddot - w2 * cs[0]);
            ay = h * (cs[0] * base.phi_ddot - w2 * sn[0]);
        }
        for j in F..N {
            let alpha = (uu[j] - (vx[j] * ax + vy[j] * ay)) / dd[j];
            acc[j] = alpha;
            let w2 = om[j] * om[j];
            ax += h * (-sn[j] * alpha - w2 * cs[j]);
            ay += h * (cs[j] * alpha - w2 * sn[j]);
        }
        if !ok {
            for v in acc.iter_mut().skip(F) {
                *v = f64::NAN;
            }
        }
        (acc, ok)
    }

    /// Evaluates the equations of motion at `y` with the clamp in `base`: writes ẏ into `dy`
    /// and returns the accelerations and F·n. `attached`: the ball seated in the cup at the
    /// ball offset ([`Chain::with_ball_offset`]), or flying.
    #[inline(always)]
    pub fn rhs(
        &self,
        base: &BaseState,
        y: &ChainState<N>,
        dy: &mut ChainState<N>,
        attached: bool,
    ) -> Evaluation<N> {
        let (th, om) = y.full(base);
        let (cs, sn) = self.trig(base, &th);
        let e = self.evaluate_full(base, &th, &om, &cs, &sn, self.attached_mode(attached));
        for j in self.first..N {
            dy.set_theta(j, om[j]);
            dy.set_omega(j, e.acc[j]);
        }
        e
    }

    /// Accelerations and F·n without writing a derivative (`attached` as in [`Chain::rhs`]).
    pub fn evaluate(&self, base: &BaseState, y: &ChainState<N>, attached: bool) -> Evaluation<N> {
        self.evaluate_mode(base, y, self.attached_mode(attached))
    }

    /// Accelerations and the cup's forces with the ball in any [`BallMode`] (ours: the cup with
    /// walls). `Sliding` gives ζ̈ in [`Evaluation::zeta_ddot`].
    pub fn evaluate_mode(
        &self,
        base: &BaseState,
        y: &ChainState<N>,
        mode: BallMode,
    ) -> Evaluation<N> {
        let (th, om) = y.full(base);
        let (cs, sn) = self.trig(base, &th);
        self.evaluate_full(base, &th, &om, &cs, &sn, mode)
    }

    /// The equations of motion while the ball slides along the cup axis: writes the derivative
    /// of `y` (angles, ζ, and their rates) into `dy` and returns the evaluation (ζ̈ in
    /// [`Evaluation::zeta_ddot`], the wall's force in [`Evaluation::wall_force`]).
    #[inline(always)]
    pub fn rhs_sliding(
        &self,
        base: &BaseState,
        y: &SlideState<N>,
        dy: &mut SlideState<N>,
    ) -> Evaluation<N> {
        let (th, om) = y.full(base);
        let (cs, sn) = self.trig(base, &th);
        let mode = BallMode::Sliding { zeta: y.zeta(), zeta_dot: y.zeta_dot() };
        let e = self.evaluate_full(base, &th, &om, &cs, &sn, mode);
        let first = self.first;
        let m = N - first;
        let d = dy.buf.as_mut_slice();
        for j in first..N {
            d[j - first] = om[j];
            d[m + 1 + j - first] = e.acc[j];
        }
        d[m] = y.zeta_dot();
        d[2 * m + 1] = e.zeta_ddot;
        e
    }

    /// Whether [`Chain::jacobian`] covers the ball mode `attached` stands for: the flying ball
    /// and the point ball seated at the tip (the paper's flat face); a ball seated off the tip
    /// ([`Chain::with_ball_offset`] > 0) is not covered (its integrator falls back to finite
    /// differences).
    pub fn has_analytic_jacobian(&self, attached: bool) -> bool {
        !attached || self.offset == 0.0
    }

    /// The Jacobian ∂ẏ/∂y of [`Chain::rhs`] at `y` (ours), written column-major into `jac`
    /// (n×n with n = [`Chain::state_dim`], entry (i, k) at `k * n + i`, state order as the
    /// integrator sees it: the free angles, then the free rates). The upper rows are
    /// ∂Θ̇/∂(Θ, Φ) = (0 I); the lower rows are ∂Φ̇/∂(Θ, Φ) = −A⁻¹ ∂r/∂(Θ, Φ), the derivative of
    /// the inverse dynamics r(Θ, Φ, Θ̈) = A(Θ) Θ̈ − b(Θ, Φ, t) at Θ̈ = Φ̇(Θ, Φ):
    ///
    /// ∂r_j/∂θ_k = h²a_jk (sin(θ_j − θ_k) θ̈_k − cos(θ_j − θ_k) θ̇_k²) (k ≠ j),
    /// ∂r_j/∂θ_j = −Σ_{k≠j} (the same) + h s_j e(θ_j)·G, ∂r_j/∂θ̇_k = 2h²a_jk sin(θ_j − θ_k) θ̇_k,
    ///
    /// plus the springs' and dampers' tridiagonal k(κ_j + 1, −κ_j, −1), c(…), with A⁻¹ applied
    /// column by column through the articulated-body recursion (O(N) a column, O(N²) in all,
    /// against 2(N − F) right-hand sides of O(N) for finite differences). Returns `false`
    /// (leaving `jac` unspecified) when the mode is not covered
    /// ([`Chain::has_analytic_jacobian`]), `jac` is shorter than n², or the mass matrix is not
    /// positive definite at `y`.
    pub fn jacobian(
        &self,
        base: &BaseState,
        y: &ChainState<N>,
        attached: bool,
        jac: &mut [f64],
    ) -> bool {
        let first = self.first;
        let m = N - first;
        let n = 2 * m;
        if !self.has_analytic_jacobian(attached) || jac.len() < n * n {
            return false;
        }
        let (th, om) = y.full(base);
        let (cs, sn) = self.trig(base, &th);
        let e = self.evaluate_full(base, &th, &om, &cs, &sn, self.attached_mode(attached));
        if !e.ok {
            return false;
        }
        let acc = e.acc;
        let w = usize::from(attached);
        let (ah2, hs) = (&self.ah2[w], &self.hs[w]);
        let gx = -base.a[0];
        let gy = -self.g - base.a[1];
        let jac = &mut jac[..n * n];
        jac.fill(0.0);
        for i in 0..m {
            jac[(m + i) * n + i] = 1.0;
        }
        // −∂r/∂(Θ, Φ) into the lower rows: row m + (j − F), columns (k − F) and m + (k − F).
        let row = |j: usize| m + j - first;
        for j in first..N {
            let r = row(j);
            let mut diag = hs[j] * (sn[j] * gy + cs[j] * gx);
            for k in 0..N {
                if k == j {
                    continue;
                }
                let c_jk = cs[j] * cs[k] + sn[j] * sn[k];
                let s_jk = sn[j] * cs[k] - cs[j] * sn[k];
                let a = ah2[(j, k)];
                let t = a * (s_jk * acc[k] - c_jk * (om[k] * om[k]));
                diag -= t;
                if k >= first {
                    jac[(k - first) * n + r] = -t;
                    jac[(m + k - first) * n + r] = -2.0 * a * s_jk * om[k];
                }
            }
            let kap = if j == 0 { self.kappa1 } else { 1.0 };
            let next = if j + 1 < N { 1.0 } else { 0.0 };
            let mut damp = self.c * (kap + next);
            if j == 0 {
                damp += self.cb;
            }
            jac[(j - first) * n + r] = -(diag + self.k * (kap + next));
            jac[(m + j - first) * n + r] -= damp;
            if j > first {
                jac[(j - 1 - first) * n + r] += self.k * kap;
                jac[(m + j - 1 - first) * n + r] += self.c * kap;
            }
            if j + 1 < N {
                jac[(j + 1 - first) * n + r] += self.k;
                jac[(m + j + 1 - first) * n + r] += self.c;
            }
        }
        self.apply_inverse_mass(&cs, &sn, attached, jac, n)
    }

    /// Overwrites every column τ of the lower rows of the column-major n×n `jac` (rows
    /// m..n, m = N − F, one per free segment) with A⁻¹τ, the accelerations a generalized force
    /// τ gives the chain at rest without gravity: the articulated-body recursion of
    /// [`Chain::accelerations_recursive`] with Θ̇ = 0 and G = 0, its articulated inertias
    /// computed once for all columns. Returns `false` when a pivot D is not positive.
    fn apply_inverse_mass(
        &self,
        cs: &[f64; N],
        sn: &[f64; N],
        attached: bool,
        jac: &mut [f64],
        n: usize,
    ) -> bool {
        let first = self.first;
        let m = N - first;
        let h = self.h;
        let mut vx = [0.0; N];
        let mut vy = [0.0; N];
        let mut inv_d = [0.0; N];
        let (mut ixx, mut ixy, mut iyy) =
            if attached { (self.ball, 0.0, self.ball) } else { (0.0, 0.0, 0.0) };
        for j in (first..N).rev() {
            let b = self.body[j];
            let (px, py) = (-sn[j], cs[j]);
            let (ipx, ipy) = (ixx * px + ixy * py, ixy * px + iyy * py);
            let mc = b.m * b.c;
            let d = b.ic + mc * b.c + h * h * (px * ipx + py * ipy);
            if !(d > 0.0 && d.is_finite()) {
                return false;
            }
            let v = (mc * px + h * ipx, mc * py + h * ipy);
            let inv = 1.0 / d;
            ixx = b.m + ixx - v.0 * v.0 * inv;
            ixy -= v.0 * v.1 * inv;
            iyy = b.m + iyy - v.1 * v.1 * inv;
            vx[j] = v.0;
            vy[j] = v.1;
            inv_d[j] = inv;
        }
        // Tip to clamp: u_j = τ_j − h e⊥_j·f̂, f̂ ← f̂ + v_j u_j/D_j (f̂ = 0 beyond the tip);
        // clamp to tip: θ̈_j = (u_j − v_j·a)/D_j, a ← a + h θ̈_j e⊥_j (a = 0 at the first
        // free joint). All columns advance together, segment by segment.
        // In chunks of columns (all of them up to N = 64).
        const COLS: usize = 2 * crate::dynamic::MAX_SEGMENTS;
        let mut fx = [0.0; COLS];
        let mut fy = [0.0; COLS];
        for start in (0..n).step_by(COLS) {
            let cols = start..n.min(start + COLS);
            fx.fill(0.0);
            fy.fill(0.0);
            for j in (first..N).rev() {
                let r = m + j - first;
                let (px, py) = (-sn[j], cs[j]);
                for (i, c) in cols.clone().enumerate() {
                    let u = jac[c * n + r] - h * (px * fx[i] + py * fy[i]);
                    jac[c * n + r] = u;
                    let k = u * inv_d[j];
                    fx[i] += vx[j] * k;
                    fy[i] += vy[j] * k;
                }
            }
            let (ax, ay) = (&mut fx, &mut fy);
            ax.fill(0.0);
            ay.fill(0.0);
            for j in first..N {
                let r = m + j - first;
                let (px, py) = (-sn[j], cs[j]);
                for (i, c) in cols.clone().enumerate() {
                    let alpha = (jac[c * n + r] - (vx[j] * ax[i] + vy[j] * ay[i])) * inv_d[j];
                    jac[c * n + r] = alpha;
                    ax[i] += h * px * alpha;
                    ay[i] += h * py * alpha;
                }
            }
        }
        true
    }

    /// The ball's centre r_N + ζ n (m) and velocity ṙ_N + ζ̇ n − σζθ̇_N e_N (m/s) for the
    /// ball at ζ with rate ζ̇ on the cup axis (ζ = ζ̇ = 0: the tip's, bit for bit).
    pub fn ball_point(
        &self,
        base: &BaseState,
        y: &ChainState<N>,
        zeta: f64,
        zeta_dot: f64,
    ) -> ([f64; 2], [f64; 2]) {
        let (p, v, theta_n) = self.tip(base, y);
        if zeta == 0.0 && zeta_dot == 0.0 {
            return (p, v);
        }
        let (n, e) = self.cup_frame(theta_n);
        let (_, om) = y.full(base);
        let w = self.sigma * zeta * om[N - 1];
        (
            [p[0] + zeta * n[0], p[1] + zeta * n[1]],
            [v[0] + zeta_dot * n[0] - w * e[0], v[1] + zeta_dot * n[1] - w * e[1]],
        )
    }

    /// The cup's position r_N (m), velocity (m/s) and the last segment's angle θ_N.
    #[inline(always)]
    pub fn tip(&self, base: &BaseState, y: &ChainState<N>) -> ([f64; 2], [f64; 2], f64) {
        let (th, _) = y.full(base);
        let (cs, sn) = self.trig(base, &th);
        let (p, v) = self.tip_with_trig(base, y, &cs, &sn);
        (p, v, th[N - 1])
    }

    /// [`Chain::tip`] from the cosines and sines of all N angles (an [`Evaluation`]'s).
    #[inline(always)]
    pub fn tip_with_trig(
        &self,
        base: &BaseState,
        y: &ChainState<N>,
        cs: &[f64; N],
        sn: &[f64; N],
    ) -> ([f64; 2], [f64; 2]) {
        let (_, om) = y.full(base);
        let (mut x, mut z) = (base.r[0], base.r[1]);
        let (mut vx, mut vz) = (base.v[0], base.v[1]);
        for j in 0..N {
            x += self.h * cs[j];
            z += self.h * sn[j];
            vx -= self.h * om[j] * sn[j];
            vz += self.h * om[j] * cs[j];
        }
        ([x, z], [vx, vz])
    }

    /// The cup axis n = σ e⊥(θ_N) and the tangent e(θ_N) for a last-segment angle.
    #[inline(always)]
    pub fn cup_frame(&self, theta_n: f64) -> ([f64; 2], [f64; 2]) {
        let (s, c) = sin_cos(theta_n);
        self.cup_frame_with_trig(c, s)
    }

    /// [`Chain::cup_frame`] from cos θ_N and sin θ_N.
    #[inline(always)]
    pub fn cup_frame_with_trig(&self, c: f64, s: f64) -> ([f64; 2], [f64; 2]) {
        ([-self.sigma * s, self.sigma * c], [c, s])
    }

    /// Distance of the tip from where a rigid straight stick's tip would be,
    /// |r_N − (r₀ + L e(φ))| (m).
    pub fn tip_deflection(&self, base: &BaseState, y: &ChainState<N>) -> f64 {
        let (p, _, _) = self.tip(base, y);
        self.deflection_of(base, p)
    }

    /// The tip deflection for a tip at `p`.
    #[inline(always)]
    pub(crate) fn deflection_of(&self, base: &BaseState, p: [f64; 2]) -> f64 {
        let l = self.spec.stick.length;
        let dx = p[0] - (base.r[0] + l * base.cos_phi);
        let dz = p[1] - (base.r[1] + l * base.sin_phi);
        (dx * dx + dz * dz).sqrt()
    }

    /// Node positions r₀..r_N (m).
    pub fn nodes(&self, base: &BaseState, y: &ChainState<N>) -> Vec<[f64; 2]> {
        let (th, _) = y.full(base);
        let mut out = Vec::with_capacity(N + 1);
        let mut p = base.r;
        out.push(p);
        for &t in &th {
            p = [p[0] + self.h * t.cos(), p[1] + self.h * t.sin()];
            out.push(p);
        }
        out
    }

    /// Energies at a state, computed from the positions and velocities of the masses (not from
    /// A(Θ)): an independent check of the equations of motion.
    pub fn energy(&self, base: &BaseState, y: &ChainState<N>, attached: bool) -> Energy {
        self.energy_mode(base, y, self.attached_mode(attached))
    }

    /// [`Chain::energy`] with the ball in any [`BallMode`]: at r_N + ζ n with velocity
    /// ṙ_N + ζ̇ n − σζθ̇_N e_N (seated: ζ̇ = 0), or not counted when free.
    pub fn energy_mode(&self, base: &BaseState, y: &ChainState<N>, mode: BallMode) -> Energy {
        let (th, om) = y.full(base);
        let spec = &self.spec;
        let mu = spec.stick.mu;
        let h = self.h;
        let mut node = base.r;
        let mut vnode = base.v;
        let (mut kin, mut pot_g, mut spring, mut ray) = (0.0, 0.0, 0.0, 0.0);
        for j in 0..N {
            let (s, c) = th[j].sin_cos();
            let e_perp = [-s, c];
            let (prev_th, prev_om, kap) = if j == 0 {
                (base.phi, base.phi_dot, self.kappa1)
            } else {
                (th[j - 1], om[j - 1], 1.0)
            };
            let d = th[j] - prev_th - self.rest[j];
            let dd = om[j] - prev_om;
            spring += 0.5 * self.k * kap * d * d;
            ray += 0.5 * self.c * kap * dd * dd;
            if j == 0 {
                ray += 0.5 * self.cb * dd * dd;
            }
            let next = [node[0] + h * c, node[1] + h * s];
            let vnext = [vnode[0] + h * om[j] * e_perp[0], vnode[1] + h * om[j] * e_perp[1]];
            match spec.stick.mass_model {
                MassModel::Rods => {
                    let m = mu * h;
                    let vc = [
                        vnode[0] + 0.5 * h * om[j] * e_perp[0],
                        vnode[1] + 0.5 * h * om[j] * e_perp[1],
                    ];
                    kin += 0.5 * m * (vc[0] * vc[0] + vc[1] * vc[1]);
                    kin += 0.5 * (m * h * h / 12.0) * om[j] * om[j];
                    pot_g += m * self.g * (node[1] + 0.5 * h * s);
                }
                MassModel::Lumped => {
                    let m = if j + 1 == N { 0.5 * mu * h } else { mu * h };
                    kin += 0.5 * m * (vnext[0] * vnext[0] + vnext[1] * vnext[1]);
                    pot_g += m * self.g * next[1];
                }
            }
            node = next;
            vnode = vnext;
        }
        let ball = match mode {
            BallMode::Free => None,
            BallMode::Seated { zeta } => Some((zeta, 0.0)),
            BallMode::Sliding { zeta, zeta_dot } => Some((zeta, zeta_dot)),
        };
        if let Some((zeta, zeta_dot)) = ball {
            let m = spec.ball_mass;
            let (s, c) = th[N - 1].sin_cos();
            let (n, e) = ([-self.sigma * s, self.sigma * c], [c, s]);
            let w = self.sigma * zeta * om[N - 1];
            let p = [node[0] + zeta * n[0], node[1] + zeta * n[1]];
            let v = [vnode[0] + zeta_dot * n[0] - w * e[0], vnode[1] + zeta_dot * n[1] - w * e[1]];
            kin += 0.5 * m * (v[0] * v[0] + v[1] * v[1]);
            pot_g += m * self.g * p[1];
        }
        Energy { kinetic: kin, spring, gravity: pot_g, rayleigh: ray }
    }

    /// The momentum-consistent plastic recapture (notes §2.5, corrected for variant P): the
    /// free rates after the impact of a ball with velocity `ball_v` on the cup, from
    /// (A_s + M JᵀJ) Φ⁺ = A_s Φ⁻ + M Jᵀ(ṙ_b⁻ − v_ref), J = h[e⊥(θ_first) … e⊥(θ_N)],
    /// v_ref = ṙ₀ (C, C2k) or the velocity of node 1, ṙ₀ + hφ̇ e⊥(φ) (P). A_s + M JᵀJ is the
    /// attached mass matrix. Returns the new state; the ball then moves with the cup.
    pub fn plastic_impact(
        &self,
        base: &BaseState,
        y: &ChainState<N>,
        ball_v: [f64; 2],
    ) -> Result<ChainState<N>, FlexError> {
        let (th, om) = y.full(base);
        let (cs, sn) = self.trig(base, &th);
        let first = self.first;
        let m = self.spec.ball_mass;
        let mut vref = base.v;
        if first == 1 {
            vref[0] -= self.h * base.phi_dot * base.sin_phi;
            vref[1] += self.h * base.phi_dot * base.cos_phi;
        }
        let dv = [ball_v[0] - vref[0], ball_v[1] - vref[1]];
        let mut a = SMatrix::<f64, N, N>::zeros();
        let mut rhs = [0.0; N];
        for j in first..N {
            let mut p = 0.0;
            for k in first..N {
                let cjk = cs[j] * cs[k] + sn[j] * sn[k];
                p += self.ah2[0][(j, k)] * cjk * om[k];
                if k <= j {
                    a[(j, k)] = self.ah2[1][(j, k)] * cjk;
                }
            }
            // Jᵀ row j: h e⊥(θ_j)·Δv.
            rhs[j] = p + m * self.h * (-sn[j] * dv[0] + cs[j] * dv[1]);
        }
        if !cholesky_in_place(&mut a, first) {
            return Err(FlexError::LinearAlgebra {
                reason: "mass matrix is not positive definite",
            });
        }
        cholesky_solve(&a, &mut rhs, first);
        let mut out = *y;
        for j in first..N {
            out.set_omega(j, rhs[j]);
        }
        Ok(out)
    }

    /// The momentum-consistent plastic impact of a ball with velocity `ball_v` (m/s) that
    /// comes to rest on the cup in `into` (ours: the cup with walls): seated at ζ (the base and
    /// the wall stop it), or sliding at ζ (the wall stops its tangential motion; it keeps its
    /// motion along the axis). The generalized momenta of the new coordinates are conserved:
    /// (A_s + M(n̂ n̂ᵀ + t̂ t̂ᵀ)) Φ⁺ = A_s Φ⁻ + M(n̂ n·Δv + t̂ e·Δv) seated, and
    /// (A_s + M t̂ t̂ᵀ) Φ⁺ = A_s Φ⁻ + M t̂ e·Δv sliding, with ζ̇⁺ = n·(ṙ_b⁻ − ṙ_N⁺); Δv = ṙ_b⁻ −
    /// v_ref as in [`Chain::plastic_impact`] (n̂_k = n·∂p/∂θ_k, t̂_k = e·∂p/∂θ_k at ζ). The ball
    /// seated at the tip (ζ = 0) is [`Chain::plastic_impact`] itself. Returns the new state and
    /// ζ̇⁺ (0 seated).
    pub fn plastic_impact_into(
        &self,
        base: &BaseState,
        y: &ChainState<N>,
        ball_v: [f64; 2],
        into: BallMode,
    ) -> Result<(ChainState<N>, f64), FlexError> {
        let (zeta, seated) = match into {
            BallMode::Seated { zeta: 0.0 } => {
                return Ok((self.plastic_impact(base, y, ball_v)?, 0.0));
            }
            BallMode::Seated { zeta } => (zeta, true),
            BallMode::Sliding { zeta, .. } => (zeta, false),
            BallMode::Free => return Ok((*y, 0.0)),
        };
        let (th, om) = y.full(base);
        let (cs, sn) = self.trig(base, &th);
        let first = self.first;
        let m = self.spec.ball_mass;
        let mut vref = base.v;
        if first == 1 {
            vref[0] -= self.h * base.phi_dot * base.sin_phi;
            vref[1] += self.h * base.phi_dot * base.cos_phi;
        }
        let dv = [ball_v[0] - vref[0], ball_v[1] - vref[1]];
        let (cn, snn) = (cs[N - 1], sn[N - 1]);
        let (n, e) = self.cup_frame_with_trig(cn, snn);
        let bt = self.ball_terms(&om, &cs, &sn, zeta, 0.0, [0.0, 0.0]);
        let (nk, tk) = (&bt.nk, &bt.tk);
        let ndv = n[0] * dv[0] + n[1] * dv[1];
        let edv = e[0] * dv[0] + e[1] * dv[1];
        let sw = if seated { 1.0 } else { 0.0 };
        let mut a = SMatrix::<f64, N, N>::zeros();
        let mut rhs = [0.0; N];
        for j in first..N {
            let mut p = 0.0;
            for k in first..N {
                let cjk = cs[j] * cs[k] + sn[j] * sn[k];
                p += self.ah2[0][(j, k)] * cjk * om[k];
                if k <= j {
                    a[(j, k)] =
                        self.ah2[0][(j, k)] * cjk + m * (tk[j] * tk[k] + sw * nk[j] * nk[k]);
                }
            }
            rhs[j] = p + m * (tk[j] * edv + sw * nk[j] * ndv);
        }
        if !cholesky_in_place(&mut a, first) {
            return Err(FlexError::LinearAlgebra {
                reason: "mass matrix is not positive definite",
            });
        }
        cholesky_solve(&a, &mut rhs, first);
        let mut out = *y;
        for j in first..N {
            out.set_omega(j, rhs[j]);
        }
        if seated {
            return Ok((out, 0.0));
        }
        let (_, tip_v) = self.tip_with_trig(base, &out, &cs, &sn);
        let zeta_dot = n[0] * (ball_v[0] - tip_v[0]) + n[1] * (ball_v[1] - tip_v[1]);
        Ok((out, zeta_dot))
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{DMatrix, DVector, SMatrix};

    use super::{cholesky_in_place, cholesky_solve};

    /// A deterministic SPD matrix: BᵀB + I from a fixed pseudo-random B.
    fn spd<const N: usize>(seed: u64) -> SMatrix<f64, N, N> {
        let mut s = seed;
        let b = SMatrix::<f64, N, N>::from_fn(|_, _| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        });
        b.transpose() * b + SMatrix::<f64, N, N>::identity()
    }

    fn check<const N: usize>(seed: u64) {
        let a = spd::<N>(seed);
        let rhs: [f64; N] = std::array::from_fn(|i| 1.0 + i as f64 * 0.37);
        for first in [0, 1] {
            // Ours on the block [first, N).
            let mut f = a;
            assert!(cholesky_in_place(&mut f, first));
            let mut x = rhs;
            cholesky_solve(&f, &mut x, first);
            // nalgebra's Cholesky on the same block.
            let m = N - first;
            let block = DMatrix::from_fn(m, m, |i, j| a[(i + first, j + first)]);
            let b = DVector::from_fn(m, |i, _| rhs[i + first]);
            let want = block.cholesky().expect("SPD").solve(&b);
            for i in 0..m {
                assert!(
                    (x[i + first] - want[i]).abs() <= 1e-13 * want[i].abs().max(1.0),
                    "N = {N}, first = {first}"
                );
            }
        }
        // Not positive definite: refused.
        let mut bad = a;
        bad[(N - 1, N - 1)] = -1.0;
        assert!(!cholesky_in_place(&mut bad, 0));
        let mut nan = a;
        nan[(0, 0)] = f64::NAN;
        assert!(!cholesky_in_place(&mut nan, 0));
    }

    #[test]
    fn the_ldlt_solve_is_nalgebras_cholesky_solve() {
        for seed in 0..20 {
            check::<3>(seed);
            check::<5>(seed);
            check::<8>(seed);
        }
    }

    /// The O(N) recursion and the dense LDLᵀ of the mass matrix are two derivations of the same
    /// accelerations: they agree to rounding on random states and clamp motions, for every
    /// variant, both mass models, with and without the ball and the clamp block.
    fn recursion_matches_dense<const N: usize>() {
        use crate::base::BaseState;
        use crate::model::ChainSpec;
        use crate::params::{Clamp, CupFace, MassModel, StickParams, Variant};
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64 ^ N as u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for variant in [Variant::P, Variant::C, Variant::C2k] {
            for mass_model in [MassModel::Rods, MassModel::Lumped] {
                for clamp in [Clamp::Rigid, Clamp::Block { stiffness: 40.0, damping: 0.05 }] {
                    if variant == Variant::P && clamp != Clamp::Rigid {
                        continue;
                    }
                    let stick = StickParams {
                        segments: N,
                        variant,
                        mass_model,
                        clamp,
                        ..StickParams::default()
                    };
                    let Ok(spec) = ChainSpec::new(stick, 0.0577, 9.81) else { continue };
                    let mut chain = super::Chain::<N>::new(&spec, CupFace::Forward).unwrap();
                    for _ in 0..20 {
                        let phi = next();
                        let (sp, cp) = phi.sin_cos();
                        let base = BaseState {
                            r: [next(), next()],
                            v: [next(), next()],
                            a: [30.0 * next(), 30.0 * next()],
                            phi,
                            phi_dot: 5.0 * next(),
                            phi_ddot: 50.0 * next(),
                            cos_phi: cp,
                            sin_phi: sp,
                        };
                        let th: [f64; N] =
                            std::array::from_fn(|j| phi + 0.3 * next() + 0.1 * j as f64);
                        let om: [f64; N] = std::array::from_fn(|_| 8.0 * next());
                        let y = super::ChainState::new(spec.first(), &th, &om);
                        let modes = [
                            super::BallMode::Free,
                            super::BallMode::Seated { zeta: 0.0 },
                            super::BallMode::Seated { zeta: 0.03 * (next() + 0.6) },
                            super::BallMode::Sliding {
                                zeta: 0.04 * next(),
                                zeta_dot: 2.0 * next(),
                            },
                        ];
                        for mode in modes {
                            chain.recursive = false;
                            let dense = chain.evaluate_mode(&base, &y, mode);
                            chain.recursive = true;
                            let rec = chain.evaluate_mode(&base, &y, mode);
                            assert!(dense.ok && rec.ok);
                            let scale = dense.acc.iter().fold(1.0_f64, |m, a| m.max(a.abs()));
                            for j in 0..N {
                                assert!(
                                    (dense.acc[j] - rec.acc[j]).abs() <= 1e-10 * scale,
                                    "N = {N} {variant:?} {mass_model:?} {clamp:?} {mode:?} \
                                     j = {j}: dense {} recursive {}",
                                    dense.acc[j],
                                    rec.acc[j]
                                );
                            }
                            let fscale = dense.normal_force.abs().max(1.0);
                            assert!((dense.normal_force - rec.normal_force).abs() <= 1e-9 * fscale);
                            assert!((dense.wall_force - rec.wall_force).abs() <= 1e-9 * fscale);
                            let zscale = dense.zeta_ddot.abs().max(1.0);
                            assert!((dense.zeta_ddot - rec.zeta_ddot).abs() <= 1e-9 * zscale);
                            // The general path (a ball anywhere on the axis) at ζ = 0 is the
                            // paper's point ball in the cup, derived separately.
                            if mode == (super::BallMode::Seated { zeta: 0.0 }) {
                                let (th, om) = y.full(&base);
                                let (cs, sn) = chain.trig(&base, &th);
                                for recursive in [false, true] {
                                    chain.recursive = recursive;
                                    let general = if spec.first() == 1 {
                                        chain.evaluate_ball::<1>(&base, &th, &om, &cs, &sn, mode)
                                    } else {
                                        chain.evaluate_ball::<0>(&base, &th, &om, &cs, &sn, mode)
                                    };
                                    for j in 0..N {
                                        assert!(
                                            (general.acc[j] - dense.acc[j]).abs() <= 1e-10 * scale
                                        );
                                    }
                                    let d = (general.normal_force - dense.normal_force).abs();
                                    assert!(d <= 1e-9 * fscale);
                                    let d = (general.wall_force - dense.wall_force).abs();
                                    assert!(d <= 1e-9 * fscale);
                                }
                            }
                            // Lift-off: the seated base force and the free ζ̈ at the same
                            // state have opposite signs (one unilateral constraint).
                            if let super::BallMode::Seated { zeta } = mode {
                                let free = chain.evaluate_mode(
                                    &base,
                                    &y,
                                    super::BallMode::Sliding { zeta, zeta_dot: 0.0 },
                                );
                                assert!(dense.normal_force * free.zeta_ddot <= 0.0);
                            }
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn the_recursion_matches_the_dense_solve() {
        recursion_matches_dense::<1>();
        recursion_matches_dense::<2>();
        recursion_matches_dense::<3>();
        recursion_matches_dense::<6>();
        recursion_matches_dense::<13>();
        recursion_matches_dense::<32>();
    }
}
