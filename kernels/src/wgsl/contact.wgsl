// Mirror of engine/src/contact.rs (and the lookups of terrains/src/profile.rs): geometry queries
// against the terrain polyline and its convex corners, and the penalty forces.

/// A penetration (the engine's `Option<Penetration>`: `hit` false is `None`).
struct Penetration {
    hit: bool,
    /// m, > 0.
    depth: f32,
    /// Unit normal, out of the ground.
    normal: vec2<f32>,
}

/// A penetration and the point where it acts (the engine's `Option<(Penetration, Vec2)>`).
struct Hit {
    pen: Penetration,
    point: vec2<f32>,
}

fn no_penetration() -> Penetration {
    return Penetration(false, 0.0, vec2<f32>(0.0, 0.0));
}

fn point_at(i: u32) -> vec2<f32> {
    let v = terrain_points[i];
    return vec2<f32>(v.x, v.z);
}

/// Smallest index `i` in `0..count` with `points[first + i].x >= x`, or `count` if none (binary
/// search; the points are sorted by x). A NaN `x` gives 0.
fn first_vertex_at_or_after(first: u32, count: u32, x: f32) -> u32 {
    var lo = 0u;
    var hi = count;
    while lo < hi {
        let mid = lo + (hi - lo) / 2u;
        if terrain_points[first + mid].x < x {
            lo = mid + 1u;
        } else {
            hi = mid;
        }
    }
    if lo < hi {
        loop_cut = true;
    }
    return lo;
}

/// Mirror of `terrains::height_on`: the surface height of the polyline `points[first..first +
/// count]` at `x`, linear between vertices; at a vertical face the highest vertex at `x`; before
/// the first / after the last vertex the first / last height; 0 for an empty polyline.
fn height_on(first: u32, count: u32, x: f32) -> f32 {
    if count == 0u {
        return 0.0;
    }
    let i = first_vertex_at_or_after(first, count, x);
    if i == count {
        return terrain_points[first + count - 1u].z;
    }
    let b = terrain_points[first + i];
    if b.x == x {
        var z = b.z;
        for (var j = i + 1u; j < count && terrain_points[first + j].x == x; j++) {
            z = max(z, terrain_points[first + j].z);
        }
        return z;
    }
    if i == 0u {
        return b.z;
    }
    let a = terrain_points[first + i - 1u];
    return a.z + (b.z - a.z) * ((x - a.x) / (b.x - a.x));
}

/// A circle (centre, radius; radius 0 for a point) against the profile polyline
/// `points[first..first + n]`: the penetration along the signed distance to the nearest segment.
/// Inside is the centre below the height of the segment `a.x <= x < b.x` that covers its x; the
/// nearest segment's side decides only where none covers it.
fn circle_vs_profile(first: u32, n: u32, center: vec2<f32>, radius: f32) -> Penetration {
    if n < 2u {
        return no_penetration();
    }
    let hi = center.x + radius;
    var j = first_vertex_at_or_after(first, n, center.x - radius);
    if j > 0u {
        j -= 1u;
    }
    // The engine starts from best_d2 = +inf; WGSL has no infinity literal, so `found` says
    // whether best_d2 holds a distance yet (the same choice for every finite d2).
    var found = false;
    var best_d2 = 0.0;
    var best_closest = vec2<f32>(0.0, 0.0);
    var best_seg = vec2<f32>(1.0, 0.0);
    var covered = false;
    var below = false;
    var done = false;
    while j + 1u < n {
        let a = point_at(first + j);
        if a.x > hi {
            done = true;
            break;
        }
        let b = point_at(first + j + 1u);
        let ab = b - a;
        let len2 = dot(ab, ab);
        if len2 > 0.0 {
            let t = clamp(dot(center - a, ab) / len2, 0.0, 1.0);
            let closest = a + ab * t;
            let off = center - closest;
            let d2 = dot(off, off);
            if !found || d2 < best_d2 {
                found = true;
                best_d2 = d2;
                best_closest = closest;
                best_seg = ab;
            }
        }
        // Below the segment's line, times b.x − a.x > 0 (the engine's product form).
        if a.x <= center.x && center.x < b.x {
            covered = true;
            below = (center.y - a.y) * (b.x - a.x) < (b.y - a.y) * (center.x - a.x);
        }
        j += 1u;
    }
    if !done && j + 1u < n {
        loop_cut = true;
    }
    if !found || !is_finite_bits(best_d2) {
        return no_penetration();
    }
    let sn = perp(best_seg);
    // glam's normalize: v * (1 / |v|).
    let seg_normal = sn * (1.0 / sqrt(dot(sn, sn)));
    let d = sqrt(best_d2);
    let offset = center - best_closest;
    var inside = dot(offset, seg_normal) < 0.0;
    if covered {
        inside = below;
    }
    let depth = select(radius - d, radius + d, inside);
    if depth <= 0.0 {
        return no_penetration();
    }
    var normal = seg_normal;
    if d > 1e-7 {
        normal = select(offset / d, -offset / d, inside);
    }
    return Penetration(true, depth, normal);
}

