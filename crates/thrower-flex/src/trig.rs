//! sin and cos of one angle together, inlined into the hot path: a third of a throw's time went
//! to the platform's `sincos` call before this.
//!
//! Method (fdlibm / musl): n = round(x·2/π) by the 1.5·2⁵² trick (no libm call), the reduced
//! argument r = x − n·π/2 by a three-part Cody–Waite subtraction (π/2 split into 33-bit pieces,
//! so n·P₁ and n·P₂ are exact for |n| < 2²⁰), then fdlibm's degree-13/14 kernels on
//! |r| ≤ π/4 (`__kernel_sin`, `__kernel_cos`, without the low-order tail), and the quadrant
//! n mod 4. Plain IEEE arithmetic in a fixed order (no fused multiply-add), so the bits are the
//! same on every platform; within about 1 ulp of the correctly rounded values (tested against
//! std). Arguments beyond 10⁸ rad (never met in a throw) fall back to std.

/// 2/π.
const FRAC_2_PI: f64 = std::f64::consts::FRAC_2_PI;
/// π/2 in three pieces (fdlibm's pio2_1, pio2_2, pio2_2t; the bit patterns of fdlibm's source,
/// whose decimals the tests check).
const PIO2_1: f64 = f64::from_bits(0x3FF9_21FB_5440_0000);
const PIO2_2: f64 = f64::from_bits(0x3DD0_B461_1A60_0000);
const PIO2_3: f64 = f64::from_bits(0x3BA3_198A_2E03_7073);
/// 1.5·2⁵²: adding and subtracting it rounds to the nearest integer.
const ROUND: f64 = 6755399441055744.0;

const S1: f64 = f64::from_bits(0xBFC5_5555_5555_5549);
const S2: f64 = f64::from_bits(0x3F81_1111_1110_F8A6);
const S3: f64 = f64::from_bits(0xBF2A_01A0_19C1_61D5);
const S4: f64 = f64::from_bits(0x3EC7_1DE3_57B1_FE7D);
const S5: f64 = f64::from_bits(0xBE5A_E5E6_8A2B_9CEB);
const S6: f64 = f64::from_bits(0x3DE5_D93A_5ACF_D57C);

const C1: f64 = f64::from_bits(0x3FA5_5555_5555_554C);
const C2: f64 = f64::from_bits(0xBF56_C16C_16C1_5177);
const C3: f64 = f64::from_bits(0x3EFA_01A0_19CB_1590);
const C4: f64 = f64::from_bits(0xBE92_7E4F_809C_52AD);
const C5: f64 = f64::from_bits(0x3E21_EE9E_BDB4_B1C4);
const C6: f64 = f64::from_bits(0xBDA8_FAE9_BE88_38D4);

/// (sin x, cos x).
#[inline(always)]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    if x.is_nan() || x.abs() >= 1e6 {
        // Huge or non-finite: the platform's (NaN stays NaN).
        return x.sin_cos();
    }
    kernel(x)
}

/// sin and cos of every element (the same bits as [`sin_cos`] element by element; written
/// over arrays so that the compiler can pair the lanes).
#[inline(always)]
pub(crate) fn sin_cos_array<const K: usize>(x: &[f64; K]) -> ([f64; K], [f64; K]) {
    sin_cos_from::<K, 0>(x)
}

/// [`sin_cos_array`] of the elements from index `F` on; the first `F` are left 0.
#[inline(always)]
pub(crate) fn sin_cos_from<const K: usize, const F: usize>(x: &[f64; K]) -> ([f64; K], [f64; K]) {
    let mut s = [0.0; K];
    let mut c = [0.0; K];
    if x[F.min(K)..].iter().any(|v| v.is_nan() || v.abs() >= 1e6) {
        for k in F..K {
            (s[k], c[k]) = sin_cos(x[k]);
        }
        return (s, c);
    }
    for k in F..K {
        (s[k], c[k]) = kernel(x[k]);
    }
    (s, c)
}

