// Mirror of engine/src/kinematics.rs: forward kinematics of the planar tree, point velocities
// and force mappings. Vectors are vec2<f32> with .y holding z.

/// The counter-clockwise perpendicular: perp(v) = (-v.z, v.x).
fn perp(v: vec2<f32>) -> vec2<f32> {
    return vec2<f32>(-v.y, v.x);
}

/// 2-D cross product a × b = a.x b.z − a.z b.x (the engine's `cross`; WGSL's is 3-D).
fn cross2(a: vec2<f32>, b: vec2<f32>) -> f32 {
    return a.x * b.y - a.y * b.x;
}

/// Unit direction at absolute angle `phi` from the downward vertical.
fn down_dir(phi: f32) -> vec2<f32> {
    return vec2<f32>(sin(phi), -cos(phi));
}

// The engine's `Body` enum, which rigid body a point belongs to (with a leg index), is
// BODY_TRUNK, BODY_THIGH, BODY_SHANK: generated from `Body::code`.

struct LegKinematics {
    hip: vec2<f32>,
    knee: vec2<f32>,
    foot: vec2<f32>,
    thigh_dir: vec2<f32>,
    shank_dir: vec2<f32>,
    thigh_rate: f32,
    shank_rate: f32,
}

struct Kinematics {
    base: vec2<f32>,
    base_vel: vec2<f32>,
    pitch: f32,
    pitch_rate: f32,
    axis: vec2<f32>,
    legs: array<LegKinematics, 4>,
}

/// Forward kinematics: positions of every joint and rates of every link.
fn kinematics(q: ptr<function, array<f32, NDOF>>, qd: ptr<function, array<f32, NDOF>>) -> Kinematics {
    var kin: Kinematics;
    kin.base = vec2<f32>((*q)[0], (*q)[1]);
    kin.base_vel = vec2<f32>((*qd)[0], (*qd)[1]);
    let pitch = (*q)[2];
    kin.pitch = pitch;
    kin.pitch_rate = (*qd)[2];
    kin.axis = vec2<f32>(cos(pitch), sin(pitch));
    for (var i = 0u; i < NLEGS; i++) {
        let h = (*q)[hip_index(i)];
        let k = (*q)[knee_index(i)];
        let phi1 = pitch + h;
        let phi2 = phi1 - k;
        let hip = kin.base + kin.axis * c.hip_x[i];
        let thigh_dir = down_dir(phi1);
        let knee = hip + thigh_dir * c.thigh_length;
        let shank_dir = down_dir(phi2);
        let foot = knee + shank_dir * c.shank_length;
        let thigh_rate = (*qd)[2] + (*qd)[hip_index(i)];
        let shank_rate = thigh_rate - (*qd)[knee_index(i)];
        kin.legs[i] = LegKinematics(hip, knee, foot, thigh_dir, shank_dir, thigh_rate, shank_rate);
    }
    return kin;
}

/// Trunk corner `j` in the world: 0 front-bottom, 1 rear-bottom, 2 front-top, 3 rear-top.
fn trunk_corner(kin: ptr<function, Kinematics>, j: u32) -> vec2<f32> {
    let sx = select(-c.trunk_half_length, c.trunk_half_length, j % 2u == 0u);
    let sz = select(c.trunk_half_height, -c.trunk_half_height, j < 2u);
    return (*kin).base + (*kin).axis * sx + perp((*kin).axis) * sz;
}

/// Velocity of the material point of `body` (of leg `leg`) that is at world position `p` now.
fn point_velocity(kin: ptr<function, Kinematics>, body: u32, leg: u32, p: vec2<f32>) -> vec2<f32> {
    let base = (*kin).base;
    if body == BODY_TRUNK {
        return (*kin).base_vel + perp(p - base) * (*kin).pitch_rate;
    }
    let l = (*kin).legs[leg];
    if body == BODY_THIGH {
        return (*kin).base_vel + perp(l.hip - base) * (*kin).pitch_rate + perp(p - l.hip) * l.thigh_rate;
    }
    return (*kin).base_vel
        + perp(l.hip - base) * (*kin).pitch_rate
        + perp(l.knee - l.hip) * l.thigh_rate
        + perp(p - l.knee) * l.shank_rate;
}

/// Adds the generalised force of a world force `f` applied at point `p` of `body` to `tau`.
fn add_point_force(
    kin: ptr<function, Kinematics>,
    body: u32,
    leg: u32,
    p: vec2<f32>,
    f: vec2<f32>,
    tau: ptr<function, array<f32, NDOF>>,
) {
    (*tau)[0] += f.x;
    (*tau)[1] += f.y;
    (*tau)[2] += cross2(p - (*kin).base, f);
    if body == BODY_THIGH {
        (*tau)[hip_index(leg)] += cross2(p - (*kin).legs[leg].hip, f);
    } else if body == BODY_SHANK {
        let l = (*kin).legs[leg];
        (*tau)[hip_index(leg)] += cross2(p - l.hip, f);
        (*tau)[knee_index(leg)] -= cross2(p - l.knee, f);
    }
}
