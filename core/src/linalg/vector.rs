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
    all_finite(&[a], &[])
}

/// True if every entry of the matrix is finite.
pub fn mat_is_finite(m: MatRef<'_, f64>) -> bool {
    all_finite(&[], &[m])
}

/// True if every entry of all the slices and matrices is finite: one pass without early exit
/// (the common case is all finite), cheaper than testing each in turn.
pub fn all_finite(slices: &[&[f64]], mats: &[MatRef<'_, f64>]) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        if super::fma::fma_path() {
            // SAFETY: the CPU has AVX2 (just checked).
            return unsafe { nonfinite_bits_avx2(slices, mats) } >> 63 == 0;
        }
    }
    nonfinite_bits_all(slices, mats) >> 63 == 0
}

/// [`nonfinite_bits_all`] in AVX2 registers: four entries per step, a column's last partial
/// step masked (masked-off lanes read as 0.0, which is finite).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2")]
unsafe fn nonfinite_bits_avx2(slices: &[&[f64]], mats: &[MatRef<'_, f64>]) -> u64 {
    use std::arch::x86_64::*;
    let exp = _mm256_set1_epi64x(0x7ff0_0000_0000_0000);
    let one = _mm256_set1_epi64x(1 << 52);
    let mut acc = _mm256_setzero_si256();
    let mut add = |c: &[f64]| {
        let n = c.len();
        if n < 4 {
            for v in c {
                let t = _mm256_set1_epi64x(v.to_bits() as i64);
                acc = _mm256_or_si256(acc, _mm256_add_epi64(_mm256_and_si256(t, exp), one));
            }
            return;
        }
        let p = c.as_ptr();
        let mut step = |i: usize| {
            // SAFETY: entries i .. i + 4 of `c` (i + 4 ≤ n).
            let v = unsafe { _mm256_loadu_pd(p.add(i)) };
            let t = _mm256_add_epi64(_mm256_and_si256(_mm256_castpd_si256(v), exp), one);
            acc = _mm256_or_si256(acc, t);
        };
        let mut i = 0;
        while i + 4 <= n {
            step(i);
            i += 4;
        }
        if i < n {
            // the last four entries again (an OR does not mind seeing some twice)
            step(n - 4);
        }
    };
    let mut bad = 0;
    for s in slices {
        add(s);
    }
    for m in mats {
        if m.row_stride() == 1 && m.col_stride() >= m.nrows() as isize {
            let (p, cs, rows) = (m.as_ptr(), m.col_stride() as usize, m.nrows());
            for j in 0..m.ncols() {
                // SAFETY: column j's `rows` contiguous entries (checked strides).
                add(unsafe { std::slice::from_raw_parts(p.add(j * cs), rows) });
            }
            continue;
        }
        for j in 0..m.ncols() {
            match col_slice(*m, j) {
                Some(c) => add(c),
                None => {
                    let c = m.col(j);
                    bad |= (0..m.nrows()).fold(0, |acc, i| acc | nonfinite_bits(&[c[i]]));
                }
            }
        }
    }
    let signs = _mm256_movemask_pd(_mm256_castsi256_pd(acc));
    bad | if signs != 0 { 1 << 63 } else { 0 }
}

#[inline(always)]
fn nonfinite_bits_all(slices: &[&[f64]], mats: &[MatRef<'_, f64>]) -> u64 {
    let mut bad = 0;
    for s in slices {
        bad |= nonfinite_bits(s);
    }
    for m in mats {
        for j in 0..m.ncols() {
            bad |= match col_slice(*m, j) {
                Some(c) => nonfinite_bits(c),
                None => {
                    let c = m.col(j);
                    (0..m.nrows()).fold(0, |acc, i| acc | nonfinite_bits(&[c[i]]))
                }
            };
        }
    }
    bad
}

/// Writes into `out[j]` the half-open row range `[a, b)` from the first to past the last entry
/// of column j of `m` that is not zero (NaN counts as not zero; `(n, n)` for a zero column of
/// n rows). Up to 64 rows on AVX2: one compare per four rows into a row bit set.
pub(crate) fn nonzero_spans(m: MatRef<'_, f64>, out: &mut [(usize, usize)]) {
    #[cfg(target_arch = "x86_64")]
    {
        if m.nrows() <= 64
            && m.row_stride() == 1
            && m.col_stride() >= m.nrows() as isize
            && super::fma::fma_path()
        {
            // SAFETY: the CPU has AVX2 (just checked), the strides too.
            unsafe { nonzero_spans_avx2(m, out) };
            return;
        }
    }
    for (j, o) in out.iter_mut().enumerate().take(m.ncols()) {
        let col = m.col(j);
        let n = m.nrows();
        *o = match (0..n).position(|i| col[i] != 0.0) {
            None => (n, n),
            Some(a) => (a, (0..n).rposition(|i| col[i] != 0.0).map_or(a, |b| b + 1)),
        };
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2")]
unsafe fn nonzero_spans_avx2(m: MatRef<'_, f64>, out: &mut [(usize, usize)]) {
    use std::arch::x86_64::*;
    let (p, cs, n) = (m.as_ptr(), m.col_stride() as usize, m.nrows());
    let zero = _mm256_setzero_pd();
    let tail = super::fma::lane_mask(n % 4);
    for (j, o) in out.iter_mut().enumerate().take(m.ncols()) {
        // SAFETY: column j's n rows (checked strides); the tail mask keeps loads inside them.
        let col = unsafe { p.add(j * cs) };
        let mut bits = 0u64;
        let mut i = 0;
        while i + 4 <= n {
            let v = unsafe { _mm256_loadu_pd(col.add(i)) };
            let nz = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_NEQ_UQ>(v, zero)) as u64;
            bits |= nz << i;
            i += 4;
        }
        if i < n {
            // masked-off lanes read 0.0: not counted
            let v = unsafe { _mm256_maskload_pd(col.add(i), tail) };
            let nz = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_NEQ_UQ>(v, zero)) as u64;
            bits |= nz << i;
        }
        *o = if bits == 0 {
            (n, n)
        } else {
            (
                bits.trailing_zeros() as usize,
                64 - bits.leading_zeros() as usize,
            )
        };
    }
}

/// The sign bit of the result is set iff some entry is not finite: an entry is not finite iff
/// its exponent field is all ones; adding one unit of the exponent's lowest bit to the masked
/// field carries into the sign bit exactly then. ORs of several results combine them. Four
/// lanes at a time (one AVX2 register: short columns of 7 or 14 entries would otherwise all go
/// to the scalar tail of the compiler's wider unrolled loop).
#[inline(always)]
fn nonfinite_bits(a: &[f64]) -> u64 {
    const EXP: u64 = 0x7ff0_0000_0000_0000;
    const ONE: u64 = 1 << 52;
    let lane = |v: &f64| (v.to_bits() & EXP) + ONE;
    let chunks = a.chunks_exact(4);
    let tail = chunks.remainder().iter().fold(0u64, |acc, v| acc | lane(v));
    let mut acc = [0u64; 4];
    for c in chunks {
        for (o, v) in acc.iter_mut().zip(c) {
            *o |= lane(v);
        }
    }
    tail | acc[0] | acc[1] | acc[2] | acc[3]
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    #[test]
    fn nonzero_spans_match_the_scalar_scan() {
        let specials = [0.0, -0.0, 1.0, f64::NAN, -2.0, 0.0, 0.0, 5e-324];
        for rows in [0, 1, 3, 4, 5, 7, 8, 13, 20, 64, 65] {
            let m = Mat::from_fn(rows, 9, |i, j| {
                if (i * 7 + j * 3) % (j + 2) == 0 {
                    specials[(i + j) % specials.len()]
                } else {
                    0.0
                }
            });
            let mut got = vec![(0, 0); 9];
            nonzero_spans(m.as_ref(), &mut got);
            for (j, g) in got.iter().enumerate() {
                let col: Vec<f64> = (0..rows).map(|i| m[(i, j)]).collect();
                let expected = match col.iter().position(|v| *v != 0.0) {
                    None => (rows, rows),
                    Some(a) => (a, col.iter().rposition(|v| *v != 0.0).unwrap() + 1),
                };
                assert_eq!(*g, expected, "{rows} rows, column {j}");
            }
        }
    }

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
