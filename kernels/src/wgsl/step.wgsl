// Mirror of engine/src/step.rs: one time step of one instance as the engine's fixed sequence of
// stages, and the entry point that steps one instance per invocation for `run.steps` steps with
// its state in function memory.

/// Finite, tested on the bit pattern (the shader compiler may assume there is no NaN): an
/// exponent field of all ones is NaN or infinity.
fn is_finite_bits(x: f32) -> bool {
    return (bitcast<u32>(x) & 0x7f800000u) != 0x7f800000u;
}

/// Semi-implicit Euler. With `fix_base` the trunk does not move. Updates `q` and `qd` in place.
fn integrate(
    q: ptr<function, array<f32, NDOF>>,
    qd: ptr<function, array<f32, NDOF>>,
    qdd: ptr<function, array<f32, NDOF>>,
    fix_base: bool,
) {
    for (var j = 0u; j < NDOF; j++) {
        (*qd)[j] = (*qd)[j] + c.dt * (*qdd)[j];
    }
    if fix_base {
        (*qd)[0] = 0.0;
        (*qd)[1] = 0.0;
        (*qd)[2] = 0.0;
    }
    for (var j = 0u; j < NDOF; j++) {
        (*q)[j] = (*q)[j] + c.dt * (*qd)[j];
    }
}

/// Finite and within the blow-up bound: the largest magnitude's bits at most the bound's, one
/// unsigned maximum a word (magnitude bits order as magnitudes, and NaN and infinity lie above
/// the largest finite float, 0x7f7fffff).
fn state_is_sane(q: ptr<function, array<f32, NDOF>>, qd: ptr<function, array<f32, NDOF>>) -> bool {
    let bound = min(bitcast<u32>(c.blowup), 0x7f7fffffu);
    var top = 0u;
    for (var j = 0u; j < NDOF; j++) {
        top = max(top, bitcast<u32>((*q)[j]) & 0x7fffffffu);
        top = max(top, bitcast<u32>((*qd)[j]) & 0x7fffffffu);
    }
    return top <= bound;
}

/// The largest magnitude's bits of a word, or of `top` if larger.
fn magnitude_max(top: u32, x: f32) -> u32 {
    return max(top, bitcast<u32>(x) & 0x7fffffffu);
}

/// Every word finite: the largest magnitude's bits below infinity's.
fn neural_is_finite(n: ptr<function, NeuralState>) -> bool {
    var top = 0u;
    for (var i = 0u; i < NLEGS; i++) {
        top = magnitude_max(magnitude_max(top, (*n).u_e[i]), (*n).u_f[i]);
        top = magnitude_max(magnitude_max(top, (*n).v_e[i]), (*n).v_f[i]);
        top = magnitude_max(magnitude_max(top, (*n).flexor_timer[i]), (*n).extensor_active[i]);
        top = magnitude_max(top, (*n).knee_phase[i]);
    }
    for (var k = 0u; k < NSIGNALS; k++) {
        top = magnitude_max(top, (*n).sensed[k]);
    }
    return top < 0x7f800000u;
}

/// Falls (trunk contact, a knee's beyond `KNEE_FALL_TIME` under `FLAG_KNEE_FALLS`, or pitch beyond
/// the limit), the goal line, and success: still standing `success_hold` s after the goal line (then, under
/// `FLAG_STOP_WHEN_DECIDED`, the episode stops).
fn check_status(p: InstanceParams, state: ptr<function, State>, m: ptr<function, Metrics>) {
    let knee_down = (p.flags & FLAG_KNEE_FALLS) != 0u && (*m).knee_time > KNEE_FALL_TIME;
    let fell = ((*state).contacts & TRUNK_CONTACT_MASK) != 0u || knee_down
        || abs((*state).q[2]) > c.pitch_limit;
    if fell {
        (*state).status |= STATUS_FELL;
        (*m).t_fall = (*state).time;
    } else if ((*state).status & STATUS_CROSSED) == 0u && (*state).q[0] >= terrain.goal_x {
        (*state).status |= STATUS_CROSSED;
        (*m).t_cross = (*state).time;
    } else if ((*state).status & (STATUS_CROSSED | STATUS_STOOD | STATUS_FELL)) == STATUS_CROSSED
        && (*state).time - (*m).t_cross >= c.success_hold {
        (*state).status |= STATUS_STOOD;
        if (p.flags & FLAG_STOP_WHEN_DECIDED) != 0u {
            (*state).status |= STATUS_STOPPED;
        }
    }
}

