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

/// The passive joint forces: hip and knee end stops and the explicit part of the motors' damping.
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
        (*tau)[h] += end_stop((*q)[h], (*qd)[h], vec2<f32>(c.hip_min, c.hip_max), c.hip_limit_stiffness, c.hip_limit_damping);
        (*tau)[k] += end_stop((*q)[k], (*qd)[k], vec2<f32>(c.knee_min, c.knee_max), c.knee_limit_stiffness, c.knee_limit_damping);
    }
}

/// A joint's end stop: a one-sided spring-damper back inside `[range.x, range.y]`.
fn end_stop(angle: f32, rate: f32, range: vec2<f32>, stiffness: f32, damping: f32) -> f32 {
    if angle < range.x {
        return max(stiffness * (range.x - angle) - damping * rate, 0.0);
    } else if angle > range.y {
        return min(stiffness * (range.y - angle) - damping * rate, 0.0);
    }
    return 0.0;
}
