//! `quadcpg simulate`: one instance or a batch, per-instance metrics and a summary.

use std::fmt::Write as _;
use std::time::Instant;

use engine::controller::reflex_list;
use engine::model::{COORDINATE_NAMES, LEG_NAMES};
use engine::state::{FLAG_FIX_BASE, STATUS_FROZEN};
use engine::terrains::TerrainSet;
use engine::{
    Episode, EpisodeSetup, InstanceParams, Metrics, ModelConsts, NLEGS, State, Summary,
    TerrainView, step,
};
use serde::Serialize;

use crate::args::SimulateArgs;
use crate::error::CliResult;
use crate::inputs::{
    build_setups, build_terrains, check_backend, load_gains, load_init_state, load_model,
    parse_reflex_flag, start_backend, steps_for,
};
use crate::output::{check_output_path, note, opt, print_json, print_stdout, write_output};
use crate::rng::instance_starts;

/// Instance lines the human table shows before "… N more".
const TABLE_ROWS: usize = 20;

/// One instance in `simulate --json`: the engine's episode plus where it ran.
#[derive(Serialize)]
struct InstanceOut<'a> {
    index: usize,
    terrain: &'a str,
    #[serde(flatten)]
    episode: Episode,
    /// CPG phase at the start, in [0, 1).
    phase: f32,
    /// m, trunk x at the start.
    x_start_m: f32,
}

/// The summary in `simulate --json`: the engine's summary plus the run's settings.
#[derive(Serialize)]
struct SummaryOut<'a> {
    #[serde(flatten)]
    summary: Summary,
    backend: &'static str,
    adapter: String,
    threads: usize,
    batch: usize,
    steps: u32,
    dt_s: f32,
    duration_s: f32,
    controller: &'static str,
    reflexes: String,
    terrain: &'a str,
    /// Whether instance i walked random:(SEED+i):D rather than one shared terrain.
    terrain_per_instance: bool,
    seed: u64,
    fix_base: bool,
    model: Option<String>,
    gains: Option<String>,
    init_state: Option<String>,
    trace: Option<String>,
    /// s of wall-clock time the backend took.
    wall_s: f64,
}

#[derive(Serialize)]
struct SimulateOut<'a> {
    instances: Vec<InstanceOut<'a>>,
    summary: SummaryOut<'a>,
}

