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

use crate::kinematics::{
    Body, KinematicsOf, add_point_force_where, perp, point_velocity, trunk_corner,
};
use crate::model::{ModelConsts, NDOF, NLEGS};
use crate::real::{
    LaneMask, LaneU32, LaneVec2, Real, dot, length, length_squared, normalize, select_v2,
};
use crate::state::{NCONTACTS, foot_slot, knee_slot, shank_slot, trunk_slot};
use glam::Vec2;
use terrains::{Vertex, first_vertex_at_or_after};

/// The widest chunk the lane step runs (AVX-512: 16 `f32` lanes).
pub const MAX_LANES: usize = 16;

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
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PenetrationOf<R: Real> {
    /// m, > 0.
    pub depth: R,
    /// Unit normal, out of the ground.
    pub normal: R::V2,
}

/// One instance's penetration.
pub type Penetration = PenetrationOf<f32>;

/// A contact query's answer per lane: whether it hit, the penetration, and the point on the body
/// where the force acts (both meaningless, but finite, in lanes that did not hit).
#[derive(Clone, Copy, Debug)]
pub struct HitOf<R: Real> {
    /// Lanes in contact.
    pub hit: R::Mask,
    /// Depth and normal.
    pub pen: PenetrationOf<R>,
    /// World point of the body where the force acts.
    pub point: R::V2,
}

impl<R: Real> HitOf<R> {
    /// Lane `i` as an `Option`.
    fn lane(&self, i: usize) -> Option<(Penetration, Vec2)> {
        self.hit.lane(i).then(|| {
            (
                Penetration {
                    depth: self.pen.depth.lane(i),
                    normal: crate::kinematics::lane_vec2::<R>(self.pen.normal, i),
                },
                crate::kinematics::lane_vec2::<R>(self.point, i),
            )
        })
    }
}

/// Each lane's terrain, as the contact stage reads it: a vertex list and a convex-corner list
/// (shared by all lanes: a whole packed set's, or one profile's), and per lane the range of its
/// own terrain in them and its goal line.
#[derive(Clone, Copy, Debug)]
pub struct TerrainLanes<'a, R: Real> {
    /// Every vertex, in order.
    pub vertices: &'a [Vertex],
    /// Every convex corner, in order.
    pub corners: &'a [Vertex],
    /// Per lane: the index of its terrain's first vertex …
    pub vertex_first: R::U32,
    /// … and one past its last.
    pub vertex_end: R::U32,
    /// Per lane: the index of its terrain's first corner …
    pub corner_first: R::U32,
    /// … and one past its last.
    pub corner_end: R::U32,
    /// Per lane: x of the goal line, m.
    pub goal_x: R,
}

impl<'a> TerrainLanes<'a, f32> {
    /// One instance's terrain.
    pub fn one(view: &TerrainView<'a>) -> Self {
        Self {
            vertices: view.vertices,
            corners: view.corners,
            vertex_first: 0,
            vertex_end: view.vertices.len() as u32,
            corner_first: 0,
            corner_end: view.corners.len() as u32,
            goal_x: view.goal_x,
        }
    }
}

/// Where each contact slot's terrain walk started last step, per lane: the hint from which the
/// walk finds this step's start by stepping (the same index a binary search finds, in a
/// comparison or two). A chunk keeps one across its steps; `u32::MAX` is no hint.
///
/// Also the two points each walk from that start reads first (a profile walk's first segment, a
/// corner walk's corner and the one before it): while no lane's start moves (most steps: a foot
/// moves about a millimetre a step, segments are centimetres long), the walk and those points are
/// read from here, not gathered from the terrain. They are the gathered words themselves, so the
/// result is bitwise the same.
#[derive(Clone, Copy, Debug)]
pub struct ContactHints<R: Real> {
    /// Per contact slot.
    pub start: [R::U32; NCONTACTS],
    /// Per slot, where `start` holds a walk's start, the two points its walk reads first (their
    /// gathered words, even past the list's end): for a profile slot vertex `j₀` and `j₀ + 1`,
    /// `j₀` the first segment's start (`start − 1`, or `start` at the list's first vertex); for
    /// a shank's slot corner `start − 1` and `start`.
    pub segment: [[R::V2; 2]; NCONTACTS],
}

