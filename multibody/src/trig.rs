//! `sin` and `cos` of joint angles in one inlined, branch-light routine.
//!
//! Each call of a kernel needs `(sin q, cos q)` of every revolute joint. Through libm that is
//! one `sincos` call per joint (about 19 ns each, a third of a 7-joint CRBA); computed here,
//! the joints' reductions and polynomials are independent straight-line code that the CPU
//! overlaps. The result is within about one ulp of libm's (tested below). Arguments beyond
//! [`REDUCED_RANGE`] (and NaN, ±∞, ±0) go to libm.

use std::f64::consts::FRAC_2_PI;

/// Largest |x| reduced here: the quadrant count k then has at most 17 bits, so `k · PIO2_HI`
/// and `k · PIO2_MID` (33-bit constants) are exact.
const REDUCED_RANGE: f64 = 1.0e5;
/// 1.5 · 2⁵²: adding and subtracting it rounds to the nearest integer, whose low bits then
/// sit in the low bits of the sum's mantissa.
const ROUND_SHIFT: f64 = 6_755_399_441_055_744.0;
/// π/2 in three pieces (Cody–Waite): the first two have 33 significant bits.
const PIO2_HI: f64 = 1.570_796_326_734_125_6;
const PIO2_MID: f64 = 6.077_100_506_303_966e-11;
const PIO2_LO: f64 = 2.022_266_248_795_950_6e-21;

/// Taylor coefficients of `sin r` for r³ … r¹⁷ (truncation below 1e-19 for |r| ≤ π/4).
const SIN: [f64; 8] = [
    -1.0 / 6.0,
    8.333_333_333_333_333e-3,
    -1.984_126_984_126_984e-4,
    2.755_731_922_398_589_3e-6,
    -2.505_210_838_544_172e-8,
    1.605_904_383_682_161_3e-10,
    -7.647_163_731_819_816e-13,
    2.811_457_254_345_520_6e-15,
];
/// Taylor coefficients of `cos r` for r⁴ … r¹⁶.
const COS: [f64; 7] = [
    4.166_666_666_666_666_4e-2,
    -1.388_888_888_888_889e-3,
    2.480_158_730_158_73e-5,
    -2.755_731_922_398_589e-7,
    2.087_675_698_786_81e-9,
    -1.147_074_559_772_972_5e-11,
    4.779_477_332_387_385e-14,
];

/// `(sin x, cos x)`, like [`f64::sin_cos`].
#[inline]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    // ±0 too: the polynomial would lose the sign of −0
    if x.is_nan() || x.abs() > REDUCED_RANGE || x == 0.0 {
        return x.sin_cos();
    }
    let shifted = x * FRAC_2_PI + ROUND_SHIFT;
    let quadrant = shifted.to_bits() & 3;
    let k = shifted - ROUND_SHIFT;
    let r = ((x - k * PIO2_HI) - k * PIO2_MID) - k * PIO2_LO;
    let (s, c) = sin_cos_reduced(r);
    // x = r + k π/2: rotate (s, c) by the quadrant
    let (s, c) = if quadrant & 1 == 0 { (s, c) } else { (c, -s) };
    if quadrant & 2 == 0 {
        (s, c)
    } else {
        (-s, -c)
    }
}

/// `sin_cos` of two angles at once, lane by lane with the same operations, so that the
/// compiler packs both lanes into one SSE2 instruction per step. Lanes outside the reduced
/// range (or ±0) take [`sin_cos`].
#[inline]
pub(crate) fn sin_cos_pair(x: [f64; 2]) -> [(f64, f64); 2] {
    let in_range = |x: f64| x.abs() <= REDUCED_RANGE && x != 0.0;
    if !(in_range(x[0]) && in_range(x[1])) {
        return [sin_cos(x[0]), sin_cos(x[1])];
    }
    let shifted = x.map(|x| x * FRAC_2_PI + ROUND_SHIFT);
    let k = shifted.map(|s| s - ROUND_SHIFT);
    let r = [0, 1].map(|i| ((x[i] - k[i] * PIO2_HI) - k[i] * PIO2_MID) - k[i] * PIO2_LO);
    let reduced = r.map(sin_cos_reduced);
    let (s, c) = (reduced.map(|p| p.0), reduced.map(|p| p.1));
    [0, 1].map(|i| {
        let quadrant = shifted[i].to_bits();
        // all ones when the quadrant is odd (sin and cos swap), and the two sign flips
        let odd = 0u64.wrapping_sub(quadrant & 1);
        let sin_sign = (quadrant & 2) << 62;
        let cos_sign = ((quadrant ^ (quadrant >> 1)) & 1) << 63;
        let (sb, cb) = (s[i].to_bits(), c[i].to_bits());
        let sin = (sb & !odd) | (cb & odd);
        let cos = (cb & !odd) | (sb & odd);
        (
            f64::from_bits(sin ^ sin_sign),
            f64::from_bits(cos ^ cos_sign),
        )
    })
}

