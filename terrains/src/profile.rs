//! The terrain representation ([`Vertex`], [`Profile`]), the allocation-free lookups over its
//! polyline ([`first_vertex_at_or_after`], [`height_on`]) that the engine's contact stage uses
//! (and the WGSL kernels mirror), and the [`Piece`]-by-piece [`ProfileBuilder`] every built-in
//! terrain is made with.

use crate::error::TerrainError;

/// Where every profile's flat run-in starts (m).
pub const RUN_IN_START_X: f32 = -2.0;
/// Where the first terrain feature may start (m); the flat run-in reaches at least here.
pub const FEATURE_START_X: f32 = 1.0;
/// The x of every built profile's last vertex (m): a flat run-out at the final height.
pub const RUN_OUT_END_X: f32 = 1000.0;
/// Flat ground between pieces of a composition `A+B` (m).
pub const PIECE_GAP: f32 = 0.5;
/// Distance from the end of the last feature to the goal line (m).
pub const GOAL_MARGIN: f32 = 0.5;

/// Relative tolerance (sine of the turn angle) below which a vertex counts as straight.
const CORNER_EPS: f32 = 1e-5;

/// One polyline vertex: x forward, z up (m).
#[repr(C)]
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    bytemuck::Pod,
    bytemuck::Zeroable,
    serde::Serialize,
    serde::Deserialize,
)]
pub struct Vertex {
    /// Forward position (m).
    pub x: f32,
    /// Height (m).
    pub z: f32,
}

impl Vertex {
    /// A vertex at `(x, z)`.
    pub const fn new(x: f32, z: f32) -> Self {
        Vertex { x, z }
    }
}

/// Smallest index `i` with `vertices[i].x >= x`, or `vertices.len()` if none (binary search;
/// `vertices` sorted by x). A NaN `x` gives 0.
pub fn first_vertex_at_or_after(vertices: &[Vertex], x: f32) -> usize {
    let mut lo = 0usize;
    let mut hi = vertices.len();
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if vertices[mid].x < x {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    lo
}

/// Surface height of the polyline at `x` (m): linear between vertices; at a vertical face
/// (several vertices at this x) the highest of them; before the first / after the last vertex
/// the first / last height; 0 for an empty slice. Same as [`Profile::height_at`].
pub fn height_on(vertices: &[Vertex], x: f32) -> f32 {
    let n = vertices.len();
    if n == 0 {
        return 0.0;
    }
    let i = first_vertex_at_or_after(vertices, x);
    if i == n {
        return vertices[n - 1].z;
    }
    let b = vertices[i];
    if b.x == x {
        // Exactly on one or more vertices (a vertical face): the highest of them.
        let mut z = b.z;
        let mut j = i + 1;
        while j < n && vertices[j].x == x {
            z = z.max(vertices[j].z);
            j += 1;
        }
        return z;
    }
    if i == 0 {
        return b.z;
    }
    let a = vertices[i - 1];
    // Here a.x < x < b.x, so the denominator is positive.
    a.z + (b.z - a.z) * ((x - a.x) / (b.x - a.x))
}

/// A terrain: the ground is everything below the polyline `vertices` (x non-decreasing; equal
/// consecutive x is a vertical face). Beyond either end there is no ground for the contact stage:
/// a body more than its radius past the first or last vertex touches nothing (test
/// `no_ground_beyond_the_polylines_ends`). [`Profile::height_at`] extends the end heights, for
/// placing a robot. Every profile built from a SPEC runs from x = −2 m to 1000 m, so only a
/// hand-made profile ([`Profile::from_json`]) can end where a robot walks.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Profile {
    /// The canonical spec string (or a user's name for a JSON profile).
    pub name: String,
    /// The surface polyline.
    pub vertices: Vec<Vertex>,
    /// The episode is "crossed" when the trunk reaches this x (m).
    pub goal_x: f32,
}

impl Profile {
    /// Surface height at `x` (m). At a vertical face the higher side; outside the polyline the
    /// height of the nearest end.
    pub fn height_at(&self, x: f32) -> f32 {
        height_on(&self.vertices, x)
    }

    /// Vertices where the surface turns downward going +x (clockwise turn: the cross product of
    /// the incoming and outgoing edge directions is negative), e.g. the top edges of a step or
    /// block and the crest of a slope; sorted by x. Repeated vertices count once, and
    /// turns with |sin| below 1e-5 count as straight.
    pub fn convex_corners(&self) -> Vec<Vertex> {
        let mut pts: Vec<Vertex> = Vec::with_capacity(self.vertices.len());
        for &v in &self.vertices {
            if pts.last() != Some(&v) {
                pts.push(v);
            }
        }
        pts.windows(3)
            .filter_map(|w| {
                let (ax, az) = (w[1].x - w[0].x, w[1].z - w[0].z);
                let (bx, bz) = (w[2].x - w[1].x, w[2].z - w[1].z);
                let cross = ax * bz - az * bx;
                let scale = (ax.hypot(az)) * (bx.hypot(bz));
                (cross < -CORNER_EPS * scale).then_some(w[1])
            })
            .collect()
    }