/// A capsule axis `a`→`b` of `radius` against the convex corners `points[first..first + count]`:
/// the deepest penetration, and the point on the capsule's surface where it acts.
fn capsule_vs_corners(first: u32, count: u32, a: vec2<f32>, b: vec2<f32>, radius: f32) -> Hit {
    var best = Hit(no_penetration(), vec2<f32>(0.0, 0.0));
    let lo = min(a.x, b.x) - radius;
    let hi = max(a.x, b.x) + radius;
    let ab = b - a;
    let len2 = dot(ab, ab);
    if len2 <= 0.0 {
        return best;
    }
    var j = first_vertex_at_or_after(first, count, lo);
    while j < count && terrain_points[first + j].x <= hi {
        let p = point_at(first + j);
        let t = clamp(dot(p - a, ab) / len2, 0.0, 1.0);
        let w = a + ab * t;
        let off = w - p;
        let d = sqrt(dot(off, off));
        let depth = radius - d;
        if depth > 0.0 && (!best.pen.hit || depth > best.pen.depth) {
            var normal = vec2<f32>(0.0, 1.0);
            if d > 1e-7 {
                normal = off / d;
            }
            best = Hit(Penetration(true, depth, normal), w - normal * radius);
        }
        j += 1u;
    }
    if j < count && terrain_points[first + j].x <= hi {
        loop_cut = true;
    }
    return best;
}

/// The penalty force of one contact, updating its slip state `slip[slot]`.
fn penalty_force(
    pen: Penetration,
    v: vec2<f32>,
    slip: ptr<function, array<f32, NCONTACTS>>,
    slot: u32,
) -> vec2<f32> {
    let n = pen.normal;
    let t = vec2<f32>(n.y, -n.x);
    let vn = dot(v, n);
    let f_n = max(c.contact_stiffness * pen.depth - c.contact_damping * vn, 0.0);
    let vt = dot(v, t);
    var s = (*slip)[slot] + vt * c.dt;
    var ft = -c.tangential_stiffness * s - c.tangential_damping * vt;
    let limit = friction() * f_n;
    if abs(ft) > limit {
        // copysign(limit, ft): ft is not zero here.
        ft = select(limit, -limit, ft < 0.0);
        s = -ft / c.tangential_stiffness;
    }
    (*slip)[slot] = s;
    return n * f_n + t * ft;
}

/// What the contact stage measured: per-slot world forces on the robot and contact bits.
struct ContactForces {
    forces: array<vec2<f32>, NCONTACTS>,
    contacts: u32,
}

/// The force sensor on leg `leg`'s lower link: the ground's force on its shank and foot.
fn leg_force(contact: ptr<function, ContactForces>, leg: u32) -> vec2<f32> {
    return (*contact).forces[foot_slot(leg)] + (*contact).forces[shank_slot(leg)];
}

