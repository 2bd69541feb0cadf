//! Seeded random terrains in the style of legged_gym's curriculum: a family is drawn, and every
//! feature parameter is a linear function of a difficulty in [0, 1].

use rand_core::{Rng, SeedableRng};
use rand_pcg::Pcg64;

use crate::profile::{FEATURE_START_X, GOAL_MARGIN, PIECE_GAP, Piece, Profile, ProfileBuilder};

/// Difficulty of `random:SEED` without a DIFFICULTY.
pub const DEFAULT_DIFFICULTY: f32 = 0.5;

/// Latest start of the random feature (m); the start is uniform in [1.0, this].
const LATEST_START_X: f64 = 1.5;

/// Slope magnitude (degrees) at difficulty `d`: 2 + 13·d (2° to 15°).
pub fn slope_deg_for(d: f32) -> f32 {
    2.0 + 13.0 * d
}

/// Obstacle (block) height (m) at difficulty `d`: 0.005 + 0.045·d (0.5 cm to 5 cm).
pub fn step_height_for(d: f32) -> f32 {
    0.005 + 0.045 * d
}

/// Bump height (m) at difficulty `d`: 0.005 + 0.035·d (0.5 cm to 4 cm).
pub fn bump_height_for(d: f32) -> f32 {
    0.005 + 0.035 * d
}

/// A single random feature, its parameter set by the difficulty.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RandomFeature {
    /// `slope:+slope_deg_for(d)`.
    SlopeUp,
    /// `slope:-slope_deg_for(d)`.
    SlopeDown,
    /// `step:step_height_for(d)`.
    Step,
    /// `bumps:bump_height_for(d)`.
    Bumps,
}

impl RandomFeature {
    const ALL: [RandomFeature; 4] = [
        RandomFeature::SlopeUp,
        RandomFeature::SlopeDown,
        RandomFeature::Step,
        RandomFeature::Bumps,
    ];

    /// The feature at difficulty `d`.
    pub fn piece(self, d: f32) -> Piece {
        match self {
            RandomFeature::SlopeUp => Piece::slope(slope_deg_for(d)),
            RandomFeature::SlopeDown => Piece::slope(-slope_deg_for(d)),
            RandomFeature::Step => Piece::step(step_height_for(d)),
            RandomFeature::Bumps => Piece::bumps(bump_height_for(d)),
        }
    }
}

/// What a seed draws: one of the four features (probability 1/5 each), or "mixed" (1/5): two
/// features in series, 0.5 m apart.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RandomFamily {
    /// One feature.
    Single(RandomFeature),
    /// Two features in series.
    Mixed(RandomFeature, RandomFeature),
}

/// Uniform integer in [0, n) from the high 32 bits (multiply-shift).
fn below(rng: &mut Pcg64, n: u32) -> usize {
    (((rng.next_u64() >> 32) * n as u64) >> 32) as usize
}

/// Uniform in [0, 1) with 53 bits.
fn unit(rng: &mut Pcg64) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

fn clamp_difficulty(d: f32) -> f32 {
    if d.is_nan() {
        DEFAULT_DIFFICULTY
    } else {
        d.clamp(0.0, 1.0)
    }
}

/// Draw the family and the start jitter for `seed` (independent of difficulty).
fn draw(seed: u64) -> (RandomFamily, f64) {
    let mut rng = Pcg64::seed_from_u64(seed);
    let family = match below(&mut rng, 5) {
        4 => {
            let a = RandomFeature::ALL[below(&mut rng, 4)];
            let b = RandomFeature::ALL[below(&mut rng, 4)];
            RandomFamily::Mixed(a, b)
        }
        i => RandomFamily::Single(RandomFeature::ALL[i]),
    };
    let start = FEATURE_START_X as f64 + (LATEST_START_X - FEATURE_START_X as f64) * unit(&mut rng);
    (family, start)
}

/// The family `seed` draws (the same for every difficulty).
pub fn random_family(seed: u64) -> RandomFamily {
    draw(seed).0
}

/// The pieces of `random:SEED:DIFFICULTY`, starting at x = 1.0: a flat of the seeded jitter
/// (the feature starts in [1.0, 1.5]) then the family's feature(s). `difficulty` is clamped to
/// [0, 1] (NaN: 0.5).
pub fn random_pieces(seed: u64, difficulty: f32) -> Vec<Piece> {
    let d = clamp_difficulty(difficulty);
    let (family, start) = draw(seed);
    let mut pieces = vec![Piece::Flat {
        length: (start - FEATURE_START_X as f64) as f32,
    }];
    match family {
        RandomFamily::Single(f) => pieces.push(f.piece(d)),
        RandomFamily::Mixed(a, b) => {
            pieces.push(a.piece(d));
            pieces.push(Piece::Flat { length: PIECE_GAP });
            pieces.push(b.piece(d));
        }
    }
    pieces
}

/// The canonical spec string of a random terrain.
pub(crate) fn random_name(seed: u64, difficulty: f32) -> String {
    format!("random:{seed}:{}", clamp_difficulty(difficulty))
}

/// The terrain `random:SEED:DIFFICULTY` (Pcg64 seeded with `seed_from_u64(seed)`); the same
/// seed and difficulty give a bitwise-identical profile. `difficulty` is clamped to [0, 1]
/// (NaN: 0.5); the name is the canonical spec.
pub fn random_profile(seed: u64, difficulty: f32) -> Profile {
    let mut b = ProfileBuilder::new();
    b.extend(&random_pieces(seed, difficulty));
    b.finish(random_name(seed, difficulty), GOAL_MARGIN)
}
