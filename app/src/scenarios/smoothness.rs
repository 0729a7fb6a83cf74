//! Two measures of how smooth a logged force signal is (Scenario 3). Both are taken on the
//! log's samples; lower is smoother.

/// Width of the local quadratic fit that [`roughness`] removes (s). The fit passes slow
/// signals (the force references, at most 0.24 Hz) almost exactly; its cut-off is near 5 Hz,
/// so what remains is the signal's ripple, not its tracking.
pub const ROUGHNESS_WINDOW_S: f64 = 0.2;

/// Total variation per second, `Σ|f_{k+1} − f_k| / duration` (N/s). It also counts the
/// reference's own variation, and grows with the signal's amplitude.
pub fn total_variation_per_s(f: &[f64], duration: f64) -> f64 {
    f.windows(2).map(|w| (w[1] - w[0]).abs()).sum::<f64>() / duration
}

/// The ripple of `f`: each sample minus the centred local quadratic fit (a Savitzky-Golay
/// smoother) over [`ROUGHNESS_WINDOW_S`], for samples `sample_dt` apart. Samples closer than
/// half a window to either end are NaN. `None` when the log is shorter than one window or the
/// sample step is not positive.
pub fn ripple(f: &[f64], sample_dt: f64) -> Option<Vec<f64>> {
    if sample_dt.is_nan() || sample_dt <= 0.0 {
        return None;
    }
    let h = ((0.5 * ROUGHNESS_WINDOW_S / sample_dt).round() as usize).max(2);
    if f.len() < 2 * h + 2 {
        return None;
    }
    // quadratic Savitzky-Golay smoothing weights for offsets −h..=h
    let hf = h as f64;
    let norm = (2.0 * hf - 1.0) * (2.0 * hf + 1.0) * (2.0 * hf + 3.0);
    let weights: Vec<f64> = (-(h as i64)..=h as i64)
        .map(|j| (3.0 * (3.0 * hf * hf + 3.0 * hf - 1.0) - 15.0 * (j * j) as f64) / norm)
        .collect();
    let mut out = vec![f64::NAN; f.len()];
    for (i, r) in out.iter_mut().enumerate().take(f.len() - h).skip(h) {
        let fit: f64 = weights
            .iter()
            .zip(&f[i - h..=i + h])
            .map(|(w, v)| w * v)
            .sum();
        *r = f[i] - fit;
    }
    Some(out)
}

/// High-frequency RMS (N): the RMS of [`ripple`] over the samples where it is defined.
pub fn roughness(f: &[f64], sample_dt: f64) -> Option<f64> {
    let r = ripple(f, sample_dt)?;
    let (sq, n) = r
        .iter()
        .filter(|v| v.is_finite())
        .fold((0.0, 0usize), |(s, n), v| (s + v * v, n + 1));
    Some((sq / n as f64).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn signal(dt: f64, n: usize, f: impl Fn(f64) -> f64) -> Vec<f64> {
        (0..n).map(|k| f(k as f64 * dt)).collect()
    }

    #[test]
    fn roughness_sees_ripple_not_a_slow_reference() {
        let dt = 0.01;
        let slow = signal(dt, 800, |t| 10.0 * (1.5 * t - 1.57).sin() + 10.0);
        let r_slow = roughness(&slow, dt).unwrap();
        assert!(r_slow < 2e-3, "slow sine: {r_slow}");
        // a 0.5 N amplitude 20 Hz ripple has an RMS of 0.5/√2
        let rippled = signal(dt, 800, |t| {
            10.0 * (1.5 * t - 1.57).sin()
                + 10.0
                + 0.5 * (2.0 * std::f64::consts::PI * 20.0 * t).sin()
        });
        let r = roughness(&rippled, dt).unwrap();
        // the fit follows a little of the ripple (a side lobe): the residual is within 15 %
        assert!(
            (r - 0.5 / 2f64.sqrt()).abs() < 0.15 * 0.5 / 2f64.sqrt(),
            "ripple: {r}"
        );
        assert!(roughness(&slow[..10], dt).is_none());
        // the weights reproduce a parabola exactly
        let parabola = signal(dt, 100, |t| 3.0 * t * t - t + 2.0);
        assert!(roughness(&parabola, dt).unwrap() < 1e-12);
        assert!(roughness(&slow, 0.0).is_none());
    }

    #[test]
    fn total_variation_of_a_ramp_and_a_zigzag() {
        let ramp: Vec<f64> = (0..=10).map(|k| k as f64).collect();
        assert!((total_variation_per_s(&ramp, 2.0) - 5.0).abs() < 1e-12);
        let zigzag = [0.0, 1.0, 0.0, 1.0];
        assert!((total_variation_per_s(&zigzag, 1.0) - 3.0).abs() < 1e-12);
    }
}
