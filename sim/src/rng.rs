//! A small seeded Gaussian generator for the torque noise: xorshift64* for uniform bits and
//! the Box–Muller transform for normal deviates. Deterministic for a seed, no dependency.

/// Seeded generator of standard normal deviates (xorshift64* + Box–Muller).
#[derive(Clone, Debug)]
pub struct GaussianRng {
    state: u64,
    spare: Option<f64>,
}

impl GaussianRng {
    /// Generator for `seed`; every seed (including 0) gives a valid, distinct stream: the seed
    /// is first scrambled with one SplitMix64 round so nearby seeds give unrelated streams.
    pub fn new(seed: u64) -> Self {
        let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        // xorshift must not start at zero (it would stay there)
        let state = if z == 0 { 0x2545_F491_4F6C_DD1D } else { z };
        Self { state, spare: None }
    }

    /// Next 64 uniform bits (xorshift64*).
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.state;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.state = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform deviate in (0, 1] (never 0, so its logarithm is finite).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) + 1) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal deviate (Box–Muller; the second deviate of each pair is kept for the
    /// next call).
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let r = (-2.0 * self.uniform().ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * self.uniform()).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

#[cfg(test)]
mod tests {
    use super::GaussianRng;

    #[test]
    fn moments_of_normal_deviates() {
        let mut rng = GaussianRng::new(7);
        let n = 100_000;
        let (mut s1, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let z = rng.normal();
            s1 += z;
            s2 += z * z;
        }
        let mean = s1 / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.02, "mean {mean}");
        assert!((var - 1.0).abs() < 0.02, "variance {var}");
    }

    #[test]
    fn seeds_are_deterministic_and_distinct() {
        let a: Vec<u64> = {
            let mut r = GaussianRng::new(0);
            (0..4).map(|_| r.next_u64()).collect()
        };
        let b: Vec<u64> = {
            let mut r = GaussianRng::new(0);
            (0..4).map(|_| r.next_u64()).collect()
        };
        let c: Vec<u64> = {
            let mut r = GaussianRng::new(1);
            (0..4).map(|_| r.next_u64()).collect()
        };
        assert_eq!(a, b);
        assert_ne!(a, c);
    }
}