    /// The largest change of height (up or down, m) between two points of the surface at most
    /// `run` apart in x: a step's or a drop's face, a bump's height, a slope's rise over `run`.
    /// With `run` a leg's length, how far one leg must reach between two footholds.
    pub fn largest_rise(&self, run: f32) -> f32 {
        let v = &self.vertices;
        let mut largest = 0.0f32;
        for (i, a) in v.iter().enumerate() {
            // The surface is piecewise linear: the extremes over a window lie where one of its
            // ends is at a vertex.
            for b in v[i + 1..].iter().take_while(|b| b.x - a.x <= run) {
                largest = largest.max((b.z - a.z).abs());
            }
            for x in [a.x - run, a.x + run] {
                largest = largest.max((self.height_at(x) - a.z).abs());
            }
        }
        largest
    }

    /// Check the representation: at least 2 vertices, all coordinates and `goal_x` finite,
    /// x non-decreasing.
    pub fn validate(&self) -> Result<(), TerrainError> {
        let bad = |m: String| Err(TerrainError::invalid(&self.name, m));
        if self.vertices.len() < 2 {
            return bad(format!(
                "has {} vertices; expected at least 2",
                self.vertices.len()
            ));
        }
        if !self.goal_x.is_finite() {
            return bad(format!(
                "goal_x is {}; expected a finite x in m",
                self.goal_x
            ));
        }
        for (i, v) in self.vertices.iter().enumerate() {
            if !v.x.is_finite() || !v.z.is_finite() {
                return bad(format!(
                    "vertex {i} is ({}, {}); expected finite coordinates in m",
                    v.x, v.z
                ));
            }
        }
        for (i, w) in self.vertices.windows(2).enumerate() {
            if w[1].x < w[0].x {
                return bad(format!(
                    "vertex {} has x = {} after x = {}; expected x non-decreasing",
                    i + 1,
                    w[1].x,
                    w[0].x
                ));
            }
        }
        Ok(())
    }

    /// A profile from JSON (`{"name": .., "vertices": [{"x": .., "z": ..}, ..], "goal_x": ..}`),
    /// validated.
    pub fn from_json(json: &str) -> Result<Profile, TerrainError> {
        let p: Profile = serde_json::from_str(json)
            .map_err(|e| TerrainError::Json(crate::error::one_line(e.to_string())))?;
        p.validate()?;
        Ok(p)
    }

    /// The profile as JSON (the format [`Profile::from_json`] reads).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a Profile always serializes")
    }

    /// Height of the flat run-out (the last vertex), m.
    pub fn end_height(&self) -> f32 {
        self.vertices.last().map_or(0.0, |v| v.z)
    }
}

/// One terrain feature, appended by [`ProfileBuilder::push`] where the previous one ended, on
/// top of the height it ended at. Lengths are horizontal (m); negative lengths count as 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Piece {
    /// Level ground.
    Flat {
        /// Horizontal length (m).
        length: f32,
    },
    /// A straight incline rising `tan(deg)·run` (negative `deg` goes down).
    Slope {
        /// Inclination in degrees, positive uphill.
        deg: f32,
        /// Horizontal run (m).
        run: f32,
    },
    /// A block of `height` across the path: vertical up face, flat top `length` long,
    /// vertical down face.
    Step {
        /// Block height (m).
        height: f32,
        /// Length of the flat top (m).
        length: f32,
    },
    /// `count` raised-cosine humps of `height`, each `width` wide, `gap` of flat between them
    /// (8 segments per hump).
    Bumps {
        /// Hump height (m).
        height: f32,
        /// Number of humps.
        count: u32,
        /// Width of one hump (m).
        width: f32,
        /// Flat between consecutive humps (m).
        gap: f32,
    },
    /// A step down: a vertical face `height` deep; the ground goes on at the lower level.
    Drop {
        /// Depth of the face (m).
        height: f32,
    },
    /// Rough ground after legged_gym's "random uniform" terrain: a height drawn uniformly in
    /// `[0, amplitude]` every [`ROUGH_SPACING`] over `length`, joined by straight segments, at
    /// the ground's level where it starts and ends. The same seed gives the same ground.
    Rough {
        /// Seed of the heights (Pcg64 `seed_from_u64`).
        seed: u64,
        /// Largest height above the ground's level (m).
        amplitude: f32,
        /// Horizontal length (m).
        length: f32,
    },
}

/// Horizontal spacing of [`Piece::Rough`]'s heights (m).
pub const ROUGH_SPACING: f32 = 0.1;

