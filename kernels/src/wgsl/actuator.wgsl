// Mirror of engine/src/actuator.rs: torque limits, Joule power, motor damping, knee end stops.

/// Clips commanded torques to the motors' limits into `out`; returns the Joule power (W).
fn actuators(
    command: ptr<function, array<vec2<f32>, NLEGS>>,
    out: ptr<function, array<vec2<f32>, NLEGS>>,
) -> f32 {
    var power = 0.0;
    for (var i = 0u; i < NLEGS; i++) {
        let th = clamp((*command)[i].x, -c.hip_torque_limit, c.hip_torque_limit);
        let tk = clamp((*command)[i].y, -c.knee_torque_limit, c.knee_torque_limit);
        power += th * th * c.hip_joule_per_torque2 + tk * tk * c.knee_joule_per_torque2;
        (*out)[i] = vec2<f32>(th, tk);
    }
    return power;
}

/// The passive joint forces: knee end stops and the explicit part of the motors' damping.
fn passive(
    q: ptr<function, array<f32, NDOF>>,
    qd: ptr<function, array<f32, NDOF>>,
    tau: ptr<function, array<f32, NDOF>>,
) {
    for (var i = 0u; i < NLEGS; i++) {
        let h = hip_index(i);
        let k = knee_index(i);
        (*tau)[h] -= c.hip_damping * (*qd)[h];
        (*tau)[k] -= c.knee_damping * (*qd)[k];
        let angle = (*q)[k];
        if angle < c.knee_min {
            (*tau)[k] += max(c.knee_limit_stiffness * (c.knee_min - angle) - c.knee_limit_damping * (*qd)[k], 0.0);
        } else if angle > c.knee_max {
            (*tau)[k] += min(c.knee_limit_stiffness * (c.knee_max - angle) - c.knee_limit_damping * (*qd)[k], 0.0);
        }
    }
}
