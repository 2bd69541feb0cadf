//! The motors and the knees' end stops: from commanded joint torques to the torques the joints
//! feel, and the Joule loss in the windings.
//!
//! Each joint's motor is a DC motor behind a gearbox (the paper: ratio 40). The commanded torque
//! is clipped to the motor's torque limit and delivered at the joint; the winding current is
//! `i = τ/(G·K_t)` and the Joule power `R·i²`. The reflected rotor inertia sits on the joint's
//! diagonal of the mass matrix, and the viscous damping `−d·q̇` is integrated implicitly by the
//! dynamics stage (both in [`crate::dynamics`]).

use crate::model::{ModelConsts, NDOF, NLEGS, hip_index, knee_index};

/// Joint torques per leg: `[hip, knee]`.
pub type JointTorques = [[f32; 2]; NLEGS];

/// Clips commanded torques to the motors' limits; returns the delivered torques and the total
/// Joule power (W) of the eight windings.
#[inline]
pub fn actuators(c: &ModelConsts, command: &JointTorques) -> (JointTorques, f32) {
    let mut out = [[0.0f32; 2]; NLEGS];
    let mut power = 0.0f32;
    for i in 0..NLEGS {
        let th = command[i][0].clamp(-c.hip_torque_limit, c.hip_torque_limit);
        let tk = command[i][1].clamp(-c.knee_torque_limit, c.knee_torque_limit);
        power += th * th * c.hip_joule_per_torque2 + tk * tk * c.knee_joule_per_torque2;
        out[i] = [th, tk];
    }
    (out, power)
}

/// The passive joint forces: hip and knee end stops (a one-sided spring-damper outside
/// `[knee_min, knee_max]`) and the explicit part of the motors' viscous damping, `−d·q̇ₙ` (the
/// implicit part, `−d·dt·q̈`, is on the mass matrix's diagonal). Adds them to `tau`.
#[inline]
pub fn passive(c: &ModelConsts, q: &[f32; NDOF], qd: &[f32; NDOF], tau: &mut [f32; NDOF]) {
    for i in 0..NLEGS {
        let (h, k) = (hip_index(i), knee_index(i));
        tau[h] -= c.hip_damping * qd[h];
        tau[k] -= c.knee_damping * qd[k];
        tau[h] += end_stop(
            q[h],
            qd[h],
            [c.hip_min, c.hip_max],
            c.hip_limit_stiffness,
            c.hip_limit_damping,
        );
        tau[k] += end_stop(
            q[k],
            qd[k],
            [c.knee_min, c.knee_max],
            c.knee_limit_stiffness,
            c.knee_limit_damping,
        );
    }
}

/// A joint's end stop: a one-sided spring-damper that pushes the angle back inside `[min, max]`
/// and never pulls it out.
#[inline(always)]
pub fn end_stop(angle: f32, rate: f32, [min, max]: [f32; 2], stiffness: f32, damping: f32) -> f32 {
    if angle < min {
        (stiffness * (min - angle) - damping * rate).max(0.0)
    } else if angle > max {
        (stiffness * (max - angle) - damping * rate).min(0.0)
    } else {
        0.0
    }
}
