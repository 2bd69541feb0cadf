//! Forward kinematics of the planar tree, and point velocities and force mappings on it.
//!
//! The sagittal plane is (x forward, z up); vectors are `glam::Vec2` with `.y` holding z. All
//! angles are counter-clockwise positive in that plane (from +x toward +z), so:
//! - `pitch` > 0 is nose up;
//! - a hip angle > 0 swings the foot forward (the paper's θ > 0: hip flexion, Fig. 1b);
//! - a knee angle > 0 is flexion, folding the shank backward (clockwise).
//!
//! The thigh's absolute angle from the downward vertical is `pitch + hip`, the shank's is
//! `pitch + hip − knee`. A direction at absolute angle φ from the downward vertical is
//! `(sin φ, −cos φ)`.

use crate::model::{ModelConsts, NLEGS, hip_index, knee_index};
use crate::real::{LaneVec2, Real, sin_cos};
use glam::Vec2;

/// The counter-clockwise perpendicular: `perp(v) = (−v.z, v.x)`; `perp(r)·f = r × f`.
#[inline(always)]
pub fn perp<V: LaneVec2>(v: V) -> V {
    V::new(-v.y(), v.x())
}

/// 2-D cross product `a × b = a.x b.z − a.z b.x` (the moment of `b` applied at lever `a`).
#[inline(always)]
pub fn cross<V: LaneVec2>(a: V, b: V) -> V::S {
    a.x() * b.y() - a.y() * b.x()
}

/// Unit direction at absolute angle `phi` from the downward vertical.
#[inline(always)]
pub fn down_dir<R: Real>(phi: R) -> R::V2 {
    let (s, c) = sin_cos(phi);
    R::v2(s, -c)
}

/// Which rigid body a point belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Body {
    /// The trunk.
    Trunk,
    /// Leg i's thigh.
    Thigh(usize),
    /// Leg i's shank (with its foot).
    Shank(usize),
}

impl Body {
    /// The body's kind as the kernels code it (`BODY_*`, the leg index passed beside it).
    pub const fn code(self) -> u32 {
        match self {
            Body::Trunk => 0,
            Body::Thigh(_) => 1,
            Body::Shank(_) => 2,
        }
    }
}

/// Positions and rates of one leg (of one instance, or of a chunk's lanes).
#[derive(Clone, Copy, Debug, Default)]
pub struct LegKinematicsOf<R: Real> {
    /// Hip joint, world frame.
    pub hip: R::V2,
    /// Knee joint.
    pub knee: R::V2,
    /// Centre of the round foot.
    pub foot: R::V2,
    /// Unit vector hip → knee.
    pub thigh_dir: R::V2,
    /// Unit vector knee → foot.
    pub shank_dir: R::V2,
    /// rad/s, absolute angular velocity of the thigh.
    pub thigh_rate: R,
    /// rad/s, absolute angular velocity of the shank.
    pub shank_rate: R,
}

/// One instance's leg kinematics.
pub type LegKinematics = LegKinematicsOf<f32>;

/// The whole robot's kinematics at one state.
#[derive(Clone, Copy, Debug, Default)]
pub struct KinematicsOf<R: Real> {
    /// Trunk centre of mass.
    pub base: R::V2,
    /// Trunk linear velocity.
    pub base_vel: R::V2,
    /// Trunk pitch, rad.
    pub pitch: R,
    /// Trunk pitch rate, rad/s (the gyro).
    pub pitch_rate: R,
    /// Trunk x axis in the world (cos pitch, sin pitch).
    pub axis: R::V2,
    /// Per leg.
    pub legs: [LegKinematicsOf<R>; NLEGS],
}

/// One instance's kinematics.
pub type Kinematics = KinematicsOf<f32>;

/// Leg `i`'s joints and link rates, on the trunk at `base` with x axis `axis` and pitch `pitch`.
#[inline(always)]
fn leg_kinematics<R: Real>(
    c: &ModelConsts,
    q: &[R],
    qd: &[R],
    base: R::V2,
    axis: R::V2,
    pitch: R,
    i: usize,
) -> LegKinematicsOf<R> {
    let h = q[hip_index(i)];
    let k = q[knee_index(i)];
    let phi1 = pitch + h;
    let phi2 = phi1 - k;
    let hip = base + axis * R::splat(c.hip_x[i]);
    let thigh_dir = down_dir(phi1);
    let knee = hip + thigh_dir * R::splat(c.thigh_length);
    let shank_dir = down_dir(phi2);
    let foot = knee + shank_dir * R::splat(c.shank_length);
    let thigh_rate = qd[2] + qd[hip_index(i)];
    let shank_rate = thigh_rate - qd[knee_index(i)];
    LegKinematicsOf {
        hip,
        knee,
        foot,
        thigh_dir,
        shank_dir,
        thigh_rate,
        shank_rate,
    }
}

