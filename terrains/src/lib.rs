//! Planar terrain profiles for the quadcpg simulator.
//!
//! A terrain is a [`Profile`]: a polyline of [`Vertex`]es (x forward, z up, metres) with x
//! non-decreasing; the ground is everything below it, and equal consecutive x is a vertical face.
//! Profiles are built from SPEC strings ([`Profile::from_spec`]: `flat`, `slope:DEG`, `step:H`,
//! `drop:H`, `bumps:H`, `rough:SEED:A`, `course`, `random:SEED[:DIFFICULTY]`, and `A+B+...` compositions), from seeds
//! ([`random_profile`]), from [`Piece`]s with a [`ProfileBuilder`], or from JSON
//! ([`Profile::from_json`]). A batch of profiles is flattened for the engine and the GPU by
//! [`TerrainSet::pack`]; [`profile_svg`] draws one.
//!
//! Every profile starts with a flat run-in at z = 0 from x = [`RUN_IN_START_X`] to at least
//! x = [`FEATURE_START_X`] (the robot's trunk starts at x = 0), and ends at x = [`RUN_OUT_END_X`].

#![warn(missing_docs)]

mod batch;
mod error;
mod pack;
mod profile;
mod random;
mod spec;
pub mod svg;

pub use batch::BatchTerrains;
pub use error::TerrainError;
pub use pack::{TerrainHeader, TerrainSet};
pub use profile::{
    FEATURE_START_X, GOAL_MARGIN, PIECE_GAP, Piece, Profile, ProfileBuilder, ROUGH_SPACING,
    RUN_IN_START_X, RUN_OUT_END_X, Vertex, first_vertex_at_or_after, height_on,
};
pub use random::{
    DEFAULT_DIFFICULTY, RandomFamily, RandomFeature, bump_height_for, random_family, random_pieces,
    random_profile, slope_deg_for, step_height_for,
};
pub use spec::{
    MAX_BUMP_HEIGHT, MAX_DROP_HEIGHT, MAX_PIECES, MAX_ROUGH_AMPLITUDE, MAX_SLOPE_DEG,
    MAX_STEP_HEIGHT, SPEC_HELP, course_pieces,
};
pub use svg::{default_x_range, profile_svg};
