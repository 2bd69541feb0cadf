//! Whole-body quantities computed body by body from the kinematics, independently of the mass
//! matrix: centre of mass, kinetic and potential energy, linear and angular momentum. The physics
//! tests hold the dynamics against these.

use crate::kinematics::{Body, cross, kinematics, point_velocity};
use crate::model::{ModelConsts, NDOF, NLEGS, hip_index, knee_index};
use glam::Vec2;

/// One rigid body's mass properties and motion.
#[derive(Clone, Copy, Debug)]
pub struct BodyMotion {
    /// kg.
    pub mass: f32,
    /// kg·m² about its centre of mass.
    pub inertia: f32,
    /// Centre of mass, world.
    pub com: Vec2,
    /// Velocity of the centre of mass.
    pub velocity: Vec2,
    /// Absolute angular velocity, rad/s.
    pub rate: f32,
}

/// The nine bodies (trunk, then thigh and shank of each leg).
pub fn bodies(c: &ModelConsts, q: &[f32; NDOF], qd: &[f32; NDOF]) -> [BodyMotion; 1 + 2 * NLEGS] {
    let kin = kinematics(c, q, qd);
    let mut out = [BodyMotion {
        mass: c.trunk_mass,
        inertia: c.trunk_inertia,
        com: kin.base,
        velocity: kin.base_vel,
        rate: kin.pitch_rate,
    }; 1 + 2 * NLEGS];
    for i in 0..NLEGS {
        let l = &kin.legs[i];
        let pt = l.hip + l.thigh_dir * c.thigh_com;
        let ps = l.knee + l.shank_dir * c.shank_com;
        out[1 + 2 * i] = BodyMotion {
            mass: c.thigh_mass,
            inertia: c.thigh_inertia,
            com: pt,
            velocity: point_velocity(&kin, Body::Thigh(i), pt),
            rate: l.thigh_rate,
        };
        out[2 + 2 * i] = BodyMotion {
            mass: c.shank_mass,
            inertia: c.shank_inertia,
            com: ps,
            velocity: point_velocity(&kin, Body::Shank(i), ps),
            rate: l.shank_rate,
        };
    }
    out
}

/// The whole robot's centre of mass.
pub fn center_of_mass(c: &ModelConsts, q: &[f32; NDOF]) -> Vec2 {
    let b = bodies(c, q, &[0.0; NDOF]);
    let m: f32 = b.iter().map(|b| b.mass).sum();
    b.iter().map(|b| b.com * b.mass).sum::<Vec2>() / m
}

/// `(kinetic, potential)` energy in J: the bodies' translational and rotational energy plus the
/// motor rotors' (reflected inertia × joint rate²/2), and gravity's potential above z = 0.
pub fn mechanical_energy(c: &ModelConsts, q: &[f32; NDOF], qd: &[f32; NDOF]) -> (f64, f64) {
    let mut kinetic = 0.0f64;
    let mut potential = 0.0f64;
    for b in bodies(c, q, qd) {
        kinetic += 0.5 * b.mass as f64 * (b.velocity.length_squared() as f64)
            + 0.5 * b.inertia as f64 * (b.rate as f64).powi(2);
        potential += b.mass as f64 * c.gravity as f64 * b.com.y as f64;
    }
    for i in 0..NLEGS {
        kinetic += 0.5 * c.hip_armature as f64 * (qd[hip_index(i)] as f64).powi(2)
            + 0.5 * c.knee_armature as f64 * (qd[knee_index(i)] as f64).powi(2);
    }
    (kinetic, potential)
}

/// `(linear momentum, angular momentum about the whole robot's centre of mass)` of the bodies.
pub fn momentum(c: &ModelConsts, q: &[f32; NDOF], qd: &[f32; NDOF]) -> (Vec2, f32) {
    let b = bodies(c, q, qd);
    let m: f32 = b.iter().map(|b| b.mass).sum();
    let g = b.iter().map(|b| b.com * b.mass).sum::<Vec2>() / m;
    let p = b.iter().map(|b| b.velocity * b.mass).sum::<Vec2>();
    let l = b
        .iter()
        .map(|b| b.mass * cross(b.com - g, b.velocity) + b.inertia * b.rate)
        .sum();
    (p, l)
}
