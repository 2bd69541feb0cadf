//! Contact between the robot and the terrain profile: geometry queries and penalty forces.
//!
//! Contact points: each round foot and each knee (circles) against the terrain polyline, by
//! signed distance to its nearest segment (so vertical faces push horizontally); each shank (a
//! capsule from the knee to just above the foot) against the terrain's convex corners, so that a
//! swinging shank that hits the edge of a step feels a horizontal force; the four trunk corners
//! against the polyline (a touch marks a fall).
//!
//! Forces, per contact (the model's `contact` table):
//! - normal: `f_n = max(0, k·depth − c·v_n)` — a spring-damper that never pulls;
//! - tangential: Coulomb friction with stiction. Each contact slot carries an elastic slip
//!   displacement `s`, integrated from the tangential velocity of the body's material point at
//!   the contact (zero for a rolling foot); `f_t = −k_t·s − c_t·v_t`, clipped to `|f_t| ≤ μ·f_n`,
//!   and when clipped (sliding) `s` is reset to where its spring alone gives the Coulomb force.
//!   Leaving contact resets `s` to zero.

use crate::kinematics::{Body, Kinematics, add_point_force, perp, point_velocity, trunk_corner};
use crate::model::{ModelConsts, NDOF, NLEGS};
use crate::state::{NCONTACTS, foot_slot, knee_slot, shank_slot, trunk_slot};
use glam::Vec2;
use terrains::{Vertex, first_vertex_at_or_after};

/// The terrain one instance walks on: slices into a packed `TerrainSet`.
#[derive(Clone, Copy, Debug)]
pub struct TerrainView<'a> {
    /// Profile polyline, x non-decreasing; ground below.
    pub vertices: &'a [Vertex],
    /// Convex corners of the profile, sorted by x.
    pub corners: &'a [Vertex],
    /// x of the goal line, m.
    pub goal_x: f32,
}

impl<'a> TerrainView<'a> {
    /// The view of terrain `i` of a packed set.
    pub fn of(set: &'a terrains::TerrainSet, i: usize) -> Self {
        Self {
            vertices: set.vertices_of(i),
            corners: set.corners_of(i),
            goal_x: set.goal_x(i),
        }
    }
}

/// A penetration: how deep, and the unit normal pointing out of the ground toward the body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Penetration {
    /// m, > 0.
    pub depth: f32,
    /// Unit normal, out of the ground.
    pub normal: Vec2,
}

#[inline(always)]
fn v2(v: Vertex) -> Vec2 {
    Vec2::new(v.x, v.z)
}

/// A circle (centre, radius; radius 0 for a point) against the profile polyline: the penetration
/// along the signed distance to the nearest segment, if any.
pub fn circle_vs_profile(vertices: &[Vertex], center: Vec2, radius: f32) -> Option<Penetration> {
    let n = vertices.len();
    if n < 2 {
        return None;
    }
    let hi = center.x + radius;
    let mut j = first_vertex_at_or_after(vertices, center.x - radius).saturating_sub(1);
    let mut best_d2 = f32::INFINITY;
    let mut best_closest = Vec2::ZERO;
    let mut best_seg = Vec2::X;
    while j + 1 < n {
        let a = v2(vertices[j]);
        if a.x > hi {
            break;
        }
        let ab = v2(vertices[j + 1]) - a;
        let len2 = ab.dot(ab);
        if len2 > 0.0 {
            let t = ((center - a).dot(ab) / len2).clamp(0.0, 1.0);
            let closest = a + ab * t;
            let d2 = (center - closest).length_squared();
            if d2 < best_d2 {
                best_d2 = d2;
                best_closest = closest;
                best_seg = ab;
            }
        }
        j += 1;
    }
    if !best_d2.is_finite() {
        return None;
    }
    let seg_normal = perp(best_seg).normalize();
    let d = best_d2.sqrt();
    let offset = center - best_closest;
    let inside = offset.dot(seg_normal) < 0.0;
    let depth = if inside { radius + d } else { radius - d };
    if depth <= 0.0 {
        return None;
    }
    let normal = if d > 1e-7 {
        if inside { -offset / d } else { offset / d }
    } else {
        seg_normal
    };
    Some(Penetration { depth, normal })
}