impl<R: Real> ContactHints<R> {
    /// No hints (every walk starts with a binary search).
    pub fn none() -> Self {
        let zero = R::v2(R::splat(0.0), R::splat(0.0));
        Self {
            start: [R::U32::splat(u32::MAX); NCONTACTS],
            segment: [[zero; 2]; NCONTACTS],
        }
    }
}

/// Slot `slot`'s walk start and first segment, if there are hints.
#[inline(always)]
fn slot_hint<'h, R: Real>(
    hints: &'h mut Option<&mut ContactHints<R>>,
    slot: usize,
) -> Option<SlotHint<'h, R>> {
    hints.as_deref_mut().map(|h| SlotHint {
        start: &mut h.start[slot],
        segment: &mut h.segment[slot],
    })
}

/// One slot's part of [`ContactHints`].
pub struct SlotHint<'h, R: Real> {
    /// The walk's start.
    pub start: &'h mut R::U32,
    /// The two points its walk reads first (see [`ContactHints::segment`]).
    pub segment: &'h mut [R::V2; 2],
}

/// `(x, z)` of vertex `j` (per lane) of a list, gathered from its flat `(x, z)` words.
#[inline(always)]
fn vertex_at<R: Real>(list: &[Vertex], j: R::U32) -> (R, R) {
    let words: &[f32] = bytemuck::cast_slice(list);
    let i = j + j;
    (R::gather(words, i), R::gather(words, i + R::U32::splat(1)))
}

/// Vertex `j` (per lane) of a list as a point ([`vertex_at`]).
#[inline(always)]
fn point_at<R: Real>(list: &[Vertex], j: R::U32) -> R::V2 {
    let (x, z) = vertex_at::<R>(list, j);
    R::v2(x, z)
}

/// Lanes whose walk start `j` is no hint: outside the lane's range `[first, end]`, or `x` NaN.
#[inline(always)]
fn unusable_start<R: Real>(first: R::U32, end: R::U32, x: R, j: R::U32) -> R::Mask {
    j.lt(first) | end.lt(j) | !x.eq(x)
}

/// Lanes whose walk steps back from `j`: the point before it (at `x_before`) is at or after `x`.
#[inline(always)]
fn steps_back<R: Real>(first: R::U32, j: R::U32, x_before: R, x: R) -> R::Mask {
    first.lt(j) & x_before.ge(x)
}

/// Lanes whose walk steps on from `j`: the point at it (at `x_at`) is before `x`.
#[inline(always)]
fn steps_on<R: Real>(end: R::U32, j: R::U32, x_at: R, x: R) -> R::Mask {
    j.lt(end) & x_at.lt(x)
}

/// Smallest index `i` in `[first, end)` of a sorted list with `x_i >= x`, or `end`, for one lane
/// ([`first_vertex_at_or_after`] on the lane's own range; a NaN `x` gives `first`).
#[inline]
fn lower_bound(list: &[Vertex], first: u32, end: u32, x: f32) -> u32 {
    first + first_vertex_at_or_after(&list[first as usize..end as usize], x) as u32
}

/// Per lane, the smallest index `i` in `[first, end)` with `x_i >= x`, or `end`: the start of a
/// terrain walk. From a hint (the slot's last answer, which then holds the new one) the lanes
/// step there together; a lane without a usable hint searches.
#[inline(always)]
fn walk_start<R: Real>(
    list: &[Vertex],
    first: R::U32,
    end: R::U32,
    x: R,
    hint: Option<&mut R::U32>,
) -> R::U32 {
    let search = |l: usize| lower_bound(list, first.lane(l), end.lane(l), x.lane(l));
    let Some(hint) = hint else {
        return R::U32::from_fn(search);
    };
    let one = R::U32::splat(1);
    let mut j = *hint;
    let unusable = unusable_start(first, end, x, j);
    if unusable.any() {
        j = R::U32::from_fn(|l| {
            if unusable.lane(l) {
                search(l)
            } else {
                j.lane(l)
            }
        });
    }
    loop {
        let (xb, _) = vertex_at::<R>(list, j.wrapping_sub(one));
        let back = steps_back(first, j, xb, x);
        if !back.any() {
            break;
        }
        j = R::U32::select(back, j.wrapping_sub(one), j);
    }
    loop {
        let (xf, _) = vertex_at::<R>(list, j);
        let fwd = steps_on(end, j, xf, x);
        if !fwd.any() {
            break;
        }
        j = R::U32::select(fwd, j + one, j);
    }
    *hint = j;
    j
}

