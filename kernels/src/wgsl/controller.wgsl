// Mirror of engine/src/controller.rs: the `none`, `stand` and `cpg` controllers. Joint torques
// per leg are vec2<f32>(hip, knee) (the engine's `JointTorques`).

/// The neuron outputs y = max(0, u) (eq. 1).
fn neuron_output(u: f32) -> f32 {
    return max(u, 0.0);
}

/// Eq. (2): N_Tr = −p_e·y_e + p_f·y_f.
fn oscillator_torque(u_e: f32, u_f: f32) -> f32 {
    return -g.p_e * neuron_output(u_e) + g.p_f * neuron_output(u_f);
}

/// Eq. (1) for one oscillator, one explicit Euler step of `dt`; returns (u_e, u_f, v_e, v_f).
fn matsuoka_step(
    dt: f32,
    u_e: f32,
    u_f: f32,
    v_e: f32,
    v_f: f32,
    input_e: f32,
    input_f: f32,
) -> vec4<f32> {
    let y_e = neuron_output(u_e);
    let y_f = neuron_output(u_f);
    let du_e = (-u_e + g.w_fe * y_f - g.beta * v_e + g.u0 + input_e) / g.tau;
    let du_f = (-u_f + g.w_fe * y_e - g.beta * v_f + g.u0 + input_f) / g.tau;
    let dv_e = (-v_e + y_e) / g.tau_prime;
    let dv_f = (-v_f + y_f) / g.tau_prime;
    return vec4<f32>(u_e + dt * du_e, u_f + dt * du_f, v_e + dt * dv_e, v_f + dt * dv_f);
}

/// Eq. (3)/(5): the stretch-reflex angle.
fn stretch_angle(hip: f32, pitch: f32, vsr: bool) -> f32 {
    return select(hip, hip + pitch, vsr);
}

/// Eq. (6): the tendon response of a supporting leg, from its hip rate.
fn tendon_response(k_tr: f32, hip_rate: f32) -> f32 {
    if hip_rate >= -1.0 {
        return k_tr * (hip_rate + 1.0);
    }
    return 0.0;
}

/// Eq. (8): the extensor response after a stumble while the extensor is active.
fn extensor_response(k_er: f32, theta_vsr: f32) -> f32 {
    if theta_vsr >= 0.0 {
        return k_er * theta_vsr;
    }
    return 0.0;
}

/// Eq. (9): the flexor response `t` s after the stumble.
fn flexor_response(k_fr: f32, duration: f32, t: f32) -> f32 {
    if t >= 0.0 && t <= duration {
        return k_fr / duration * (duration - t);
    }
    return 0.0;
}

/// Whether the leg's lower link is stopped by something ahead (§4.4).
fn stumbled(contact: ptr<function, ContactForces>, leg: u32) -> bool {
    let f = leg_force(contact, leg);
    let fx = -f.x;
    return fx > g.stumble_threshold && (fx > abs(f.y) || g.stumble_literal > 0.5);
}

/// The controller stage: commanded joint torques per leg into `tau`; advances the neural state
/// by `dt` for the `cpg` controller.
/// The knee's supporting/swinging phase for eq. (4), advanced by one step (see the CPU stage).
fn knee_phase_step(phase: f32, ntr: f32, supporting: bool) -> f32 {
    if phase == KNEE_STANCE_LANDED {
        return select(KNEE_STANCE_LANDED, KNEE_STANCE_ARMED, ntr <= 0.0);
    }
    if phase == KNEE_STANCE_ARMED {
        return select(KNEE_STANCE_ARMED, KNEE_SWING_LIFTING, ntr > 0.0);
    }
    if ntr <= 0.0 {
        return KNEE_STANCE_ARMED;
    }
    if phase == KNEE_SWING_LIFTING {
        return select(KNEE_SWING_AIRBORNE, KNEE_SWING_LIFTING, supporting);
    }
    return select(KNEE_SWING_AIRBORNE, KNEE_STANCE_LANDED, supporting);
}

/// Whether a knee phase code is one of the swinging phases.
fn knee_swinging(phase: f32) -> bool {
    return phase >= KNEE_SWING_LIFTING;
}

fn controller(
    p: InstanceParams,
    q: ptr<function, array<f32, NDOF>>,
    qd: ptr<function, array<f32, NDOF>>,
    kin: ptr<function, Kinematics>,
    contact: ptr<function, ContactForces>,
    neural: ptr<function, NeuralState>,
    tau: ptr<function, array<vec2<f32>, NLEGS>>,
) {
    for (var i = 0u; i < NLEGS; i++) {
        (*tau)[i] = vec2<f32>(0.0, 0.0);
    }
    if p.controller == CONTROLLER_STAND {
        for (var i = 0u; i < NLEGS; i++) {
            let h = hip_index(i);
            let k = knee_index(i);
            (*tau)[i] = vec2<f32>(
                -g.stand_hip_kp * (*q)[h] - g.stand_hip_kd * (*qd)[h],
                g.stand_hip_kp * (g.knee_stance - (*q)[k]) - g.stand_hip_kd * (*qd)[k],
            );
        }
    } else if p.controller == CONTROLLER_CPG {
        cpg_controller(p.reflexes, q, qd, kin, contact, neural, tau);
    }
}