/// Runs `simulate`.
pub fn run(a: &SimulateArgs) -> CliResult<()> {
    // Check every input before anything runs or is written.
    check_backend(a.backend)?;
    let model = load_model(a.model.as_deref(), a.dt)?;
    let gains = load_gains(a.gains.as_deref())?;
    let reflexes = parse_reflex_flag(&a.reflexes)?;
    let init = a
        .init_state
        .as_deref()
        .map(|p| load_init_state(p, &model))
        .transpose()?;
    let n = a.batch as usize;
    let terrains = build_terrains("--terrain", &a.terrain, n)?;
    let dt = model.sim.dt;
    let steps = steps_for(a.duration, dt)?;
    if let Some(path) = &a.trace {
        check_output_path("--trace", path)?;
    }

    let c = ModelConsts::from_model(&model);
    let set = terrains.pack();
    let base = InstanceParams {
        terrain: 0,
        controller: a.controller.kind() as u32,
        flags: if a.fix_base { FLAG_FIX_BASE } else { 0 },
        reflexes,
    };
    let starts = instance_starts(a.seed, n);
    let setups = build_setups(&c, &terrains, &set, base, gains, &starts, init.as_ref());

    let (mut backend, threads) = start_backend(a.backend, a.threads)?;
    let t0 = Instant::now();
    let results = backend
        .run(&c, &set, &setups, steps)
        .map_err(anyhow::Error::new)?;
    let wall_s = t0.elapsed().as_secs_f64();

    if let Some(path) = &a.trace {
        let (csv, state, metrics) = trace_instance(&c, &set, &setups[0], steps);
        if state != results[0].state || metrics != results[0].metrics {
            note(
                "warning: the step-by-step trace of instance 0 ended differently from the batch run",
            );
        }
        write_output("--trace", path, csv.as_bytes())?;
    }

    let episodes: Vec<Episode> = results
        .iter()
        .map(|r| Episode::from_metrics(&c, &r.state, &r.metrics))
        .collect();
    let summary = Summary::of(&episodes);
    let instances: Vec<InstanceOut> = episodes
        .into_iter()
        .enumerate()
        .map(|(i, episode)| InstanceOut {
            index: i,
            terrain: &terrains.profiles[terrains.index_of(i)].name,
            episode,
            phase: starts[i].phase,
            x_start_m: setups[i].state.q[0],
        })
        .collect();
    let out = SimulateOut {
        instances,
        summary: SummaryOut {
            summary,
            backend: backend.name(),
            adapter: backend.adapter(),
            threads,
            batch: n,
            steps,
            dt_s: dt,
            duration_s: a.duration,
            controller: a.controller.name(),
            reflexes: reflex_list(reflexes),
            terrain: terrains.name(),
            terrain_per_instance: terrains.per_instance,
            seed: a.seed,
            fix_base: a.fix_base,
            model: a.model.as_ref().map(|p| p.display().to_string()),
            gains: a.gains.as_ref().map(|p| p.display().to_string()),
            init_state: a.init_state.as_ref().map(|p| p.display().to_string()),
            trace: a.trace.as_ref().map(|p| p.display().to_string()),
            wall_s,
        },
    };
    if a.json {
        print_json(&out)
    } else {
        print_stdout(&human(&out))
    }
}

/// The CSV header of a trace.
fn trace_header() -> String {
    let mut cols: Vec<String> = vec!["time".into()];
    cols.extend(COORDINATE_NAMES.iter().map(|n| format!("q_{n}")));
    cols.extend(COORDINATE_NAMES.iter().map(|n| format!("qd_{n}")));
    for leg in LEG_NAMES {
        cols.push(format!("{leg}_hip_torque"));
        cols.push(format!("{leg}_knee_torque"));
    }
    for suffix in ["ntr", "feed_e", "feed_f", "fx", "fz"] {
        cols.extend(LEG_NAMES.iter().map(|leg| format!("{leg}_{suffix}")));
    }
    cols.push("contacts".into());
    cols.extend(LEG_NAMES.iter().map(|leg| format!("{leg}_foot_contact")));
    cols.join(",")
}

/// Steps one instance exactly as the batch does, one CSV row per step taken: time, q, qd,
/// delivered hip and knee torques, N_Tr, Feed_e, Feed_f, the force sensor (fx, fz) per leg, the
/// contact bit mask and the feet's contact bits. Returns the CSV and the final state and
/// metrics (to hold against the batch's).
fn trace_instance(
    c: &ModelConsts,
    set: &TerrainSet,
    setup: &EpisodeSetup,
    steps: u32,
) -> (String, State, Metrics) {
    let terrain = TerrainView::of(set, setup.params.terrain as usize);
    let mut state = setup.state;
    let mut neural = setup.neural;
    let mut metrics = Metrics::new(state.q[0]);
    let mut csv = trace_header();
    csv.push('\n');
    for _ in 0..steps {
        if state.status & STATUS_FROZEN != 0 {
            break;
        }
        let before = state.steps;
        let r = step(
            c,
            &terrain,
            &setup.params,
            &setup.gains,
            &mut state,
            &mut neural,
            &mut metrics,
        );
        if state.steps == before {
            // A step that diverged is discarded by the engine: no new state to report.
            continue;
        }
        let mut row = String::with_capacity(1024);
        let _ = write!(row, "{}", state.time);
        for v in state.q.iter().chain(state.qd.iter()) {
            let _ = write!(row, ",{v}");
        }
        for t in &r.torque {
            let _ = write!(row, ",{},{}", t[0], t[1]);
        }
        for v in r
            .feeds
            .ntr
            .iter()
            .chain(r.feeds.extensor.iter())
            .chain(r.feeds.flexor.iter())
        {
            let _ = write!(row, ",{v}");
        }
        let forces: Vec<_> = (0..NLEGS).map(|i| r.contact.leg_force(i)).collect();
        for f in &forces {
            let _ = write!(row, ",{}", f.x);
        }
        for f in &forces {
            let _ = write!(row, ",{}", f.y);
        }
        let _ = write!(row, ",{}", r.contact.contacts);
        for i in 0..NLEGS {
            let bit = r.contact.contacts >> engine::state::foot_slot(i) & 1;
            let _ = write!(row, ",{bit}");
        }
        row.push('\n');
        csv.push_str(&row);
    }
    (csv, state, metrics)
}