/// Applies one slot's contact and returns its force (zero where there was none).
fn apply(
    kin: ptr<function, Kinematics>,
    slot: u32,
    body: u32,
    leg: u32,
    hit: Hit,
    slip: ptr<function, array<f32, NCONTACTS>>,
    out: ptr<function, ContactForces>,
    tau: ptr<function, array<f32, NDOF>>,
) -> vec2<f32> {
    if hit.pen.hit {
        let v = point_velocity(kin, body, leg, hit.point);
        let f = penalty_force(hit.pen, v, slip, slot);
        add_point_force(kin, body, leg, hit.point, f, tau);
        (*out).forces[slot] = f;
        (*out).contacts |= 1u << slot;
        return f;
    }
    (*slip)[slot] = 0.0;
    return vec2<f32>(0.0, 0.0);
}

/// Whether the model has an ankle couple at all (`ankle.heel + ankle.toe > 0`).
fn has_ankle() -> bool {
    return c.heel_length + c.toe_length > 0.0;
}

/// N·m, counter-clockwise on the shank: the passive ankle's couple from the foot contact `hit`
/// carrying the force `f`, clipped to the sole's centre of pressure; zero off the ground and on
/// surfaces steeper than 45°.
fn ankle_couple(l: LegKinematics, hit: Hit, f: vec2<f32>) -> f32 {
    let n = hit.pen.normal;
    let f_n = max(dot(f, n), 0.0);
    let flat = hit.pen.hit && n.y > FOOT_FLAT_MIN_NORMAL_Z;
    let sin_delta = cross2(-n, l.shank_dir);
    let spring = -(c.ankle_stiffness * sin_delta) - c.ankle_damping * l.shank_rate;
    let couple = clamp(spring, -(c.heel_length * f_n), c.toe_length * f_n);
    return select(0.0, couple, flat);
}

/// Adds a couple `t` on leg `leg`'s shank to `tau` (angular Jacobian (0, 0, 1, 1, −1)).
fn add_shank_couple(leg: u32, t: f32, tau: ptr<function, array<f32, NDOF>>) {
    (*tau)[2] += t;
    (*tau)[hip_index(leg)] += t;
    (*tau)[knee_index(leg)] -= t;
}

/// The engine's `circle` closure: a circle against the profile, acting at its deepest point.
fn circle(center: vec2<f32>, r: f32) -> Hit {
    let pen = circle_vs_profile(terrain.vertex_offset, terrain.vertex_count, center, r);
    return Hit(pen, center - pen.normal * r);
}

/// The contact stage: finds every contact, computes its force, adds the generalised forces to
/// `tau` and fills the per-slot forces for the sensors.
fn contact_forces(
    kin: ptr<function, Kinematics>,
    slip: ptr<function, array<f32, NCONTACTS>>,
    tau: ptr<function, array<f32, NDOF>>,
    out: ptr<function, ContactForces>,
) {
    for (var i = 0u; i < NLEGS; i++) {
        let l = (*kin).legs[i];
        let foot = circle(l.foot, c.foot_radius);
        let f = apply(kin, foot_slot(i), BODY_SHANK, i, foot, slip, out, tau);
        if has_ankle() {
            add_shank_couple(i, ankle_couple(l, foot, f), tau);
        }
        _ = apply(kin, knee_slot(i), BODY_THIGH, i, circle(l.knee, c.knee_radius), slip, out, tau);
        // The shank capsule stops short of the foot circle, which covers the foot's own region.
        let shank_end = l.foot - l.shank_dir * c.foot_radius;
        let shank = capsule_vs_corners(
            terrain.corner_offset,
            terrain.corner_count,
            l.knee,
            shank_end,
            c.shank_radius,
        );
        _ = apply(kin, shank_slot(i), BODY_SHANK, i, shank, slip, out, tau);
    }
    for (var j = 0u; j < 4u; j++) {
        _ = apply(kin, trunk_slot(j), BODY_TRUNK, 0u, circle(trunk_corner(kin, j), 0.0), slip, out, tau);
    }
}