/// Per lane, the first segment a profile walk from `x` reads: its start `j₀` (the segment before
/// the first vertex at or after `x`, or the first one) and vertex `j₀`. With a hint whose start no
/// lane leaves this step, both come from the hint, and so does vertex `j₀ + 1` (the third value;
/// `None` without hints: the walk gathers it when it needs it).
#[inline(always)]
fn profile_first_segment<R: Real>(
    t: &TerrainLanes<R>,
    x: R,
    hint: Option<SlotHint<'_, R>>,
) -> (R::U32, R::V2, Option<R::V2>) {
    let one = R::U32::splat(1);
    let (first, end) = (t.vertex_first, t.vertex_end);
    let first_of = |start: R::U32| R::U32::select(first.lt(start), start.wrapping_sub(one), start);
    let Some(hint) = hint else {
        let j = first_of(walk_start(t.vertices, first, end, x, None));
        return (j, point_at::<R>(t.vertices, j), None);
    };
    let j = *hint.start;
    let [a, b] = *hint.segment;
    // The walk's two comparisons, on vertex start − 1 (the segment's `a` where there is one) and
    // vertex start (its `b`, or its `a` at the list's first vertex).
    let x_at = R::select(first.lt(j), b.x(), a.x());
    let moves = unusable_start(first, end, x, j) | steps_back(first, j, a.x(), x);
    if !(moves | steps_on(end, j, x_at, x)).any() {
        return (first_of(j), a, Some(b));
    }
    let j = first_of(walk_start(t.vertices, first, end, x, Some(hint.start)));
    let (a, b) = (
        point_at::<R>(t.vertices, j),
        point_at::<R>(t.vertices, j + one),
    );
    *hint.segment = [a, b];
    (j, a, Some(b))
}

/// How far (m) above its segment's higher end a circle's lowest point must be for
/// [`clear_above_one_segment`]: far more than the `f32` rounding of a distance at these
/// coordinates (~10⁻⁶ m), so that the walk itself would find no penetration.
pub const CLEAR_MARGIN: f32 = 1e-3;

/// Per lane, whether the circle's walk would find no penetration, known from its first segment
/// `a`→`b` (starting at vertex `j`): the lane walks no segment at all, or this one alone, and the
/// centre lies over it, above its higher end by more than the radius and [`CLEAR_MARGIN`]. Then
/// the centre is outside the ground and farther than the radius from the segment. A knee or a
/// trunk corner is so nearly always; when every lane's is, the walk is skipped.
#[inline(always)]
fn clear_above_one_segment<R: Real>(
    t: &TerrainLanes<R>,
    center: R::V2,
    radius: f32,
    live: R::Mask,
    j: R::U32,
    a: R::V2,
    b: R::V2,
) -> R::Mask {
    let one = R::U32::splat(1);
    let (cx, cz) = (center.x(), center.y());
    let hi = cx + R::splat(radius);
    let walks = live & (j + one).lt(t.vertex_end) & a.x().le(hi);
    let walks_on = (j + one + one).lt(t.vertex_end) & b.x().le(hi);
    let over = a.x().le(cx) & cx.lt(b.x());
    let top = a.y().max(b.y());
    let above = (cz - top).gt(R::splat(radius + CLEAR_MARGIN));
    !walks | (!walks_on & over & above)
}

