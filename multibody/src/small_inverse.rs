//! The inverse of a small symmetric positive-definite matrix (a robot arm's mass matrix, n ≤ 9)
//! with the size known at compile time: the same Cholesky, `L⁻¹` and `L⁻ᵀ L⁻¹` steps as the
//! general path in [`crate::dynamics`], on stack arrays, so that the loops have fixed bounds
//! (no bounds checks, unrolled) — the general path spends most of its time on loop overhead
//! at these sizes.

/// `out = m⁻¹` for `N × N` column-major slices (`N²` entries each). A pivot that is not
/// positive or not above `1e-13` times its diagonal entry of `m` is refused: `Err(pivot)`.
// indices as in the formulas; with the bounds fixed at compile time they compile to unrolled
// straight-line code
#[allow(clippy::needless_range_loop)]
pub(crate) fn spd_inverse<const N: usize>(m: &[f64], out: &mut [f64]) -> Result<(), usize> {
    let mut l = [[0.0f64; N]; N]; // l[c][r] = L(r, c): column-major, lower triangle
    let mut inv = [0.0f64; N];
    for c in 0..N {
        for r in c..N {
            l[c][r] = m[c * N + r];
        }
    }
    // left-looking Cholesky: column j from the columns before it
    for j in 0..N {
        let mut d = l[j][j];
        for k in 0..j {
            d -= l[k][j] * l[k][j];
        }
        let mjj = m[j * N + j];
        if d.is_nan() || d <= 0.0 || d.is_infinite() || d <= 1e-13 * mjj {
            return Err(j);
        }
        let djj = d.sqrt();
        let r = 1.0 / djj;
        inv[j] = r;
        l[j][j] = djj;
        for i in (j + 1)..N {
            let mut x = l[j][i];
            for k in 0..j {
                x -= l[k][i] * l[k][j];
            }
            l[j][i] = x * r;
        }
    }
    // X = L⁻¹ (lower), column by column: forward substitution of e_c
    let mut x = [[0.0f64; N]; N]; // x[c][r] = X(r, c)
    for c in 0..N {
        x[c][c] = inv[c];
        for i in (c + 1)..N {
            let mut s = 0.0;
            for k in c..i {
                s -= l[k][i] * x[c][k];
            }
            x[c][i] = s * inv[i];
        }
    }
    // M⁻¹ = Xᵀ X: entry (i, j) is the dot product of columns i and j of X from row max(i, j)
    for j in 0..N {
        for i in 0..=j {
            let mut s = 0.0;
            for k in j..N {
                s += x[i][k] * x[j][k];
            }
            out[j * N + i] = s;
            out[i * N + j] = s;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    #[test]
    fn inverts_and_refuses_like_the_general_path() {
        let b = DMatrix::from_fn(7, 7, |i, j| ((i * 7 + j) as f64 * 0.37).sin());
        let m = &b * b.transpose() + DMatrix::identity(7, 7) * 0.1;
        let mut out = vec![0.0; 49];
        spd_inverse::<7>(m.as_slice(), &mut out).unwrap();
        let inv = DMatrix::from_column_slice(7, 7, &out);
        assert!((&m * &inv - DMatrix::identity(7, 7)).abs().max() < 1e-10);
        let mut singular = m.clone();
        for k in 0..7 {
            singular[(3, k)] = singular[(2, k)];
            singular[(k, 3)] = singular[(k, 2)];
        }
        assert_eq!(spd_inverse::<7>(singular.as_slice(), &mut out), Err(3));
    }
}
