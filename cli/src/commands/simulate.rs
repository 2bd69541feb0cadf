//! `quadcpg simulate`: one instance or a batch, per-instance metrics and a summary.

use std::fmt::Write as _;
use std::time::Instant;

use engine::controller::reflex_list;
use engine::state::FLAG_FIX_BASE;
use engine::{Episode, InstanceParams, ModelConsts, Summary};
use serde::Serialize;

use crate::args::SimulateArgs;
use crate::error::CliResult;
use crate::inputs::{
    build_setups, build_terrains, check_backend, load_gains, load_init_state, load_model,
    parse_disturbances, parse_reflex_flag, start_backend, steps_for,
};
use crate::output::{check_output_path, note, opt, print_json, print_stdout, write_output};
use crate::provenance::provenance;
use engine::starts::instance_starts;
use optimizer::plot::plots;

/// `--plot DIR`: DIR is created if missing, but its parent must exist and DIR must not be a file.
fn check_plot_dir(dir: &std::path::Path) -> CliResult<()> {
    if dir.exists() && !dir.is_dir() {
        return Err(crate::error::bad(format!(
            "--plot {}: is a file; expected a directory",
            dir.display()
        )));
    }
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => std::path::Path::new("."),
    };
    if !parent.is_dir() {
        return Err(crate::error::bad(format!(
            "--plot {}: directory {} does not exist; create it first",
            dir.display(),
            parent.display()
        )));
    }
    Ok(())
}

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
    /// Instances that succeeded, and the Wilson 95% interval of `success_rate`
    /// ([`optimizer::objective::wilson95`], the one every command reports).
    successes: usize,
    ci95: [f64; 2],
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
    /// The ground's friction, the payload and the push given (null: the model's own, none).
    #[serde(flatten)]
    disturbances: engine::disturbance::DisturbanceSpec,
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
    check_backend(a.device.backend)?;
    let model = load_model(a.model.as_deref(), a.dt)?;
    let gains = load_gains(a.gains.as_deref())?;
    let reflexes = parse_reflex_flag(&a.reflexes)?;
    let init = a
        .init_state
        .as_deref()
        .map(|p| load_init_state(p, &model))
        .transpose()?;
    let n = a.batch as usize;
    let terrains = build_terrains("--terrain", &a.terrain, n, &model)?;
    let dt = model.sim.dt;
    let steps = steps_for(a.duration, dt)?;
    let disturbances = parse_disturbances(a.friction, a.payload, a.push.as_deref())?;
    disturbances
        .check(&model, a.duration, ["--friction", "--payload", "--push"])
        .map_err(|e| crate::error::bad(format!("{}: {}", e.field, e.message)))?;
    if let Some(path) = &a.trace {
        check_output_path("--trace", path)?;
    }
    if let Some(path) = &a.record {
        check_output_path("--record", path)?;
    }
    if let Some(dir) = &a.plot {
        check_plot_dir(dir)?;
    }
    if let Some(path) = &a.animate {
        check_output_path("--animate", path)?;
    }

    let c = ModelConsts::from_model(&model);
    let set = terrains.pack();
    let base = InstanceParams {
        terrain: 0,
        controller: a.controller.kind() as u32,
        flags: if a.fix_base { FLAG_FIX_BASE } else { 0 }
            | engine::state::knee_fall_flag(!a.knees_allowed),
        reflexes,
    };
    let starts = instance_starts(a.seed, n);
    let mut setups = build_setups(&c, &terrains, &set, base, gains, &starts, init.as_ref());
    for (s, d) in setups
        .iter_mut()
        .zip(disturbances.for_instances(c.dt, a.seed, n))
    {
        s.disturbance = d;
    }

    let (mut backend, threads) = start_backend(a.device.backend, a.device.threads)?;
    let t0 = Instant::now();
    let results = backend
        .run(&c, &set, &setups, steps)
        .map_err(anyhow::Error::new)?;
    let wall_s = t0.elapsed().as_secs_f64();

    if a.trace.is_some() || a.record.is_some() || a.plot.is_some() || a.animate.is_some() {
        // Instance 0 observed as this backend runs it: the trace is the backend's own run.
        let trace = backend
            .trace(&c, &set, &setups[0], steps, 1)
            .map_err(anyhow::Error::new)?;
        let samples = optimizer::plot::samples_of(&c, &set, &setups[0], &trace);
        let (state, metrics) = trace.last().map_or_else(
            || (setups[0].state, setups[0].fresh_metrics()),
            |r| (r.state, r.metrics),
        );
        if state != results[0].state || metrics != results[0].metrics {
            note("warning: the observed run of instance 0 ended differently from the batch run");
        }
        if !backend.capabilities().bitwise_reference {
            note(&format!(
                "note: --trace/--record/--plot/--animate show the {} run of instance 0 (read back \
                 after every step); their torques, feeds and contact forces are the CPU reference \
                 step's evaluation of its states",
                backend.name()
            ));
        }
        if let Some(path) = &a.trace {
            write_output(
                "--trace",
                path,
                optimizer::plot::trace_csv(&samples, &setups[0].gains).as_bytes(),
            )?;
        }
        let profile = &terrains.profiles[terrains.index_of(0)];
        if let Some(path) = &a.record {
            let episode = Episode::from_metrics(&c, &state, &metrics);
            let prov = provenance(&[
                ("backend", backend.name().to_string()),
                ("adapter", backend.adapter()),
                ("seed", a.seed.to_string()),
                ("terrain", profile.name.clone()),
                ("controller", a.controller.name().to_string()),
                ("reflexes", reflex_list(reflexes)),
                ("dt_s", dt.to_string()),
                ("record_stride", a.record_stride.to_string()),
                (
                    "model",
                    a.model
                        .as_ref()
                        .map_or("built-in".into(), |p| p.display().to_string()),
                ),
                (
                    "gains",
                    a.gains
                        .as_ref()
                        .map_or("Table 1".into(), |p| p.display().to_string()),
                ),
            ]);
            let metrics_json = serde_json::to_value(&episode).map_err(anyhow::Error::new)?;
            let bytes = optimizer::plot::write_mcap(
                &c,
                profile,
                &setups[0].gains,
                &samples,
                a.record_stride as usize,
                &prov,
                &metrics_json,
            )
            .map_err(|e| anyhow::Error::new(e).context("cannot write the MCAP recording"))?;
            write_output("--record", path, &bytes)?;
        }
        if let Some(path) = &a.animate {
            let title = format!(
                "quadcpg: instance 0 on {}, {} s, reflexes {}",
                profile.name,
                a.duration,
                reflex_list(reflexes)
            );
            let svg =
                optimizer::plot::animation_svg(&c, profile, &setups[0].gains, &samples, &title);
            write_output("--animate", path, svg.as_bytes())?;
        }
        if let Some(dir) = &a.plot {
            std::fs::create_dir_all(dir).map_err(|e| {
                anyhow::Error::new(e).context(format!(
                    "--plot {}: cannot create the directory",
                    dir.display()
                ))
            })?;
            for f in plots(profile, &samples, &setups[0].gains) {
                write_output("--plot", &dir.join(f.name), f.contents.as_bytes())?;
            }
        }
    }

    let episodes: Vec<Episode> = results.iter().map(|r| r.episode(&c)).collect();
    let summary = Summary::of(&episodes);
    let successes = episodes.iter().filter(|e| e.success).count();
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
            successes,
            ci95: optimizer::objective::wilson95(successes as u64, n as u64),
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
            disturbances,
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
        } else if e.success {
            // Stood `sim.success_hold` s past the goal (a later fall is shown beside it).
            if e.fell {
                format!("ok,fell@{:.1}", e.t_fall_s.unwrap_or(0.0))
            } else {
                "success".to_string()
            }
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
        "success {:.0}% (crossed {:.0}%), fell {:.0}%, diverged {:.0}%, mean speed {:.3} m/s, mean distance {:.3} m",
        100.0 * s.summary.success_rate,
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
