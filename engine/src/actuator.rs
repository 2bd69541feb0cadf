//! The motors and the knees' end stops: from commanded joint torques to the torques the joints
//! feel, and the Joule loss in the windings.
//!
//! Each joint's motor is a DC motor behind a gearbox (the paper: ratio 40). The commanded torque
//! is clipped to the motor's torque limit and delivered at the joint; the winding current is
//! `i = τ/(G·K_t)` and the Joule power `R·i²`. The reflected rotor inertia sits on the joint's
//! diagonal of the mass matrix, and the viscous damping `−d·q̇` is integrated implicitly by the
//! dynamics stage (both in [`crate::dynamics`]).

use crate::model::{ModelConsts, NDOF, NLEGS, hip_index, knee_index};
use crate::real::Real;

/// Joint torques per leg: `[hip, knee]`, of one instance or of a chunk's lanes.
pub type JointTorquesOf<R> = [[R; 2]; NLEGS];

/// Joint torques per leg of one instance.
pub type JointTorques = JointTorquesOf<f32>;

/// Clips commanded torques to the motors' limits; returns the delivered torques and the total
/// Joule power (W) of the eight windings.
#[inline(always)]
pub fn actuators<R: Real>(c: &ModelConsts, command: &JointTorquesOf<R>) -> (JointTorquesOf<R>, R) {
    let k = R::splat;
    let mut out = [[k(0.0); 2]; NLEGS];
    let mut power = k(0.0);
    for i in 0..NLEGS {
        let th = command[i][0].clamp(k(-c.hip_torque_limit), k(c.hip_torque_limit));
        let tk = command[i][1].clamp(k(-c.knee_torque_limit), k(c.knee_torque_limit));
        power += th * th * k(c.hip_joule_per_torque2) + tk * tk * k(c.knee_joule_per_torque2);
        out[i] = [th, tk];
    }
    (out, power)
}

/// The passive joint forces: hip and knee end stops (a one-sided spring-damper outside
/// `[knee_min, knee_max]`) and the explicit part of the motors' viscous damping, `−d·q̇ₙ` (the
/// implicit part, `−d·dt·q̈`, is on the mass matrix's diagonal). Adds them to `tau`.
#[inline(always)]
pub fn passive<R: Real>(c: &ModelConsts, q: &[R; NDOF], qd: &[R; NDOF], tau: &mut [R; NDOF]) {
    let k = R::splat;
    for i in 0..NLEGS {
        let (h, kn) = (hip_index(i), knee_index(i));
        tau[h] -= k(c.hip_damping) * qd[h];
        tau[kn] -= k(c.knee_damping) * qd[kn];
        tau[h] += end_stop(
            q[h],
            qd[h],
            [k(c.hip_min), k(c.hip_max)],
            k(c.hip_limit_stiffness),
            k(c.hip_limit_damping),
        );
        tau[kn] += end_stop(
            q[kn],
            qd[kn],
            [k(c.knee_min), k(c.knee_max)],
            k(c.knee_limit_stiffness),
            k(c.knee_limit_damping),
        );
    }
}

/// A joint's end stop: a one-sided spring-damper that pushes the angle back inside `[min, max]`
/// and never pulls it out.
#[inline(always)]
pub fn end_stop<R: Real>(angle: R, rate: R, [min, max]: [R; 2], stiffness: R, damping: R) -> R {
    let zero = R::splat(0.0);
    let below = (stiffness * (min - angle) - damping * rate).max(zero);
    let above = (stiffness * (max - angle) - damping * rate).min(zero);
    R::select(angle.lt(min), below, R::select(angle.gt(max), above, zero))
}