/// A circle (centre, radius; radius 0 for a point) against each lane's profile polyline: the
/// penetration along the signed distance to the nearest segment, if any. Every lane walks its own
/// segments; a lane whose walk has ended takes no part in the rest.
///
/// The distance's sign (inside the ground or not) is whether the centre lies below the profile's
/// height at its x, from the sloped or level segment `x_a <= x < x_b` that covers it. The side
/// of the nearest segment decides only where no segment covers x (past the polyline's ends): at a
/// block's top corner, the vertical face and the top tie in `f32`, and the face's side would read
/// a centre high above the corner as deep inside.
#[inline(always)]
pub fn circle_vs_profile_lanes<R: Real>(
    t: &TerrainLanes<R>,
    center: R::V2,
    radius: f32,
    hint: Option<SlotHint<'_, R>>,
) -> HitOf<R> {
    let one = R::U32::splat(1);
    let lo = center.x() - R::splat(radius);
    let hi = center.x() + R::splat(radius);
    let (first, end) = (t.vertex_first, t.vertex_end);
    let mut live = !end.wrapping_sub(first).lt(R::U32::splat(2));
    let (mut j, a, mut b_known) = profile_first_segment(t, lo, hint);
    if let Some(b) = b_known
        && clear_above_one_segment(t, center, radius, live, j, a, b).all()
    {
        return HitOf {
            hit: R::Mask::splat(false),
            pen: PenetrationOf {
                depth: R::splat(0.0),
                normal: R::v2(R::splat(0.0), R::splat(1.0)),
            },
            point: center,
        };
    }
    let mut best_d2 = R::splat(f32::INFINITY);
    let mut best_closest = R::v2(R::splat(0.0), R::splat(0.0));
    let mut best_seg = R::v2(R::splat(1.0), R::splat(0.0));
    let (cx, cz) = (center.x(), center.y());
    let mut covered = R::Mask::splat(false);
    let mut below = R::Mask::splat(false);
    // Each segment's end is the next one's start: one gather of each vertex per walk, and none
    // for the first segment when the hint holds it.
    let (mut ax, mut az) = (a.x(), a.y());
    loop {
        live = live & (j + one).lt(end) & ax.le(hi);
        if !live.any() {
            break;
        }
        let (bx, bz) = match b_known.take() {
            Some(b) => (b.x(), b.y()),
            None => vertex_at::<R>(t.vertices, j + one),
        };
        let a = R::v2(ax, az);
        let ab = R::v2(bx, bz) - a;
        let len2 = dot(ab, ab);
        let tt = (dot(center - a, ab) / len2).clamp(R::splat(0.0), R::splat(1.0));
        let closest = a + ab * tt;
        let d2 = length_squared(center - closest);
        let better = live & len2.gt(R::splat(0.0)) & d2.lt(best_d2);
        // Below the segment's line, `cz < az + (bz − az)·(cx − ax)/(bx − ax)`, times `bx − ax > 0`.
        let covers = live & ax.le(cx) & cx.lt(bx);
        let under = ((cz - az) * (bx - ax)).lt((bz - az) * (cx - ax));
        below = (covers & under) | (!covers & below);
        covered = covered | covers;
        best_d2 = R::select(better, d2, best_d2);
        best_closest = select_v2(better, closest, best_closest);
        best_seg = select_v2(better, ab, best_seg);
        (ax, az) = (bx, bz);
        j = R::U32::select(live, j + one, j);
    }
    let found = best_d2.lt(R::splat(f32::INFINITY));
    let d = R::select(found, best_d2.sqrt(), R::splat(1.0));
    let far = d.gt(R::splat(1e-7));
    // The nearest segment's unit normal is read only where no segment covers the centre (for
    // its side) or the centre lies on the segment (for the direction): in most steps no lane's.
    let seg_normal = if (!covered | !far).any() {
        normalize(perp(best_seg))
    } else {
        R::v2(R::splat(0.0), R::splat(1.0))
    };
    let offset = center - best_closest;
    let inside = (covered & below) | (!covered & dot(offset, seg_normal).lt(R::splat(0.0)));
    let r = R::splat(radius);
    let depth = R::select(inside, r + d, r - d);
    // `−offset / d` is `−(offset / d)` exactly (division rounds symmetrically): one division.
    let out = offset / d;
    let normal = select_v2(far, select_v2(inside, -out, out), seg_normal);
    HitOf {
        hit: found & depth.gt(R::splat(0.0)),
        pen: PenetrationOf { depth, normal },
        point: center - normal * r,
    }
}

/// A circle against one profile polyline ([`circle_vs_profile_lanes`] at width 1).
pub fn circle_vs_profile(vertices: &[Vertex], center: Vec2, radius: f32) -> Option<Penetration> {
    let view = TerrainView {
        vertices,
        corners: &[],
        goal_x: 0.0,
    };
    circle_vs_profile_lanes::<f32>(&TerrainLanes::one(&view), center, radius, None)
        .lane(0)
        .map(|(p, _)| p)
}

