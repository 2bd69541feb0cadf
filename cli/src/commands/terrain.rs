//! `quadcpg terrain SPEC`: build a terrain; describe it, print its profile, or draw it.

use engine::terrains::{Profile, Vertex, default_x_range, profile_svg};
use serde::Serialize;

use crate::args::TerrainArgs;
use crate::error::{CliResult, bad};
use crate::output::{check_output_path, print_json, print_stdout, write_output};

#[derive(Serialize)]
struct TerrainOut<'a> {
    name: &'a str,
    goal_x_m: f32,
    vertices: Vec<[f32; 2]>,
    convex_corners: Vec<[f32; 2]>,
    svg: Option<String>,
}

fn pairs(v: &[Vertex]) -> Vec<[f32; 2]> {
    v.iter().map(|p| [p.x, p.z]).collect()
}

/// Runs `terrain`.
pub fn run(a: &TerrainArgs) -> CliResult<()> {
    let profile = Profile::from_spec(&a.spec).map_err(|e| bad(e.to_string()))?;
    if let Some(path) = &a.svg {
        check_output_path("--svg", path)?;
        let svg = profile_svg(&profile, default_x_range(&profile), None);
        write_output("--svg", path, svg.as_bytes())?;
    }
    let corners = profile.convex_corners();
    if a.json {
        return print_json(&TerrainOut {
            name: &profile.name,
            goal_x_m: profile.goal_x,
            vertices: pairs(&profile.vertices),
            convex_corners: pairs(&corners),
            svg: a.svg.as_ref().map(|p| p.display().to_string()),
        });
    }
    let (zmin, zmax) = profile
        .vertices
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v.z), hi.max(v.z))
        });
    let mut t = format!(
        "terrain {}: {} vertices, {} convex corners, heights {:.3}..{:.3} m, goal line at x = {:.3} m\n",
        profile.name,
        profile.vertices.len(),
        corners.len(),
        zmin,
        zmax,
        profile.goal_x
    );
    if let Some(path) = &a.svg {
        t += &format!("picture written to {}\n", path.display());
    }
    print_stdout(&t)
}