/// The paper's neural controller (Fig. 9): the oscillators' torques at the hips, the knee PD of
/// eq. (4), and the reflexes of eq. (10) fed into the oscillators, which then advance by `dt`.
fn cpg_controller(
    reflexes: u32,
    q: ptr<function, array<f32, NDOF>>,
    qd: ptr<function, array<f32, NDOF>>,
    kin: ptr<function, Kinematics>,
    contact: ptr<function, ContactForces>,
    neural: ptr<function, NeuralState>,
    tau: ptr<function, array<vec2<f32>, NLEGS>>,
) {
    let stretch = (reflexes & (REFLEX_TSR | REFLEX_VSR)) != 0u;
    let vsr = (reflexes & REFLEX_VSR) != 0u;
    var y_e: array<f32, NLEGS>;
    for (var i = 0u; i < NLEGS; i++) {
        y_e[i] = neuron_output((*neural).u_e[i]);
    }
    var n = *neural;
    for (var i = 0u; i < NLEGS; i++) {
        let h = hip_index(i);
        let k = knee_index(i);
        let ntr = oscillator_torque(n.u_e[i], n.u_f[i]);
        let supporting = leg_force(contact, i).y > SUPPORT_FORCE;
        // Eq. (4): the knee PD; its phase by the rule `knee_touchdown` picks.
        let phase = knee_phase_step(n.knee_phase[i], ntr, supporting);
        (*neural).knee_phase[i] = phase;
        var swinging = ntr > 0.0;
        if g.knee_touchdown > 0.5 {
            swinging = knee_swinging(phase);
        }
        var knee_target = g.knee_stance;
        if swinging {
            knee_target = clamp(g.knee_swing_gain * ntr + g.knee_swing_offset, c.knee_min, c.knee_max);
        }
        (*tau)[i] = vec2<f32>(
            g.torque_gain * ntr,
            g.knee_kp * (knee_target - (*q)[k]) - g.knee_kd * (*qd)[k],
        );
        // Eqs. (3), (5): tonic stretch reflex, vestibulospinal response.
        let theta_vsr = stretch_angle((*q)[h], (*kin).pitch, vsr);
        var feed_e = 0.0;
        var feed_f = 0.0;
        if stretch {
            feed_e += g.k_tsr * theta_vsr;
            feed_f -= g.k_tsr * theta_vsr;
        }
        // Eq. (6): tendon response on the loaded leg with its extensor active.
        if (reflexes & REFLEX_TR) != 0u && supporting && ntr < 0.0 {
            feed_e += tendon_response(g.k_tr, (*qd)[h]);
        }
        // Eqs. (8), (9): the stumble responses, switched by which neuron is active.
        let stumble = stumbled(contact, i);
        (*neural).extensor_active[i] = 0.0;
        if stumble && ntr < 0.0 && (reflexes & REFLEX_ER) != 0u {
            let er = extensor_response(g.k_er, (*q)[h] + (*kin).pitch);
            (*neural).extensor_active[i] = 1.0;
            feed_e += er;
        }
        if (reflexes & REFLEX_FR) != 0u {
            if stumble && ntr > 0.0 && phase != KNEE_STANCE_LANDED && (*neural).flexor_timer[i] < 0.0 {
                (*neural).flexor_timer[i] = 0.0;
            }
            if (*neural).flexor_timer[i] >= 0.0 {
                let fr = flexor_response(g.k_fr, g.flexor_duration, (*neural).flexor_timer[i]);
                feed_f += fr;
                (*neural).flexor_timer[i] += c.dt;
                if (*neural).flexor_timer[i] > g.flexor_duration {
                    (*neural).flexor_timer[i] = -1.0;
                }
            }
        }
        // Eq. (1) with the trot network's extensor links.
        let nb = TROT_NEIGHBOURS[i];
        let network = g.w_ij * (y_e[nb.x] + y_e[nb.y]);
        let next = matsuoka_step(
            c.dt,
            n.u_e[i],
            n.u_f[i],
            n.v_e[i],
            n.v_f[i],
            feed_e + network,
            feed_f,
        );
        (*neural).u_e[i] = next.x;
        (*neural).u_f[i] = next.y;
        (*neural).v_e[i] = next.z;
        (*neural).v_f[i] = next.w;
    }
}