/// The human table and summary.
fn human(out: &SimulateOut) -> String {
    let s = &out.summary;
    let mut t = String::new();
    let _ = writeln!(
        t,
        "{:>5}  {:<8}  {:>8}  {:>9}  {:>8}  {:>6}  {:>8}  {:>8}  terrain",
        "#", "outcome", "dist_m", "speed_m/s", "period_s", "duty", "joule_J", "CoT"
    );
    for inst in out.instances.iter().take(TABLE_ROWS) {
        let e = &inst.episode;
        let outcome = if e.diverged {
            "diverged".to_string()
        } else if e.fell {
            format!("fell@{:.2}", e.t_fall_s.unwrap_or(0.0))
        } else if e.crossed {
            "crossed".to_string()
        } else {
            "up".to_string()
        };
        let _ = writeln!(
            t,
            "{:>5}  {:<8}  {:>8.3}  {:>9.3}  {:>8}  {:>6}  {:>8.3}  {:>8}  {}",
            inst.index,
            outcome,
            e.distance_m,
            e.speed_mps,
            opt(e.period_s, 3),
            opt(e.duty_factor, 2),
            e.joule_loss_j,
            opt(e.cost_of_transport, 3),
            inst.terrain
        );
    }
    if out.instances.len() > TABLE_ROWS {
        let _ = writeln!(t, "… {} more", out.instances.len() - TABLE_ROWS);
    }
    let _ = writeln!(
        t,
        "{} instance(s), {} s ({} steps of {} s), controller {}, reflexes {}, terrain {}{}",
        s.summary.count,
        s.duration_s,
        s.steps,
        s.dt_s,
        s.controller,
        s.reflexes,
        s.terrain,
        if s.terrain_per_instance {
            " (+ instance index)"
        } else {
            ""
        }
    );
    let _ = writeln!(
        t,
        "crossed {:.0}%, fell {:.0}%, diverged {:.0}%, mean speed {:.3} m/s, mean distance {:.3} m",
        100.0 * s.summary.crossed_rate,
        100.0 * s.summary.fell_rate,
        100.0 * s.summary.diverged_rate,
        s.summary.mean_speed_mps,
        s.summary.mean_distance_m
    );
    let _ = writeln!(
        t,
        "backend {} ({}), {:.3} s",
        s.backend, s.adapter, s.wall_s
    );
    if let Some(trace) = &s.trace {
        let _ = writeln!(t, "trace of instance 0 written to {trace}");
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_trace_header_names_every_column_once() {
        let h = trace_header();
        let cols: Vec<&str> = h.split(',').collect();
        let unique: std::collections::HashSet<_> = cols.iter().collect();
        assert_eq!(unique.len(), cols.len());
        // time, q, qd, 2 torques × 4, 5 per-leg quantities × 4, contacts, 4 foot bits.
        assert_eq!(cols.len(), 1 + 11 + 11 + 8 + 20 + 1 + 4);
        assert_eq!(cols[1], "q_x");
        assert_eq!(cols[12], "qd_x");
    }
}