/// A capsule axis `a`→`b` of `radius` against the profile's convex corners: the deepest
/// penetration, and the point on the capsule's surface where it acts.
pub fn capsule_vs_corners(
    corners: &[Vertex],
    a: Vec2,
    b: Vec2,
    radius: f32,
) -> Option<(Penetration, Vec2)> {
    let lo = a.x.min(b.x) - radius;
    let hi = a.x.max(b.x) + radius;
    let ab = b - a;
    let len2 = ab.dot(ab);
    if len2 <= 0.0 {
        return None;
    }
    let mut j = first_vertex_at_or_after(corners, lo);
    let mut best: Option<(Penetration, Vec2)> = None;
    while j < corners.len() && corners[j].x <= hi {
        let p = v2(corners[j]);
        let t = ((p - a).dot(ab) / len2).clamp(0.0, 1.0);
        let w = a + ab * t;
        let off = w - p;
        let d = off.length();
        let depth = radius - d;
        if depth > 0.0 && best.is_none_or(|(pen, _)| depth > pen.depth) {
            let normal = if d > 1e-7 { off / d } else { Vec2::Y };
            best = Some((Penetration { depth, normal }, w - normal * radius));
        }
        j += 1;
    }
    best
}

/// The penalty force of one contact (see the module doc), updating its slip state.
#[inline]
pub fn penalty_force(c: &ModelConsts, pen: Penetration, v: Vec2, slip: &mut f32) -> Vec2 {
    let n = pen.normal;
    let t = Vec2::new(n.y, -n.x);
    let vn = v.dot(n);
    let fn_ = (c.contact_stiffness * pen.depth - c.contact_damping * vn).max(0.0);
    let vt = v.dot(t);
    let mut s = *slip + vt * c.dt;
    let mut ft = -c.tangential_stiffness * s - c.tangential_damping * vt;
    let limit = c.friction * fn_;
    if ft.abs() > limit {
        ft = limit.copysign(ft);
        s = -ft / c.tangential_stiffness;
    }
    *slip = s;
    n * fn_ + t * ft
}

/// What the contact stage measured: per-slot world forces on the robot and contact bits.
#[derive(Clone, Copy, Debug, Default)]
pub struct ContactForces {
    /// N, world-frame force of the ground on the robot at each slot.
    pub forces: [Vec2; NCONTACTS],
    /// Bit per slot in contact.
    pub contacts: u32,
}

impl ContactForces {
    /// The force sensor on leg `i`'s lower link: the ground's force on its shank and foot, world
    /// frame (N). Positive z supports the robot; a shank stopped by an obstacle's face while
    /// swinging forward reads negative x.
    #[inline]
    pub fn leg_force(&self, leg: usize) -> Vec2 {
        self.forces[foot_slot(leg)] + self.forces[shank_slot(leg)]
    }
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn apply(
    c: &ModelConsts,
    kin: &Kinematics,
    slot: usize,
    body: Body,
    hit: Option<(Penetration, Vec2)>,
    slip: &mut [f32; NCONTACTS],
    out: &mut ContactForces,
    tau: &mut [f32; NDOF],
) {
    match hit {
        Some((pen, p)) => {
            let v = point_velocity(kin, body, p);
            let f = penalty_force(c, pen, v, &mut slip[slot]);
            add_point_force(kin, body, p, f, tau);
            out.forces[slot] = f;
            out.contacts |= 1 << slot;
        }
        None => slip[slot] = 0.0,
    }
}

/// The contact stage: finds every contact, computes its force, adds the generalised forces to
/// `tau` and returns the per-slot forces for the sensors.
pub fn contact_forces(
    c: &ModelConsts,
    terrain: &TerrainView,
    kin: &Kinematics,
    slip: &mut [f32; NCONTACTS],
    tau: &mut [f32; NDOF],
) -> ContactForces {
    let mut out = ContactForces::default();
    let circle = |center: Vec2, r: f32| {
        circle_vs_profile(terrain.vertices, center, r).map(|pen| (pen, center - pen.normal * r))
    };
    for i in 0..NLEGS {
        let l = &kin.legs[i];
        let foot = circle(l.foot, c.foot_radius);
        apply(
            c,
            kin,
            foot_slot(i),
            Body::Shank(i),
            foot,
            slip,
            &mut out,
            tau,
        );
        let knee = circle(l.knee, c.knee_radius);
        apply(
            c,
            kin,
            knee_slot(i),
            Body::Thigh(i),
            knee,
            slip,
            &mut out,
            tau,
        );
        // The shank capsule stops short of the foot circle, which covers the foot's own region.
        let shank_end = l.foot - l.shank_dir * c.foot_radius;
        let shank = capsule_vs_corners(terrain.corners, l.knee, shank_end, c.shank_radius);
        apply(
            c,
            kin,
            shank_slot(i),
            Body::Shank(i),
            shank,
            slip,
            &mut out,
            tau,
        );
    }
    for j in 0..4 {
        let corner = circle(trunk_corner(c, kin, j), 0.0);
        apply(
            c,
            kin,
            trunk_slot(j),
            Body::Trunk,
            corner,
            slip,
            &mut out,
            tau,
        );
    }
    out
}