/// The reduction and the kernels, for |x| < 10⁶.
#[inline(always)]
fn kernel(x: f64) -> (f64, f64) {
    let shifted = x * FRAC_2_PI + ROUND;
    let nf = shifted - ROUND;
    let r = ((x - nf * PIO2_1) - nf * PIO2_2) - nf * PIO2_3;
    let z = r * r;
    // __kernel_sin(r, 0).
    let v = z * r;
    let rs = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
    let s = r + v * (S1 + z * rs);
    // __kernel_cos(r, 0).
    let rc = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let c = w + (((1.0 - w) - hz) + z * rc);
    // Quadrant n mod 4 without branches (the angles of a throw sit near quadrant boundaries,
    // where a branch mispredicts), read from the low mantissa bits of x·2/π + 1.5·2⁵² (that is
    // 2⁵¹ + n, and 4 divides 2⁵¹): odd quadrants swap sin and cos; sin is negated in quadrants
    // 2, 3 and cos in 1, 2.
    let q = shifted.to_bits() & 3;
    let swap = 0u64.wrapping_sub(q & 1);
    let (sb, cb) = (s.to_bits(), c.to_bits());
    let sin_bits = (sb & !swap) | (cb & swap);
    let cos_bits = (cb & !swap) | (sb & swap);
    let sin_sign = ((q >> 1) & 1) << 63;
    let cos_sign = (((q + 1) >> 1) & 1) << 63;
    (f64::from_bits(sin_bits ^ sin_sign), f64::from_bits(cos_bits ^ cos_sign))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(x: f64) {
        let (s, c) = sin_cos(x);
        let (s0, c0) = x.sin_cos();
        // About one ulp of a value of size ≤ 1 (the kernels' error bound plus the dropped tail).
        assert!((s - s0).abs() <= 2.3e-16, "sin({x}): {s} vs {s0}");
        assert!((c - c0).abs() <= 2.3e-16, "cos({x}): {c} vs {c0}");
    }

    #[test]
    fn agrees_with_std_to_about_one_ulp() {
        // A deterministic sweep over [-200, 200] plus the quadrant boundaries and tiny values.
        let mut x = -200.0;
        while x < 200.0 {
            check(x);
            x += 0.000_731_3;
        }
        for k in -64..=64 {
            let b = f64::from(k) * std::f64::consts::FRAC_PI_4;
            for d in [-1e-12, -1e-15, 0.0, 1e-15, 1e-12] {
                check(b + d);
            }
        }
        for x in [0.0, -0.0, 1e-300, -1e-300, 1e-8, 3.0, 9.9e5, -9.9e5, 1e7] {
            check(x);
        }
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        // The array form gives the same bits.
        let xs = [-7.3, -std::f64::consts::FRAC_PI_2, 0.0, std::f64::consts::FRAC_PI_4, 2.9, 1e5];
        let (s, c) = sin_cos_array(&xs);
        for k in 0..xs.len() {
            assert_eq!((s[k].to_bits(), c[k].to_bits()), {
                let (a, b) = sin_cos(xs[k]);
                (a.to_bits(), b.to_bits())
            });
        }
        let (s, c) = sin_cos_array(&[1.0, f64::NAN]);
        assert!(s[1].is_nan() && c[1].is_nan());
        assert_eq!(s[0].to_bits(), sin_cos(1.0).0.to_bits(), "a NaN neighbour changes nothing");
        // From an index on: the first elements are left alone.
        let (s, c) = sin_cos_from::<3, 1>(&[5.0, 1.0, 2.0]);
        assert_eq!((s[0], c[0]), (0.0, 0.0));
        assert_eq!(s[2].to_bits(), sin_cos(2.0).0.to_bits());
    }

    #[test]
    #[allow(clippy::excessive_precision, clippy::approx_constant)]
    fn the_constants_are_fdlibms() {
        // fdlibm's s_sin.c / k_sin.c / k_cos.c / e_rem_pio2.c decimals.
        let want: [(f64, f64); 16] = [
            (FRAC_2_PI, 6.36619772367581382433e-01),
            (PIO2_1, 1.57079632673412561417e+00),
            (PIO2_2, 6.07710050630396597660e-11),
            (PIO2_3, 2.02226624879595063154e-21),
            (S1, -1.66666666666666324348e-01),
            (S2, 8.33333333332248946124e-03),
            (S3, -1.98412698298579493134e-04),
            (S4, 2.75573137070700676789e-06),
            (S5, -2.50507602534068634195e-08),
            (S6, 1.58969099521155010221e-10),
            (C1, 4.16666666666666019037e-02),
            (C2, -1.38888888888741095749e-03),
            (C3, 2.48015872894767294178e-05),
            (C4, -2.75573143513906633035e-07),
            (C5, 2.08757232129817482790e-09),
            (C6, -1.13596475577881948265e-11),
        ];
        for (i, (a, b)) in want.iter().enumerate() {
            assert_eq!(a.to_bits(), b.to_bits(), "constant {i}");
        }
    }

    #[test]
    fn non_finite_and_huge_arguments() {
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        let (s, c) = sin_cos(f64::INFINITY);
        assert!(s.is_nan() && c.is_nan());
        assert_eq!(sin_cos(1e300), 1e300f64.sin_cos());
    }
}
