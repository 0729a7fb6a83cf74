//! A small seeded generator of test inputs: deterministic for a seed, no dependency, not
//! for cryptography or statistics.

/// The algorithm behind an [`Rng`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Algorithm {
    /// Marsaglia's xorshift (12, 25, 27) with Vigna's multiplier: xorshift64*.
    XorShift64Star,
    /// Knuth's 64-bit linear congruential generator (MMIX constants); each draw is the new
    /// state.
    Lcg64,
}

/// A seeded pseudo-random generator. Each constructor fixes the algorithm and how the seed
/// starts it, so a test's inputs stay the same sequence for its seed:
/// [`Rng::new`] (xorshift64* from a scrambled seed), [`Rng::from_state`] (xorshift64* started
/// at the seed itself) and [`Rng::lcg`] (a 64-bit LCG).
#[derive(Debug, Clone)]
pub struct Rng {
    state: u64,
    algorithm: Algorithm,
}

const XORSHIFT_MULTIPLIER: u64 = 0x2545_F491_4F6C_DD1D;
const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;
const LCG_MULTIPLIER: u64 = 6_364_136_223_846_793_005;
const LCG_INCREMENT: u64 = 1_442_695_040_888_963_407;

impl Rng {
    /// xorshift64* started at `seed · 0x9E3779B97F4A7C15 | 1`: every seed (0 included) is
    /// valid, and nearby seeds give unrelated streams.
    pub fn new(seed: u64) -> Self {
        Self::from_state(seed.wrapping_mul(GOLDEN) | 1)
    }

    /// xorshift64* started at `state` exactly (not 0: xorshift's fixed point).
    pub fn from_state(state: u64) -> Self {
        assert_ne!(state, 0, "xorshift64* cannot start at 0");
        Self {
            state,
            algorithm: Algorithm::XorShift64Star,
        }
    }

    /// The 64-bit LCG `s ← 6364136223846793005 s + 1442695040888963407` started at `seed`
    /// (any seed); each draw is the new state.
    pub fn lcg(seed: u64) -> Self {
        Self {
            state: seed,
            algorithm: Algorithm::Lcg64,
        }
    }

    /// The next 64 bits.
    pub fn next_u64(&mut self) -> u64 {
        match self.algorithm {
            Algorithm::XorShift64Star => {
                let mut x = self.state;
                x ^= x >> 12;
                x ^= x << 25;
                x ^= x >> 27;
                self.state = x;
                x.wrapping_mul(XORSHIFT_MULTIPLIER)
            }
            Algorithm::Lcg64 => {
                self.state = self
                    .state
                    .wrapping_mul(LCG_MULTIPLIER)
                    .wrapping_add(LCG_INCREMENT);
                self.state
            }
        }
    }

    /// Uniform in [0, 1): the top 53 bits of a draw.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// `n` draws of [`Rng::uniform`].
    pub fn vec(&mut self, n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n).map(|_| self.uniform(lo, hi)).collect()
    }

    /// An index in 0..n (0 when `n` is 0), by the remainder of a draw.
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }

    /// True with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
}

#[cfg(test)]
mod tests {
    use super::Rng;

    // The sequences the tests' inputs were drawn from before the generators moved here.
    #[test]
    fn every_constructor_keeps_its_sequence() {
        #[rustfmt::skip]
        let first_draws = [
            (Rng::new(3), [699959712824586259, 9889137927689756355, 13668951290288829260]),
            (Rng::from_state(99), [5479390726109150447, 18123576283672645417, 17260798677203091029]),
            (Rng::lcg(7), [9098160460397411210, 17628806926561717905, 16723372171710603212]),
        ];
        for (mut rng, expected) in first_draws {
            let draws: [u64; 3] = std::array::from_fn(|_| rng.next_u64());
            assert_eq!(draws, expected);
        }
        assert_eq!(
            Rng::lcg(7).vec(3, -1.0, 2.0),
            [0.4796368005176883, 1.8669786152158583, 1.7197274659778392]
        );
        assert_eq!(
            Rng::new(5).vec(3, -2.0, 2.0),
            [1.6643145487161215, 1.3239259068859144, -0.5608112247621753]
        );
    }

    #[test]
    fn ranges_are_kept() {
        let mut rng = Rng::new(1);
        for _ in 0..1000 {
            let v = rng.uniform(-2.0, 3.0);
            assert!((-2.0..3.0).contains(&v));
            assert!(rng.below(7) < 7);
        }
        assert_eq!(rng.below(0), 0);
        assert!(!rng.chance(0.0) && rng.chance(1.0));
    }
}