/// The episode's running metrics; `prev_contacts` are the contact bits of the step before.
fn accumulate_metrics(state: ptr<function, State>, prev_contacts: u32, m: ptr<function, Metrics>, joule_power: f32) {
    (*m).alive_time += c.dt;
    (*m).joule += joule_power * c.dt;
    (*m).distance = (*state).q[0] - (*m).x_start;
    (*m).x_max = max((*m).x_max, (*state).q[0]);
    if ((*state).contacts & KNEE_CONTACT_MASK) != 0u {
        (*m).knee_time += c.dt;
    }
    let time = (*state).time;
    if time < GAIT_SETTLE {
        return;
    }
    for (var i = 0u; i < NLEGS; i++) {
        let bit = 1u << foot_slot(i);
        let down = ((*state).contacts & bit) != 0u;
        let landed = down && (prev_contacts & bit) == 0u;
        if landed && ((*m).last_touchdown[i] < 0.0 || time - (*m).last_touchdown[i] > TOUCHDOWN_DEBOUNCE) {
            if (*m).touchdowns[i] == 0u {
                (*m).first_touchdown[i] = time;
            }
            (*m).touchdowns[i] += 1u;
            (*m).last_touchdown[i] = time;
            (*m).stance_window[i] = (*m).stance_time[i];
        }
        if (*m).touchdowns[i] > 0u && down {
            (*m).stance_time[i] += c.dt;
        }
    }
}

/// The push stage: during the push's window of steps (`steps` counts the steps taken before this
/// one), its horizontal force on the trunk's centre of mass, the whole robot's mass (payload
/// included) times the push's Δv rate (on x alone). Returns the force applied.
fn push(steps: u32, tau: ptr<function, array<f32, NDOF>>) -> f32 {
    if steps - d.push_first_step < d.push_steps {
        let force = (c.total_mass + d.payload) * d.push_accel;
        (*tau)[0] += force;
        return force;
    }
    return 0.0;
}

/// The ground's μ: the instance's disturbance's, or the model's where that is 0.
fn friction() -> f32 {
    return select(c.friction, d.friction, d.friction > 0.0);
}

/// Advances one instance by one step. A frozen instance (fell or diverged) is left untouched.
fn step(
    p: InstanceParams,
    state: ptr<function, State>,
    neural: ptr<function, NeuralState>,
    m: ptr<function, Metrics>,
) {
    if ((*state).status & STATUS_FROZEN) != 0u {
        return;
    }
    var q = (*state).q;
    var qd = (*state).qd;
    if !state_is_sane(&q, &qd) {
        (*state).status |= STATUS_DIVERGED;
        return;
    }
    var kin = kinematics(&q, &qd);
    var tau = array<f32, NDOF>();
    var slip = (*state).slip;
    var contact = ContactForces();
    contact_forces(&kin, &slip, &tau, &contact);
    push((*state).steps, &tau);
    schedule_gains((*neural).sensed);
    var new_neural = *neural;
    var command: array<vec2<f32>, NLEGS>;
    controller(p, &q, &qd, &kin, &contact, &new_neural, &command);
    senses((*state).steps, &kin, &contact, neural, &new_neural);
    var torque: array<vec2<f32>, NLEGS>;
    let power = actuators(&command, &torque);
    for (var i = 0u; i < NLEGS; i++) {
        tau[hip_index(i)] += torque[i].x;
        tau[knee_index(i)] += torque[i].y;
    }
    passive(&q, &qd, &tau);
    var mm: MassMatrix;
    var bias: array<f32, NDOF>;
    mass_matrix_and_bias(&kin, &mm, &bias);
    for (var j = 0u; j < NDOF; j++) {
        tau[j] -= bias[j];
    }
    let fix_base = (p.flags & FLAG_FIX_BASE) != 0u;
    var qdd: array<f32, NDOF>;
    solve_accelerations(&mm, &tau, vec2<f32>(c.dt * c.hip_damping, c.dt * c.knee_damping), fix_base, &qdd);
    integrate(&q, &qd, &qdd, fix_base);
    if !state_is_sane(&q, &qd) || !neural_is_finite(&new_neural) {
        (*state).status |= STATUS_DIVERGED;
        return;
    }
    (*state).q = q;
    (*state).qd = qd;
    (*state).slip = slip;
    *neural = new_neural;
    (*state).time += c.dt;
    (*state).steps += 1u;
    let prev_contacts = (*state).contacts;
    (*state).contacts = contact.contacts;
    check_status(p, state, m);
    accumulate_metrics(state, prev_contacts, m, power);
}

/// One invocation per instance: load its state, step it `run.steps` times (stopping when it
/// freezes), write state, neural state and metrics back. No atomics, no shared memory: an
/// instance's result depends only on its own inputs.
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let idx = gid.x;
    if idx >= run.count {
        return;
    }
    var state = states[idx];
    if (state.status & (STATUS_FROZEN | STATUS_LOOP_CUT)) != 0u {
        return;
    }
    var neural = neurals[idx];
    var m = metrics[idx];
    let p = params[idx];
    g_idx = idx;
    g_table = gains[idx];
    g = g_table;
    g_scheduled = schedule_is_active();
    g_blended = blend_is_active();
    d = disturbances[idx];
    terrain = terrain_headers[p.terrain];
    loop_cut = false;
    var s = 0u;
    for (; s < run.steps; s++) {
        if (state.status & STATUS_FROZEN) != 0u {
            break;
        }
        step(p, &state, &neural, &m);
    }
    if loop_cut || (s < run.steps && (state.status & STATUS_FROZEN) == 0u) {
        states[idx].status |= STATUS_LOOP_CUT;
        return;
    }
    states[idx] = state;
    neurals[idx] = neural;
    metrics[idx] = m;
}
