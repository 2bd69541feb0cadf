//! Random streams split by purpose: every draw comes from a Pcg64 seeded from
//! `(master seed, split, purpose, generation, index)`, so changing how many numbers one purpose
//! draws (or the number of scenarios, or the population) never shifts another purpose's draws,
//! and no generator state has to be carried between generations: a checkpoint that stores the
//! counters stores the whole random state.

use rand_core::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

/// Which scenario set a draw belongs to. Each split's streams are disjoint from the others', so a
/// held-out set never repeats a search scenario, whatever the seeds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[repr(u64)]
pub enum Split {
    /// The search: one scenario set per generation (common random numbers).
    Search = 1,
    /// The final selection among a few candidates.
    Validation = 2,
    /// The campaign's own held-out test, reported in `report.md`.
    Test = 3,
    /// `quadcpg evaluate`: scenarios the search never saw.
    Heldout = 4,
}

impl Split {
    /// The split of a name given as `what`: `search`, `validation`, `test` or `heldout`.
    pub fn parse(what: &str, name: &str) -> Result<Split, engine::inputs::BadInput> {
        match name {
            "search" => Ok(Split::Search),
            "validation" => Ok(Split::Validation),
            "test" => Ok(Split::Test),
            "heldout" => Ok(Split::Heldout),
            other => Err(engine::inputs::BadInput(format!(
                "{what} {other:?}: expected search, validation, test or heldout"
            ))),
        }
    }
}

/// What a stream is used for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[repr(u64)]
pub enum Purpose {
    /// The terrain family of a scenario.
    Family = 1,
    /// The difficulty of a scenario's terrain.
    Difficulty = 2,
    /// Where the feature starts, bump spacing and the like.
    Layout = 3,
    /// The initial CPG phase.
    Phase = 4,
    /// The start x of the trunk.
    StartX = 5,
    /// CMA-ES sampling.
    Cma = 6,
    /// Random-search sampling.
    RandomSearch = 7,
    /// Trust-region exploration points.
    Refine = 8,
    /// IPOP restart points.
    Restart = 9,
    /// Domain randomisation: the model variants of a scenario set.
    ModelVariant = 10,
    /// The world's disturbances of a scenario: friction, payload, a push's sign and time, a
    /// rough ground's seed.
    Disturbance = 11,
}

pub use engine::starts::mix;

/// The 64-bit seed of stream `(master, split, purpose, generation, index)`.
pub fn stream_seed(master: u64, split: u64, purpose: Purpose, generation: u64, index: u64) -> u64 {
    let mut h = mix(master ^ 0x7175_6164_6370_6721); // "quadcpg!"
    for word in [split, purpose as u64, generation, index] {
        h = mix(h ^ word);
    }
    h
}

/// A stream of uniform and normal numbers.
#[derive(Clone, Debug)]
pub struct Stream {
    rng: Pcg64,
    spare: Option<f64>,
}

impl Stream {
    /// The stream `(master, split, purpose, generation, index)`.
    pub fn new(master: u64, split: Split, purpose: Purpose, generation: u64, index: u64) -> Self {
        Self::from_seed(stream_seed(
            master,
            split as u64,
            purpose,
            generation,
            index,
        ))
    }

    /// A stream from a 64-bit seed.
    pub fn from_seed(seed: u64) -> Self {
        Self {
            rng: Pcg64::seed_from_u64(seed),
            spare: None,
        }
    }

    /// 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.rng.next_u64()
    }

    /// Uniform in [0, 1) with 53 bits.
    pub fn unit(&mut self) -> f64 {
        (self.rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform integer in [0, n), n > 0 (multiply-shift on 32 bits).
    pub fn below(&mut self, n: u32) -> u32 {
        (((self.rng.next_u64() >> 32) * u64::from(n)) >> 32) as u32
    }

    /// A standard normal number (Box–Muller, both values of each pair used).
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        // u1 in (0, 1] so that ln(u1) is finite.
        let u1 = 1.0 - self.unit();
        let u2 = self.unit();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_of_different_purposes_differ_and_repeat() {
        let a = Stream::new(1, Split::Search, Purpose::Phase, 0, 0).next_u64();
        let b = Stream::new(1, Split::Search, Purpose::Family, 0, 0).next_u64();
        let c = Stream::new(1, Split::Heldout, Purpose::Phase, 0, 0).next_u64();
        let a2 = Stream::new(1, Split::Search, Purpose::Phase, 0, 0).next_u64();
        assert_eq!(a, a2);
        assert_ne!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn normals_have_unit_variance() {
        let mut s = Stream::from_seed(3);
        let n = 20000;
        let xs: Vec<f64> = (0..n).map(|_| s.normal()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.03, "{mean}");
        assert!((var - 1.0).abs() < 0.05, "{var}");
    }
}