/// Per lane, the first corner a corner walk from `x` reads (the first at or after `x`) and, with
/// hints, that corner itself: from the hint when no lane's start moves this step (its segment
/// holds corners `start − 1` and `start`), else gathered and kept there.
#[inline(always)]
fn corner_first<R: Real>(
    t: &TerrainLanes<R>,
    x: R,
    hint: Option<SlotHint<'_, R>>,
) -> (R::U32, Option<R::V2>) {
    let one = R::U32::splat(1);
    let (first, end) = (t.corner_first, t.corner_end);
    let Some(hint) = hint else {
        return (walk_start(t.corners, first, end, x, None), None);
    };
    let j = *hint.start;
    let [before, at] = *hint.segment;
    let moves = unusable_start(first, end, x, j) | steps_back(first, j, before.x(), x);
    if !(moves | steps_on(end, j, at.x(), x)).any() {
        return (j, Some(at));
    }
    let j = walk_start(t.corners, first, end, x, Some(hint.start));
    let at = point_at::<R>(t.corners, j);
    *hint.segment = [point_at::<R>(t.corners, j.wrapping_sub(one)), at];
    (j, Some(at))
}

/// A capsule axis `a`→`b` of `radius` against each lane's convex corners: the deepest
/// penetration, and the point on the capsule's surface where it acts.
#[inline(always)]
pub fn capsule_vs_corners_lanes<R: Real>(
    t: &TerrainLanes<R>,
    a: R::V2,
    b: R::V2,
    radius: f32,
    hint: Option<SlotHint<'_, R>>,
) -> HitOf<R> {
    let one = R::U32::splat(1);
    let r = R::splat(radius);
    let lo = a.x().min(b.x()) - r;
    let hi = a.x().max(b.x()) + r;
    let ab = b - a;
    let len2 = dot(ab, ab);
    let mut live = len2.gt(R::splat(0.0));
    let end = t.corner_end;
    let (mut j, mut p_known) = corner_first(t, lo, hint);
    let mut hit = R::Mask::splat(false);
    let mut best_depth = R::splat(0.0);
    let mut best_normal = R::v2(R::splat(0.0), R::splat(1.0));
    let mut best_point = a;
    loop {
        let (px, pz) = match p_known.take() {
            Some(p) => (p.x(), p.y()),
            None => vertex_at::<R>(t.corners, j),
        };
        live = live & j.lt(end) & px.le(hi);
        if !live.any() {
            break;
        }
        let p = R::v2(px, pz);
        let tt = (dot(p - a, ab) / len2).clamp(R::splat(0.0), R::splat(1.0));
        let w = a + ab * tt;
        let off = w - p;
        let d = length(off);
        let depth = r - d;
        let better = live & depth.gt(R::splat(0.0)) & (!hit | depth.gt(best_depth));
        let normal = select_v2(
            d.gt(R::splat(1e-7)),
            off / d,
            R::v2(R::splat(0.0), R::splat(1.0)),
        );
        best_depth = R::select(better, depth, best_depth);
        best_normal = select_v2(better, normal, best_normal);
        best_point = select_v2(better, w - normal * r, best_point);
        hit = hit | better;
        j = R::U32::select(live, j + one, j);
    }
    HitOf {
        hit,
        pen: PenetrationOf {
            depth: best_depth,
            normal: best_normal,
        },
        point: best_point,
    }
}

/// A capsule against one profile's corners ([`capsule_vs_corners_lanes`] at width 1).
pub fn capsule_vs_corners(
    corners: &[Vertex],
    a: Vec2,
    b: Vec2,
    radius: f32,
) -> Option<(Penetration, Vec2)> {
    let view = TerrainView {
        vertices: &[],
        corners,
        goal_x: 0.0,
    };
    capsule_vs_corners_lanes::<f32>(&TerrainLanes::one(&view), a, b, radius, None).lane(0)
}

