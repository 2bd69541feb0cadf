//! The campaign's terrain families: their kinds, the difficulty maps of the kinds whose knob is
//! not the `terrains` crate's, and a family's entry in the distribution (weight, difficulty range,
//! layout).

use serde::{Deserialize, Serialize};

/// A terrain family.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FamilyKind {
    /// Level ground (difficulty unused).
    Flat,
    /// An incline up of `2 + 13 d` degrees.
    SlopeUp,
    /// An incline down of `2 + 13 d` degrees.
    SlopeDown,
    /// A block of `0.005 + 0.045 d` m across the path, 0.3 m long.
    Step,
    /// Raised-cosine bumps of `0.005 + 0.035 d` m, 0.2 m wide.
    Bumps,
    /// The Fig. 12 series (slope up, plateau, down, block, bumps) with each feature at `d`.
    Course,
    /// Two features, each drawn from slope up, slope down, step and bumps, at `d`, with 0.5 m of
    /// flat between them: a mixed pair.
    Pair,
    /// A step down of `0.005 + 0.075 d` m.
    Drop,
    /// Rough ground (`rough:SEED:A`, 2 m) of amplitude `0.005 + 0.035 d` m, a seed per scenario.
    Rough,
    /// Flat ground and a push of Δv `0.05 + 1.15 d` m/s, forward or backward (half each), at a
    /// time drawn from [2, 3] s.
    Push,
}

/// The hardest difficulty a family may draw: 1 is the paper-sized end of each family's line, 2
/// doubles its reach past the easy end (a 9.5 cm step, 28° slopes), for frontier campaigns.
pub const MAX_DIFFICULTY: f64 = 2.0;

/// Depth of a [`FamilyKind::Drop`] at difficulty `d` (m): 0.5 cm to 8 cm.
pub fn drop_height_for(d: f32) -> f32 {
    0.005 + 0.075 * d
}

/// Amplitude of [`FamilyKind::Rough`] ground at difficulty `d` (m): 0.5 cm to 4 cm.
pub fn rough_amplitude_for(d: f32) -> f32 {
    0.005 + 0.035 * d
}

/// Δv of a [`FamilyKind::Push`] at difficulty `d` (m/s): 0.05 to 1.2.
pub fn push_dv_for(d: f32) -> f32 {
    0.05 + 1.15 * d
}

/// The features a [`FamilyKind::Pair`] draws from.
pub const PAIR_FEATURES: [FamilyKind; 4] = [
    FamilyKind::SlopeUp,
    FamilyKind::SlopeDown,
    FamilyKind::Step,
    FamilyKind::Bumps,
];

impl FamilyKind {
    /// The name as campaign files write it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Flat => "flat",
            Self::SlopeUp => "slope_up",
            Self::SlopeDown => "slope_down",
            Self::Step => "step",
            Self::Bumps => "bumps",
            Self::Course => "course",
            Self::Pair => "pair",
            Self::Drop => "drop",
            Self::Rough => "rough",
            Self::Push => "push",
        }
    }
}

fn default_weight() -> f64 {
    1.0
}
fn default_difficulty() -> [f64; 2] {
    [0.0, 1.0]
}
pub(super) fn default_position() -> [f64; 2] {
    [0.0, 0.5]
}
fn default_run() -> f64 {
    1.0
}
pub(super) fn default_gap() -> [f64; 2] {
    [0.1, 0.25]
}
fn default_count() -> u32 {
    4
}

/// One family of the distribution, as a campaign file gives it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Family {
    /// flat, slope_up, slope_down, step, bumps or course.
    pub kind: FamilyKind,
    /// Relative frequency (> 0).
    #[serde(default = "default_weight")]
    pub weight: f64,
    /// Difficulty range `[low, high]` within [0, [`MAX_DIFFICULTY`]].
    #[serde(default = "default_difficulty")]
    pub difficulty: [f64; 2],
    /// m of flat ground between x = 1.0 and the feature, drawn uniformly in this range.
    #[serde(default = "default_position")]
    pub position_m: [f64; 2],
    /// m, horizontal run of a slope.
    #[serde(default = "default_run")]
    pub slope_run_m: f64,
    /// m of flat between bumps, drawn uniformly in this range.
    #[serde(default = "default_gap")]
    pub bump_gap_m: [f64; 2],
    /// Number of bumps.
    #[serde(default = "default_count")]
    pub bump_count: u32,
}
