//! Vector kernels: dot products, axpy, norms and finiteness checks.

use super::col_slice;
use faer::MatRef;

/// Dot product of two equally long slices, summed in order: the solvers' costs and models
/// are summed this way (changing the order changes their last bits, and with them iterates).
#[inline]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Dot product of two slices (over the shorter length) with four partial sums: independent
/// chains the CPU runs in parallel, faster than [`dot`] on long rows (the dense QP's), summed
/// in a different order.
#[inline(always)]
pub fn dot_4way(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut s = [0.0f64; 4];
    let (chunks_a, chunks_b) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = chunks_a
        .remainder()
        .iter()
        .zip(chunks_b.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (ca, cb) in chunks_a.zip(chunks_b) {
        s[0] += ca[0] * cb[0];
        s[1] += ca[1] * cb[1];
        s[2] += ca[2] * cb[2];
        s[3] += ca[3] * cb[3];
    }
    (s[0] + s[1]) + (s[2] + s[3]) + tail
}

/// `y += alpha · x` (over the shorter length).
#[inline(always)]
pub fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// Largest absolute entry of a slice (0 for an empty slice).
#[inline]
pub fn norm_inf(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// True if every entry of the slice is finite.
#[inline]
pub fn slice_is_finite(a: &[f64]) -> bool {
    // An entry is not finite iff its exponent field is all ones; adding one unit of the
    // exponent's lowest bit to the masked field carries into the sign bit exactly then. The OR
    // over all entries is an integer reduction, which the compiler vectorises.
    const EXP: u64 = 0x7ff0_0000_0000_0000;
    const ONE: u64 = 1 << 52;
    let bad = a
        .iter()
        .fold(0u64, |acc, v| acc | ((v.to_bits() & EXP) + ONE));
    bad >> 63 == 0
}

/// True if every entry of the matrix is finite.
pub fn mat_is_finite(m: MatRef<'_, f64>) -> bool {
    (0..m.ncols()).all(|j| match col_slice(m, j) {
        Some(c) => slice_is_finite(c),
        None => {
            let c = m.col(j);
            (0..m.nrows()).all(|i| c[i].is_finite())
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    #[test]
    fn finiteness_checks_see_every_entry() {
        let specials = [
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            -f64::MAX,
            1.0,
            -2.5e300,
        ];
        for len in 0..11 {
            let mut v: Vec<f64> = (0..len).map(|i| specials[i % specials.len()]).collect();
            assert!(slice_is_finite(&v));
            for k in 0..len {
                for bad in [f64::NAN, -f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let keep = v[k];
                    v[k] = bad;
                    assert!(!slice_is_finite(&v), "len {len}, entry {k} = {bad}");
                    v[k] = keep;
                }
            }
        }
        let mut m = Mat::from_fn(5, 3, |i, j| specials[(i * 3 + j) % specials.len()]);
        assert!(mat_is_finite(m.as_ref()) && mat_is_finite(m.transpose()));
        m[(4, 2)] = f64::NAN;
        assert!(!mat_is_finite(m.as_ref()) && !mat_is_finite(m.transpose()));
        m[(4, 2)] = f64::NEG_INFINITY;
        assert!(!mat_is_finite(m.as_ref()) && !mat_is_finite(m.transpose()));
    }
}