/// The penalty force of one contact (see the module doc), updating its slip state.
#[inline(always)]
pub fn penalty_force<R: Real>(
    c: &ModelConsts,
    friction: R,
    pen: PenetrationOf<R>,
    v: R::V2,
    slip: &mut R,
) -> R::V2 {
    let n = pen.normal;
    let t = R::v2(n.y(), -n.x());
    let vn = dot(v, n);
    let fn_ = (R::splat(c.contact_stiffness) * pen.depth - R::splat(c.contact_damping) * vn)
        .max(R::splat(0.0));
    let vt = dot(v, t);
    let s = *slip + vt * R::splat(c.dt);
    let ft = -R::splat(c.tangential_stiffness) * s - R::splat(c.tangential_damping) * vt;
    let limit = friction * fn_;
    let sliding = ft.abs().gt(limit);
    let ft = R::select(sliding, limit.copysign(ft), ft);
    *slip = R::select(sliding, -ft / R::splat(c.tangential_stiffness), s);
    n * fn_ + t * ft
}

/// What the contact stage measured: per-slot world forces on the robot and contact bits.
#[derive(Clone, Copy, Debug, Default)]
pub struct ContactForcesOf<R: Real, U: LaneU32 = <R as Real>::U32> {
    /// N, world-frame force of the ground on the robot at each slot.
    pub forces: [R::V2; NCONTACTS],
    /// Bit per slot in contact.
    pub contacts: U,
}

/// One instance's contact forces.
pub type ContactForces = ContactForcesOf<f32, u32>;

impl<R: Real> ContactForcesOf<R> {
    /// The force sensor on leg `i`'s lower link: the ground's force on its shank and foot, world
    /// frame (N). Positive z supports the robot; a shank stopped by an obstacle's face while
    /// swinging forward reads negative x.
    #[inline(always)]
    pub fn leg_force(&self, leg: usize) -> R::V2 {
        self.forces[foot_slot(leg)] + self.forces[shank_slot(leg)]
    }
}

/// Applies one slot's contact: in the lanes that hit, its force on `body` (into `tau` and
/// `out`) and its slip state; in the others, a zero force and a reset slip.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn apply<R: Real>(
    c: &ModelConsts,
    friction: R,
    kin: &KinematicsOf<R>,
    slot: usize,
    body: Body,
    hit: HitOf<R>,
    slip: &mut [R; NCONTACTS],
    out: &mut ContactForcesOf<R>,
    tau: &mut [R; NDOF],
) -> R::V2 {
    let zero = R::v2(R::splat(0.0), R::splat(0.0));
    if !hit.hit.any() {
        slip[slot] = R::splat(0.0);
        out.forces[slot] = zero;
        return zero;
    }
    let v = point_velocity(kin, body, hit.point);
    let mut s = slip[slot];
    let f = penalty_force(c, friction, hit.pen, v, &mut s);
    slip[slot] = R::select(hit.hit, s, R::splat(0.0));
    add_point_force_where(kin, body, hit.point, f, hit.hit, tau);
    let f = select_v2(hit.hit, f, zero);
    out.forces[slot] = f;
    out.contacts =
        out.contacts | R::U32::select(hit.hit, R::U32::splat(1 << slot), R::U32::splat(0));
    f
}

/// The steepest ground, as the z component of its normal, on which a loaded foot lies flat and
/// its ankle gives a couple (45°); a step's face or a corner's side gives none.
pub const FOOT_FLAT_MIN_NORMAL_Z: f32 = std::f32::consts::FRAC_1_SQRT_2;

/// Whether the model has an ankle couple at all (`ankle.heel + ankle.toe > 0`); without one the
/// contact stage skips [`ankle_couple`], and the round foot alone is the model of before.
#[inline(always)]
pub fn has_ankle(c: &ModelConsts) -> bool {
    c.heel_length + c.toe_length > 0.0
}

/// N·m, counter-clockwise on leg `leg`'s shank: the passive ankle's couple (see
/// [`crate::model::Ankle`]) from the foot contact `hit` that carries the force `f` (zero where
/// there was none). The spring-damper `−k·sin δ − c·ω`, δ the shank's angle from the inward
/// ground normal (`sin δ = (−n) × shank_dir`), clipped to what the sole's centre of pressure can
/// give: `[−heel·f_n, toe·f_n]`; zero off the ground and on surfaces steeper than 45°.
#[inline(always)]
pub fn ankle_couple<R: Real>(
    c: &ModelConsts,
    leg: &crate::kinematics::LegKinematicsOf<R>,
    hit: &HitOf<R>,
    f: R::V2,
) -> R {
    let n = hit.pen.normal;
    let f_n = dot(f, n).max(R::splat(0.0));
    let flat = hit.hit & n.y().gt(R::splat(FOOT_FLAT_MIN_NORMAL_Z));
    let sin_delta = crate::kinematics::cross(-n, leg.shank_dir);
    let spring =
        -(R::splat(c.ankle_stiffness) * sin_delta) - R::splat(c.ankle_damping) * leg.shank_rate;
    let couple = spring.clamp(
        -(R::splat(c.heel_length) * f_n),
        R::splat(c.toe_length) * f_n,
    );
    R::select(flat, couple, R::splat(0.0))
}