/// Forward kinematics: positions of every joint and rates of every link.
#[inline(always)]
pub fn kinematics<R: Real>(c: &ModelConsts, q: &[R], qd: &[R]) -> KinematicsOf<R> {
    let base = R::v2(q[0], q[1]);
    let base_vel = R::v2(qd[0], qd[1]);
    let pitch = q[2];
    let (s, co) = sin_cos(pitch);
    let axis = R::v2(co, s);
    // An array of the legs themselves, not a cleared one filled in: the clear was a 3 KB memset
    // per chunk step. (The type fails to compile if NLEGS changes.)
    let legs: [LegKinematicsOf<R>; NLEGS] = [
        leg_kinematics(c, q, qd, base, axis, pitch, 0),
        leg_kinematics(c, q, qd, base, axis, pitch, 1),
        leg_kinematics(c, q, qd, base, axis, pitch, 2),
        leg_kinematics(c, q, qd, base, axis, pitch, 3),
    ];
    KinematicsOf {
        base,
        base_vel,
        pitch,
        pitch_rate: qd[2],
        axis,
        legs,
    }
}

/// Trunk corner `j` in the world: 0 front-bottom, 1 rear-bottom, 2 front-top, 3 rear-top.
#[inline(always)]
pub fn trunk_corner<R: Real>(c: &ModelConsts, kin: &KinematicsOf<R>, j: usize) -> R::V2 {
    let sx = if j.is_multiple_of(2) {
        c.trunk_half_length
    } else {
        -c.trunk_half_length
    };
    let sz = if j < 2 {
        -c.trunk_half_height
    } else {
        c.trunk_half_height
    };
    kin.base + kin.axis * R::splat(sx) + perp(kin.axis) * R::splat(sz)
}

/// Velocity of the material point of `body` that is at world position `p` now.
#[inline(always)]
pub fn point_velocity<R: Real>(kin: &KinematicsOf<R>, body: Body, p: R::V2) -> R::V2 {
    match body {
        Body::Trunk => kin.base_vel + perp(p - kin.base) * kin.pitch_rate,
        Body::Thigh(i) => {
            let l = &kin.legs[i];
            kin.base_vel + perp(l.hip - kin.base) * kin.pitch_rate + perp(p - l.hip) * l.thigh_rate
        }
        Body::Shank(i) => {
            let l = &kin.legs[i];
            kin.base_vel
                + perp(l.hip - kin.base) * kin.pitch_rate
                + perp(l.knee - l.hip) * l.thigh_rate
                + perp(p - l.knee) * l.shank_rate
        }
    }
}

/// Adds the generalised force of a world force `f` applied at point `p` of `body` to `tau`
/// (the transpose of the point's Jacobian times `f`).
#[inline(always)]
pub fn add_point_force<R: Real>(
    kin: &KinematicsOf<R>,
    body: Body,
    p: R::V2,
    f: R::V2,
    tau: &mut [R],
) {
    tau[0] += f.x();
    tau[1] += f.y();
    tau[2] += cross(p - kin.base, f);
    match body {
        Body::Trunk => {}
        Body::Thigh(i) => {
            tau[hip_index(i)] += cross(p - kin.legs[i].hip, f);
        }
        Body::Shank(i) => {
            let l = &kin.legs[i];
            tau[hip_index(i)] += cross(p - l.hip, f);
            tau[knee_index(i)] -= cross(p - l.knee, f);
        }
    }
}

/// [`add_point_force`] in the lanes of `m` only (the others' `tau` untouched).
#[inline(always)]
pub fn add_point_force_where<R: Real>(
    kin: &KinematicsOf<R>,
    body: Body,
    p: R::V2,
    f: R::V2,
    m: R::Mask,
    tau: &mut [R],
) {
    let add = |t: &mut R, d: R| *t = R::select(m, *t + d, *t);
    add(&mut tau[0], f.x());
    add(&mut tau[1], f.y());
    add(&mut tau[2], cross(p - kin.base, f));
    match body {
        Body::Trunk => {}
        Body::Thigh(i) => {
            add(&mut tau[hip_index(i)], cross(p - kin.legs[i].hip, f));
        }
        Body::Shank(i) => {
            let l = &kin.legs[i];
            add(&mut tau[hip_index(i)], cross(p - l.hip, f));
            let t = &mut tau[knee_index(i)];
            *t = R::select(m, *t - cross(p - l.knee, f), *t);
        }
    }
}

/// The scalar `Vec2` of lane `i` of a 2-vector.
#[inline(always)]
pub fn lane_vec2<R: Real>(v: R::V2, i: usize) -> Vec2 {
    Vec2::new(v.x().lane(i), v.y().lane(i))
}
