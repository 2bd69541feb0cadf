//! Flattening a batch of profiles into contiguous arrays for the batch engine and GPU kernels,
//! and the allocation-free lookups ([`first_vertex_at_or_after`], [`height_on`]) that the
//! engine's contact stage uses (and the WGSL kernels mirror).

use crate::profile::{Profile, Vertex};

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
