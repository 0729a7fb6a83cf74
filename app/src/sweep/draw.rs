//! The values of one run, from (seed, run index, key) only: any executor — threads, one
//! after another, Ray tasks on other machines — makes the same run i.

use super::spec::{Distribution, SweepError, SweepFile, SweepMode};
use tompc_sim::GaussianRng;

/// The values of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// The run's index (from 0).
    pub index: usize,
    /// The run's own seed (from the sweep's seed and the index).
    pub seed: u64,
    /// One value per `[[vary]]` entry, in the file's order.
    pub values: Vec<toml::Value>,
}

/// SplitMix64's finaliser: a bijection of u64 whose nearby inputs give unrelated outputs.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// FNV-1a of the key, so that a key's draws do not depend on the other keys or their order.
fn key_hash(key: &str) -> u64 {
    key.bytes().fold(0xCBF2_9CE4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01B3)
    })
}

/// Run `index`'s own seed.
pub fn run_seed(seed: u64, index: usize) -> u64 {
    mix(mix(seed) ^ index as u64)
}

fn draw_one(d: &Distribution, rng: &mut GaussianRng) -> toml::Value {
    match d {
        // uniform() is in (0, 1]: lo + (hi − lo)·u stays in [lo, hi]
        Distribution::Uniform { lo, hi } => {
            toml::Value::Float((lo + (hi - lo) * rng.uniform()).clamp(*lo, *hi))
        }
        Distribution::Normal { mean, std } => toml::Value::Float(mean + std * rng.normal()),
        Distribution::Integers { lo, hi } => {
            let span = hi.abs_diff(*lo).saturating_add(1);
            toml::Value::Integer(lo.wrapping_add((rng.next_u64() % span) as i64))
        }
        Distribution::Values(values) => {
            values[(rng.next_u64() % values.len() as u64) as usize].clone()
        }
        Distribution::Seed => toml::Value::Integer(i64::from((rng.next_u64() >> 32) as u32)),
    }
}

/// The values of run `index` of `file`.
pub fn sample(file: &SweepFile, index: usize) -> Result<Sample, SweepError> {
    if index >= file.samples {
        return Err(SweepError::NoSuchRun {
            name: file.name.clone(),
            samples: file.samples,
            index,
        });
    }
    let seed = run_seed(file.seed, index);
    // a grid's index as mixed-radix digits, the last axis fastest
    let axes = file.grid_axes();
    let mut digits = vec![0; axes.len()];
    let mut rest = index;
    for (d, n) in digits.iter_mut().zip(&axes).rev() {
        *d = rest % n;
        rest /= n;
    }
    let values = file
        .vary
        .iter()
        .zip(digits)
        .map(|(v, digit)| {
            let mut rng = GaussianRng::new(seed ^ key_hash(&v.key));
            match (&v.distribution, file.mode) {
                (Distribution::Values(values), SweepMode::Grid) => values[digit].clone(),
                (d, _) => match v.size {
                    None => draw_one(d, &mut rng),
                    Some(n) => toml::Value::Array((0..n).map(|_| draw_one(d, &mut rng)).collect()),
                },
            }
        })
        .collect();
    Ok(Sample {
        index,
        seed,
        values,
    })
}