impl Piece {
    /// The spec's `step:H` block (0.3 m long).
    pub const fn step(height: f32) -> Piece {
        Piece::Step {
            height,
            length: 0.3,
        }
    }
    /// The spec's `slope:DEG` incline (1.5 m run).
    pub const fn slope(deg: f32) -> Piece {
        Piece::Slope { deg, run: 1.5 }
    }
    /// The spec's `bumps:H` undulations (5 humps 0.2 m wide, 0.15 m apart).
    pub const fn bumps(height: f32) -> Piece {
        Piece::Bumps {
            height,
            count: 5,
            width: 0.2,
            gap: 0.15,
        }
    }
    /// The spec's `drop:H` step down.
    pub const fn drop(height: f32) -> Piece {
        Piece::Drop { height }
    }
    /// The spec's `rough:SEED:A` ground (2 m long).
    pub const fn rough(seed: u64, amplitude: f32) -> Piece {
        Piece::Rough {
            seed,
            amplitude,
            length: 2.0,
        }
    }
}

/// Segments per raised-cosine hump.
const HUMP_SEGMENTS: u32 = 8;

/// Appends [`Piece`]s after the standard flat run-in (z = 0 from x = -2 to x = 1).
/// Positions are accumulated in f64 so that lengths add up exactly.
#[derive(Clone, Debug)]
pub struct ProfileBuilder {
    vertices: Vec<Vertex>,
    x: f64,
    z: f64,
}

impl Default for ProfileBuilder {
    fn default() -> Self {
        Self::new()
    }
}

impl ProfileBuilder {
    /// A builder holding the run-in, its cursor at (x = 1.0, z = 0).
    pub fn new() -> Self {
        ProfileBuilder {
            vertices: vec![
                Vertex::new(RUN_IN_START_X, 0.0),
                Vertex::new(FEATURE_START_X, 0.0),
            ],
            x: FEATURE_START_X as f64,
            z: 0.0,
        }
    }

    /// Where the next piece starts (m).
    pub fn end_x(&self) -> f32 {
        self.x as f32
    }

    /// The height the last piece ended at (m).
    pub fn end_z(&self) -> f32 {
        self.z as f32
    }

    fn point(&mut self, x: f64, z: f64) {
        self.x = x;
        self.z = z;
        let v = Vertex::new(x as f32, z as f32);
        if self.vertices.last() != Some(&v) {
            self.vertices.push(v);
        }
    }

    /// Append one piece where the previous ended.
    pub fn push(&mut self, piece: &Piece) -> &mut Self {
        let len = |l: f32| (l as f64).max(0.0);
        let (x0, z0) = (self.x, self.z);
        match *piece {
            Piece::Flat { length } => self.point(x0 + len(length), z0),
            Piece::Slope { deg, run } => {
                let run = len(run);
                let rise = (deg as f64).to_radians().tan() * run;
                self.point(x0 + run, z0 + rise);
            }
            Piece::Step { height, length } => {
                let (h, l) = (height as f64, len(length));
                self.point(x0, z0 + h);
                self.point(x0 + l, z0 + h);
                self.point(x0 + l, z0);
            }
            Piece::Bumps {
                height,
                count,
                width,
                gap,
            } => {
                let (h, w, g) = (height as f64, len(width), len(gap));
                let mut start = x0;
                for i in 0..count {
                    if i > 0 {
                        start += g;
                        self.point(start, z0);
                    }
                    for k in 1..HUMP_SEGMENTS {
                        let s = k as f64 / HUMP_SEGMENTS as f64;
                        let bump = 0.5 * h * (1.0 - (std::f64::consts::TAU * s).cos());
                        self.point(start + w * s, z0 + bump);
                    }
                    start += w;
                    self.point(start, z0);
                }
            }
            Piece::Drop { height } => {
                self.point(x0, z0 - height.max(0.0) as f64);
            }
            Piece::Rough {
                seed,
                amplitude,
                length,
            } => {
                use rand_core::{Rng, SeedableRng};
                let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
                let a = amplitude.max(0.0) as f64;
                let n = (len(length) / ROUGH_SPACING as f64).round().max(1.0) as u32;
                let dx = len(length) / n as f64;
                for k in 1..n {
                    let u = (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
                    self.point(x0 + dx * k as f64, z0 + a * u);
                }
                self.point(x0 + len(length), z0);
            }
        }
        self
    }

    /// Append several pieces in order (no gaps added).
    pub fn extend<'a>(&mut self, pieces: impl IntoIterator<Item = &'a Piece>) -> &mut Self {
        for p in pieces {
            self.push(p);
        }
        self
    }

    /// Close the profile: goal line `goal_margin` after the last piece, flat run-out to
    /// x = 1000 (or further, if the pieces went beyond) at the final height.
    pub fn finish(mut self, name: impl Into<String>, goal_margin: f32) -> Profile {
        let goal_x = (self.x + goal_margin as f64) as f32;
        let end = self.x.max(RUN_OUT_END_X as f64);
        self.point(end, self.z);
        Profile {
            name: name.into(),
            vertices: self.vertices,
            goal_x,
        }
    }
}
