//! `quadcpg experiment ablation`: the paper's claims about which reflexes cross which terrain
//! (§4), as a table of success rates (crossed, still standing 2 s later) over varied starts.

use std::fmt::Write as _;

use engine::state::FLAG_STOP_WHEN_DECIDED;
use engine::terrains::{BatchTerrains, Profile, TerrainSet};
use engine::{ControllerKind, Episode, InstanceParams, ModelConsts};
use serde::Serialize;

use crate::args::{ExperimentArgs, ExperimentName};
use crate::error::{CliResult, bad};
use crate::inputs::{check_backend, load_gains, load_model, start_backend, steps_for};
use crate::output::{print_json, print_stdout};
use engine::starts::instance_starts;

/// The rows: reflex sets, from the CPG with the tonic stretch reflex alone to all reflexes.
pub const ABLATION_REFLEXES: [&str; 4] = ["tsr", "tsr,vsr", "tsr,vsr,tr", "all"];
/// The columns: the terrains of the paper's §4 experiments.
pub const ABLATION_TERRAINS: [&str; 7] = [
    "flat",
    "slope:7",
    "slope:12",
    "slope:-12",
    "step:0.03",
    "bumps:0.03",
    "course",
];

#[derive(Serialize)]
struct Row {
    reflexes: String,
    terrain: String,
    /// Fraction of the starts that crossed the goal line.
    crossed_rate: f32,
    /// Fraction of the starts that succeeded: crossed, and still standing `sim.success_hold` s
    /// later.
    success_rate: f32,
    /// Mean time to the goal line over the starts that crossed, s (null if none did).
    mean_time_s: Option<f32>,
    fell_rate: f32,
    /// Fraction of the starts still standing at the end without having crossed (or crossed
    /// without holding on for `sim.success_hold`): neither a success nor a fall.
    stalled_rate: f32,
    mean_distance_m: f32,
    starts: usize,
    /// Starts that succeeded.
    successes: usize,
    /// Wilson 95% interval of `success_rate`.
    ci95: [f64; 2],
}

#[derive(Serialize)]
struct AblationOut {
    rows: Vec<Row>,
    /// The columns, in order.
    terrains: Vec<String>,
    /// The rows' reflex sets, in order.
    reflex_sets: Vec<String>,
    starts: usize,
    duration_s: f32,
    seed: u64,
    backend: &'static str,
    adapter: String,
}

/// Runs `experiment`.
pub fn run(a: &ExperimentArgs) -> CliResult<()> {
    if a.name != ExperimentName::Sensitivity {
        for (flag, given) in [
            ("--span", a.span.is_some()),
            ("--lhs", a.lhs.is_some()),
            ("--values", a.values.is_some()),
        ] {
            if given {
                return Err(crate::error::bad(format!(
                    "{flag}: only experiment sensitivity takes it"
                )));
            }
        }
    }
    if a.name != ExperimentName::Ablation {
        for (flag, given) in [
            ("--terrain", !a.terrains.is_empty()),
            ("--reflex-set", !a.reflex_sets.is_empty()),
        ] {
            if given {
                return Err(crate::error::bad(format!(
                    "{flag}: only experiment ablation takes it"
                )));
            }
        }
    }
    if a.name != ExperimentName::Envelope {
        for (flag, given) in [
            ("--family", !a.families.is_empty()),
            ("--points", a.points.is_some()),
            ("--csv", a.csv.is_some()),
            ("--svg", a.svg.is_some()),
        ] {
            if given {
                return Err(crate::error::bad(format!(
                    "{flag}: only experiment envelope takes it"
                )));
            }
        }
    }
    match a.name {
        ExperimentName::Envelope => super::envelope::run(a),
        ExperimentName::Ablation => ablation(a),
        ExperimentName::Sensitivity => super::sensitivity::run(a),
        ExperimentName::Entrainment | ExperimentName::LegLength | ExperimentName::CpgPeriod => {
            crate::section3::run(a)
        }
    }
}