/// `(sin qᵢ, cos qᵢ)` of every entry of `q` into `out`, two at a time.
#[inline]
pub(crate) fn sin_cos_all(q: &[f64], out: &mut [(f64, f64)]) {
    let mut pairs = out.chunks_exact_mut(2);
    let mut angles = q.chunks_exact(2);
    for (o, x) in (&mut pairs).zip(&mut angles) {
        let [a, b] = sin_cos_pair([x[0], x[1]]);
        o[0] = a;
        o[1] = b;
    }
    if let (Some(o), Some(&x)) = (
        pairs.into_remainder().first_mut(),
        angles.remainder().first(),
    ) {
        *o = sin_cos(x);
    }
}

/// `(sin r, cos r)` for |r| ≤ π/4 (and a little beyond).
#[inline(always)]
fn sin_cos_reduced(r: f64) -> (f64, f64) {
    let z = r * r;
    let mut ps = SIN[7];
    for &a in SIN[..7].iter().rev() {
        ps = ps * z + a;
    }
    let mut pc = COS[6];
    for &a in COS[..6].iter().rev() {
        pc = pc * z + a;
    }
    let s = r + r * z * ps;
    // 1 − z/2 rounds; the rounding error of that subtraction is added back
    let half = 0.5 * z;
    let w = 1.0 - half;
    let c = w + (((1.0 - w) - half) + z * z * pc);
    (s, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place of `reference`.
    fn ulps(got: f64, reference: f64) -> f64 {
        let ulp = f64::EPSILON * reference.abs().max(f64::MIN_POSITIVE);
        (got - reference).abs() / ulp
    }

    fn check(x: f64, worst: &mut f64) {
        let (s, c) = sin_cos(x);
        let (es, ec) = x.sin_cos();
        let e = ulps(s, es).max(ulps(c, ec));
        assert!(
            e <= 2.0,
            "x = {x:e}: ({s:e}, {c:e}) against ({es:e}, {ec:e}): {e} ulp"
        );
        *worst = worst.max(e);
    }

    #[test]
    fn agrees_with_libm_to_two_ulp() {
        let mut worst = 0.0_f64;
        // a deterministic sweep of joint-sized angles, and sparser ones up to the range limit
        let mut u = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            u ^= u << 13;
            u ^= u >> 7;
            u ^= u << 17;
            (u >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..200_000 {
            check(20.0 * (next() - 0.5), &mut worst);
        }
        for _ in 0..20_000 {
            check(2.0 * REDUCED_RANGE * (next() - 0.5), &mut worst);
        }
        for k in -64..=64 {
            let x = f64::from(k) * std::f64::consts::FRAC_PI_4;
            for d in [-1e-12, 0.0, 1e-12] {
                check(x + d, &mut worst);
            }
        }
        assert!(worst > 0.0, "the sweep compared nothing");
    }

    #[test]
    fn pairs_equal_single_calls() {
        let xs = [
            0.3,
            -2.9,
            7.1,
            1e6,
            0.0,
            -0.0,
            f64::NAN,
            3.0 * std::f64::consts::FRAC_PI_2,
        ];
        for &a in &xs {
            for &b in &xs {
                let [p, q] = sin_cos_pair([a, b]);
                for (got, x) in [(p, a), (q, b)] {
                    let want = sin_cos(x);
                    assert!(
                        got.0.to_bits() == want.0.to_bits() && got.1.to_bits() == want.1.to_bits(),
                        "x = {x}: {got:?} against {want:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn all_angles_of_odd_and_even_lengths() {
        for n in 0..6 {
            let q: Vec<f64> = (0..n).map(|i| 0.9 * i as f64 - 1.7).collect();
            let mut out = vec![(f64::NAN, f64::NAN); n];
            sin_cos_all(&q, &mut out);
            for (o, &x) in out.iter().zip(&q) {
                assert_eq!(*o, sin_cos(x));
            }
        }
    }

    #[test]
    fn signed_zero_edges_and_non_finite_inputs() {
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        let (s, c) = sin_cos(-0.0);
        assert!(s == 0.0 && s.is_sign_negative() && c == 1.0);
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let (s, c) = sin_cos(x);
            assert!(s.is_nan() && c.is_nan());
        }
        // beyond the reduced range libm answers
        assert_eq!(sin_cos(1e7), 1e7_f64.sin_cos());
        assert_eq!(sin_cos(-1e300), (-1e300_f64).sin_cos());
    }
}
