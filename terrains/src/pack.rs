//! Flattening a batch of profiles into contiguous arrays for the batch engine and GPU kernels;
//! each terrain's height is read with the profile's allocation-free lookups ([`height_on`]).

use crate::profile::{Profile, Vertex, height_on};

/// Where one terrain's data lies in a [`TerrainSet`]'s flat arrays (32 bytes, std430-friendly).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct TerrainHeader {
    /// Index of the terrain's first vertex in [`TerrainSet::vertices`].
    pub vertex_offset: u32,
    /// Number of vertices.
    pub vertex_count: u32,
    /// Index of the terrain's first convex corner in [`TerrainSet::corners`].
    pub corner_offset: u32,
    /// Number of convex corners.
    pub corner_count: u32,
    /// Goal line x (m).
    pub goal_x: f32,
    /// Padding to 32 bytes.
    pub _pad: [f32; 3],
}

/// A batch of terrains packed back to back: terrain `i` owns
/// `vertices[h.vertex_offset..][..h.vertex_count]` and likewise for `corners`, `h = headers[i]`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TerrainSet {
    /// One header per terrain.
    pub headers: Vec<TerrainHeader>,
    /// All terrains' polylines, concatenated.
    pub vertices: Vec<Vertex>,
    /// All terrains' convex corners ([`Profile::convex_corners`]), concatenated.
    pub corners: Vec<Vertex>,
    /// Each terrain's name.
    pub names: Vec<String>,
}

impl TerrainSet {
    /// Pack `profiles` in order.
    pub fn pack(profiles: &[Profile]) -> TerrainSet {
        let mut set = TerrainSet::default();
        for p in profiles {
            let corners = p.convex_corners();
            set.headers.push(TerrainHeader {
                vertex_offset: set.vertices.len() as u32,
                vertex_count: p.vertices.len() as u32,
                corner_offset: set.corners.len() as u32,
                corner_count: corners.len() as u32,
                goal_x: p.goal_x,
                _pad: [0.0; 3],
            });
            set.vertices.extend_from_slice(&p.vertices);
            set.corners.extend_from_slice(&corners);
            set.names.push(p.name.clone());
        }
        set
    }

    /// Number of terrains.
    pub fn len(&self) -> usize {
        self.headers.len()
    }

    /// Whether the set holds no terrain.
    pub fn is_empty(&self) -> bool {
        self.headers.is_empty()
    }

    /// Terrain `i`'s polyline. Panics if `i >= len()`.
    pub fn vertices_of(&self, i: usize) -> &[Vertex] {
        let h = &self.headers[i];
        &self.vertices[h.vertex_offset as usize..][..h.vertex_count as usize]
    }

    /// Terrain `i`'s convex corners, sorted by x. Panics if `i >= len()`.
    pub fn corners_of(&self, i: usize) -> &[Vertex] {
        let h = &self.headers[i];
        &self.corners[h.corner_offset as usize..][..h.corner_count as usize]
    }

    /// Terrain `i`'s goal line x (m). Panics if `i >= len()`.
    pub fn goal_x(&self, i: usize) -> f32 {
        self.headers[i].goal_x
    }

    /// Surface height of terrain `i` at `x` (m), as [`height_on`]. Panics if `i >= len()`.
    pub fn height_at(&self, i: usize, x: f32) -> f32 {
        height_on(self.vertices_of(i), x)
    }
}
