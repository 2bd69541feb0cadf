//! `quadcpg cpg`: the free (uncoupled, no feedback) Matsuoka oscillator of eq. (1) for given
//! gains: does it oscillate, its period and amplitude.

use engine::controller::{FreeOscillation, free_network_period, free_oscillator};
use engine::{GainId, Gains};
use serde::Serialize;

use crate::args::CpgArgs;
use crate::error::{CliResult, bad};
use crate::inputs::load_gains;
use crate::output::{opt, print_json, print_stdout};

/// Most Euler steps one `cpg` call integrates.
const MAX_STEPS: f64 = 1e8;

/// The oscillator's gains as used.
#[derive(Serialize)]
struct OscillatorGains {
    u0: f32,
    tau: f32,
    tau_prime: f32,
    beta: f32,
    w_fe: f32,
    p_e: f32,
    p_f: f32,
}

#[derive(Serialize)]
struct CpgOut {
    #[serde(flatten)]
    result: FreeOscillation,
    /// s: the period of the four oscillators coupled by the trot network, no feeds (null when
    /// it does not oscillate).
    network_period_s: Option<f32>,
    gains: OscillatorGains,
    duration_s: f32,
    dt_s: f32,
}

/// Runs `cpg`.
pub fn run(a: &CpgArgs) -> CliResult<()> {
    let mut g: Gains = load_gains(a.gains.as_deref())?;
    engine::inputs::without_schedule(
        "--gains",
        &g,
        "quadcpg cpg",
        "it runs the free oscillator, which senses nothing",
    )?;
    let overrides = [
        ("--u0", GainId::u0, a.u0),
        ("--tau", GainId::tau, a.tau),
        ("--tau-prime", GainId::tau_prime, a.tau_prime),
        ("--beta", GainId::beta, a.beta),
        ("--w-fe", GainId::w_fe, a.w_fe),
    ];
    for (_, id, value) in overrides {
        if let Some(v) = value {
            g.set(id, v);
        }
    }
    if let Err(e) = g.validate() {
        let flag = overrides
            .iter()
            .find(|(_, id, _)| id.name() == e.field)
            .map_or("--gains", |(flag, _, _)| flag);
        return Err(bad(format!("{flag}: {}: {}", e.field, e.message)));
    }
    let stiffest = g.tau.min(g.tau_prime);
    if a.dt > 0.1 * stiffest {
        return Err(bad(format!(
            "--dt {}: too coarse for the time constant {stiffest} s; expected at most a tenth of min(tau, tau_prime)",
            a.dt
        )));
    }
    if a.duration <= 4.0 * a.dt {
        return Err(bad(format!(
            "--duration {}: expected more than 4 steps of dt = {} s",
            a.duration, a.dt
        )));
    }
    if f64::from(a.duration) / f64::from(a.dt) > MAX_STEPS {
        return Err(bad(format!(
            "--duration {} with --dt {}: more than {MAX_STEPS:e} steps; shorten it or use a larger dt",
            a.duration, a.dt
        )));
    }
    let result = free_oscillator(&g, a.duration, a.dt);
    let out = CpgOut {
        result,
        network_period_s: free_network_period(&g, a.duration, a.dt),
        gains: OscillatorGains {
            u0: g.u0,
            tau: g.tau,
            tau_prime: g.tau_prime,
            beta: g.beta,
            w_fe: g.w_fe,
            p_e: g.p_e,
            p_f: g.p_f,
        },
        duration_s: a.duration,
        dt_s: a.dt,
    };
    if a.json {
        return print_json(&out);
    }
    let r = &out.result;
    let text = if r.oscillates {
        format!(
            "oscillates: period {} s, largest neuron output {:.3}, N_Tr in [{:.4}, {:.4}] N·m\n",
            opt(r.period_s, 4),
            r.y_max,
            r.ntr_min,
            r.ntr_max
        )
    } else {
        format!(
            "does not oscillate: settles at y_e = {:.3}, y_f = {:.3}\n",
            r.y_final[0], r.y_final[1]
        )
    };
    let text = text
        + &format!(
            "coupled trot network (four oscillators, w_ij = {}, no feeds): {}\n",
            g.w_ij,
            out.network_period_s
                .map_or("does not oscillate".into(), |p| format!("period {p:.4} s"))
        );
    let gains = format!(
        "u0 {}, tau {} s, tau' {} s, beta {}, w_fe {}, p_e {}, p_f {} ({} s at dt {} s)\n",
        g.u0, g.tau, g.tau_prime, g.beta, g.w_fe, g.p_e, g.p_f, a.duration, a.dt
    );
    print_stdout(&(text + &gains))
}