/// Adds a couple `t` on leg `leg`'s shank to `tau`: the shank's absolute angle is
/// `pitch + hip − knee`, so its angular Jacobian is `(0, 0, 1, 1, −1)`.
#[inline(always)]
pub fn add_shank_couple<R: Real>(leg: usize, t: R, tau: &mut [R; NDOF]) {
    tau[2] += t;
    tau[crate::model::hip_index(leg)] += t;
    tau[crate::model::knee_index(leg)] -= t;
}

/// The contact stage: finds every contact, computes its force, adds the generalised forces to
/// `tau` and returns the per-slot forces for the sensors. `terrain` holds each lane's terrain and
/// `friction` its ground's μ; `hints`, if given, where each slot's terrain walk started last step
/// (see [`ContactHints`]).
#[inline(always)]
pub fn contact_forces<R: Real>(
    c: &ModelConsts,
    friction: R,
    terrain: &TerrainLanes<R>,
    kin: &KinematicsOf<R>,
    slip: &mut [R; NCONTACTS],
    tau: &mut [R; NDOF],
    hints: Option<&mut ContactHints<R>>,
) -> ContactForcesOf<R> {
    let mut out = ContactForcesOf::<R>::default();
    contact_forces_into(c, friction, terrain, kin, slip, tau, hints, &mut out);
    out
}

/// [`contact_forces`] into `out`, every word of which it writes: the lane step's form, which
/// neither clears nor copies the 2 KB of a chunk's forces.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn contact_forces_into<R: Real>(
    c: &ModelConsts,
    friction: R,
    terrain: &TerrainLanes<R>,
    kin: &KinematicsOf<R>,
    slip: &mut [R; NCONTACTS],
    tau: &mut [R; NDOF],
    mut hints: Option<&mut ContactHints<R>>,
    out: &mut ContactForcesOf<R>,
) {
    out.contacts = R::U32::splat(0);
    for i in 0..NLEGS {
        let l = &kin.legs[i];
        let h = slot_hint(&mut hints, foot_slot(i));
        let foot = circle_vs_profile_lanes(terrain, l.foot, c.foot_radius, h);
        let f = apply(
            c,
            friction,
            kin,
            foot_slot(i),
            Body::Shank(i),
            foot,
            slip,
            out,
            tau,
        );
        if has_ankle(c) {
            let couple = ankle_couple(c, l, &foot, f);
            add_shank_couple(i, couple, tau);
        }
        let h = slot_hint(&mut hints, knee_slot(i));
        let knee = circle_vs_profile_lanes(terrain, l.knee, c.knee_radius, h);
        apply(
            c,
            friction,
            kin,
            knee_slot(i),
            Body::Thigh(i),
            knee,
            slip,
            out,
            tau,
        );
        // The shank capsule stops short of the foot circle, which covers the foot's own region.
        let shank_end = l.foot - l.shank_dir * R::splat(c.foot_radius);
        let h = slot_hint(&mut hints, shank_slot(i));
        let shank = capsule_vs_corners_lanes(terrain, l.knee, shank_end, c.shank_radius, h);
        apply(
            c,
            friction,
            kin,
            shank_slot(i),
            Body::Shank(i),
            shank,
            slip,
            out,
            tau,
        );
    }
    for j in 0..4 {
        let h = slot_hint(&mut hints, trunk_slot(j));
        let corner = circle_vs_profile_lanes(terrain, trunk_corner(c, kin, j), 0.0, h);
        apply(
            c,
            friction,
            kin,
            trunk_slot(j),
            Body::Trunk,
            corner,
            slip,
            out,
            tau,
        );
    }
}
