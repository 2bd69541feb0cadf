//! SplitMix64 (Steele, Lea, Flood 2014): the small deterministic stream that spreads a batch's
//! start phases and positions from `--seed`.

/// SplitMix64's increment, 2^64 / φ.
const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64's output for state `x`: one round of its mixing function on `x + γ` (also the
/// hash of the optimiser's stream seeds).
pub fn mix(x: u64) -> u64 {
    let mut z = x.wrapping_add(GOLDEN_GAMMA);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A SplitMix64 generator.
#[derive(Clone, Debug)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A stream whose state starts at `seed`.
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let z = mix(self.state);
        self.state = self.state.wrapping_add(GOLDEN_GAMMA);
        z
    }

    /// A uniform number in [0, 1): the top 53 bits over 2^53.
    pub fn next_unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// Start of one instance: trunk x offset (m) and CPG phase in [0, 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Start {
    /// m, trunk x at the start.
    pub x: f32,
    /// CPG phase in [0, 1).
    pub phase: f32,
}

/// Half-width of the start-x spread, m.
pub const START_SPREAD_M: f64 = 0.05;

/// The starts of `n` instances: instance 0 at x = 0, phase 0; instance i ≥ 1 draws its phase,
/// then its x offset in [-0.05, 0.05) m, from one SplitMix64 stream seeded with `seed`.
pub fn instance_starts(seed: u64, n: usize) -> Vec<Start> {
    let mut rng = SplitMix64::new(seed);
    let mut starts = Vec::with_capacity(n);
    for i in 0..n {
        if i == 0 {
            starts.push(Start { x: 0.0, phase: 0.0 });
            continue;
        }
        let phase = (rng.next_unit() as f32).min(1.0 - f32::EPSILON);
        let x = (-START_SPREAD_M + 2.0 * START_SPREAD_M * rng.next_unit()) as f32;
        starts.push(Start { x, phase });
    }
    starts
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_matches_the_reference_sequence() {
        // Reference outputs for seed 1234567 (Vigna's splitmix64.c).
        let mut r = SplitMix64::new(1_234_567);
        let expected = [
            6_457_827_717_110_365_317u64,
            3_203_168_211_198_807_973,
            9_817_491_932_198_370_423,
            4_593_380_528_125_082_431,
            16_408_922_859_458_223_821,
        ];
        for e in expected {
            assert_eq!(r.next_u64(), e);
        }
    }

    #[test]
    fn instance_starts_do_not_depend_on_the_batch_size() {
        let a = instance_starts(7, 3);
        let b = instance_starts(7, 10);
        assert_eq!(a[..], b[..3]);
        assert_eq!(a[0], Start { x: 0.0, phase: 0.0 });
        for s in &b[1..] {
            assert!((0.0..1.0).contains(&s.phase));
            assert!((-0.05..0.05).contains(&s.x));
        }
        assert_ne!(instance_starts(8, 3)[1], a[1]);
    }
}