fn ablation(a: &ExperimentArgs) -> CliResult<()> {
    check_backend(a.backend)?;
    let model = load_model(a.model.as_deref(), None)?;
    let gains = load_gains(a.one_gains().map_err(bad)?.as_deref())?;
    let steps = steps_for(a.duration, model.sim.dt)?;
    let starts = instance_starts(a.seed, a.starts_or(16) as usize);
    let terrains: Vec<String> = if a.terrains.is_empty() {
        ABLATION_TERRAINS.iter().map(|t| t.to_string()).collect()
    } else {
        a.terrains.clone()
    };
    let reflex_sets: Vec<String> = if a.reflex_sets.is_empty() {
        ABLATION_REFLEXES.iter().map(|r| r.to_string()).collect()
    } else {
        a.reflex_sets.clone()
    };
    // Each column's terrains for the starts, as `simulate --batch` builds them (`random:SEED:D`
    // gives start i `random:(SEED+i):D`; any other spec is shared), packed one after another.
    let columns: Vec<BatchTerrains> = terrains
        .iter()
        .map(|s| {
            BatchTerrains::from_spec(s, starts.len())
                .map_err(|e| bad(format!("--terrain {s:?}: {e}")))
        })
        .collect::<CliResult<_>>()?;
    let mut offsets = Vec::with_capacity(columns.len());
    let mut profiles: Vec<Profile> = Vec::new();
    for col in &columns {
        offsets.push(profiles.len());
        profiles.extend(col.profiles.iter().cloned());
    }
    let rows_bits: Vec<u32> = reflex_sets
        .iter()
        .map(|r| {
            engine::controller::parse_reflexes(r)
                .map_err(|m| bad(format!("--reflex-set {r:?}: {m}")))
        })
        .collect::<CliResult<_>>()?;
    let set = TerrainSet::pack(&profiles);
    let c = ModelConsts::from_model(&model);
    let mut setups = Vec::new();
    for &bits in &rows_bits {
        for t in 0..terrains.len() {
            let params = InstanceParams {
                terrain: t as u32,
                controller: ControllerKind::Cpg as u32,
                flags: FLAG_STOP_WHEN_DECIDED,
                reflexes: bits,
            };
            let (col, offset) = (&columns[t], offsets[t]);
            setups.extend(engine::episode::standing_setups(
                &c,
                &set,
                params,
                gains,
                &starts,
                |i| (offset + col.index_of(i)) as u32,
            ));
        }
    }
    let (mut backend, _) = start_backend(a.backend, a.threads)?;
    let results = backend
        .run(&c, &set, &setups, steps)
        .map_err(anyhow::Error::new)?;
    let episodes: Vec<Episode> = results.iter().map(|r| r.episode(&c)).collect();
    let n = starts.len();
    let mut rows = Vec::new();
    let mut cells = episodes.chunks(n);
    for reflexes in &reflex_sets {
        for terrain in &terrains {
            let cell = cells.next().expect("one chunk per cell");
            let crossed: Vec<f32> = cell.iter().filter_map(|e| e.t_cross_s).collect();
            let successes = cell.iter().filter(|e| e.success).count();
            let fell = cell.iter().filter(|e| e.fell).count();
            let stalled = cell
                .iter()
                .filter(|e| !e.success && !e.fell && !e.diverged)
                .count();
            rows.push(Row {
                reflexes: reflexes.clone(),
                terrain: terrain.clone(),
                crossed_rate: crossed.len() as f32 / n as f32,
                success_rate: successes as f32 / n as f32,
                mean_time_s: (!crossed.is_empty())
                    .then(|| crossed.iter().sum::<f32>() / crossed.len() as f32),
                fell_rate: fell as f32 / n as f32,
                stalled_rate: stalled as f32 / n as f32,
                mean_distance_m: cell.iter().map(|e| e.distance_m).sum::<f32>() / n as f32,
                starts: n,
                successes,
                ci95: optimizer::wilson95(successes as u64, n as u64),
            });
        }
    }
    let out = AblationOut {
        rows,
        terrains,
        reflex_sets,
        starts: n,
        duration_s: a.duration,
        seed: a.seed,
        backend: backend.name(),
        adapter: backend.adapter(),
    };
    if a.json {
        return print_json(&out);
    }
    print_stdout(&table(&out))
}

/// The table as Markdown: a row per reflex set, a column per terrain, `success% (mean time)`.
fn table(out: &AblationOut) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Success rate (crossed the goal line and still standing 2 s later) over {} starts \
         ({} s each); mean crossing time in brackets.\n",
        out.starts, out.duration_s
    );
    let _ = writeln!(s, "| reflexes | {} |", out.terrains.join(" | "));
    let _ = writeln!(s, "|---|{}", "---|".repeat(out.terrains.len()));
    for chunk in out.rows.chunks(out.terrains.len()) {
        let cells: Vec<String> = chunk
            .iter()
            .map(|r| match r.mean_time_s {
                Some(t) => format!("{:.0}% ({t:.1} s)", 100.0 * r.success_rate),
                None => format!("{:.0}%", 100.0 * r.success_rate),
            })
            .collect();
        let _ = writeln!(s, "| {} | {} |", chunk[0].reflexes, cells.join(" | "));
    }
    s
}
