//! The reflex ablation of the paper's §4: every reflex set on every terrain, over starts spread
//! from a seed, as success rates (crossed, and still standing 2 s later) with their Wilson
//! intervals. The command line's `experiment ablation` and Python's `ablation` present what
//! [`AblationSpec::run`] returns.

use std::fmt::Write as _;

use engine::inputs::BadInput;
use engine::starts::instance_starts;
use engine::state::FLAG_STOP_WHEN_DECIDED;
use engine::terrains::{BatchTerrains, Profile, TerrainSet};
use engine::{Backend, ControllerKind, Episode, Gains, InstanceParams, Model, ModelConsts};
use serde::Serialize;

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

/// One cell: a reflex set on a terrain, over the starts.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Row {
    /// The reflex set.
    pub reflexes: String,
    /// The terrain's spec.
    pub terrain: String,
    /// Fraction of the starts that crossed the goal line.
    pub crossed_rate: f32,
    /// Fraction of the starts that succeeded: crossed, and still standing `sim.success_hold` s
    /// later.
    pub success_rate: f32,
    /// Mean time to the goal line over the starts that crossed, s (null if none did).
    pub mean_time_s: Option<f32>,
    /// Fraction of the starts that fell (the trunk touched, or the state diverged).
    pub fell_rate: f32,
    /// Fraction of the starts still standing at the end without having crossed (or crossed
    /// without holding on for `sim.success_hold`): neither a success nor a fall.
    pub stalled_rate: f32,
    /// Mean distance walked, m.
    pub mean_distance_m: f32,
    /// Starts in the cell.
    pub starts: usize,
    /// Starts that succeeded.
    pub successes: usize,
    /// Wilson 95% interval of `success_rate`.
    pub ci95: [f64; 2],
}

/// What to run: the terrains (columns) and reflex sets (rows), checked.
#[derive(Clone, Debug)]
pub struct AblationSpec {
    /// The columns' terrain specs.
    pub terrains: Vec<String>,
    /// The rows' reflex sets, with their reflex bits.
    pub reflex_sets: Vec<(String, u32)>,
    /// Starts per cell.
    pub starts: usize,
    /// Episode length, s.
    pub duration: f32,
    /// Seed of the starts.
    pub seed: u64,
    /// A knee on the ground is a fall (`engine::state::FLAG_KNEE_FALLS`; [`Self::new`] sets it).
    pub knee_is_fall: bool,
}

/// What an ablation found (the command line's `--json`, less the backend).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Ablation {
    /// One per cell, row by row.
    pub rows: Vec<Row>,
    /// The columns, in order.
    pub terrains: Vec<String>,
    /// The rows' reflex sets, in order.
    pub reflex_sets: Vec<String>,
    /// Starts per cell.
    pub starts: usize,
    /// Episode length, s.
    pub duration_s: f32,
    /// Seed of the starts.
    pub seed: u64,
}

impl AblationSpec {
    /// The spec of the terrains and reflex sets given as `what_terrain` and `what_reflexes`
    /// (the paper's when empty), each checked.
    pub fn new(
        terrains: &[String],
        reflex_sets: &[String],
        what_terrain: &str,
        what_reflexes: &str,
        starts: usize,
        duration: f32,
        seed: u64,
    ) -> Result<Self, BadInput> {
        let terrains: Vec<String> = if terrains.is_empty() {
            ABLATION_TERRAINS.iter().map(|t| t.to_string()).collect()
        } else {
            terrains.to_vec()
        };
        for s in &terrains {
            BatchTerrains::from_spec(s, starts.max(1))
                .map_err(|e| BadInput(format!("{what_terrain} {s:?}: {e}")))?;
        }
        let names: Vec<String> = if reflex_sets.is_empty() {
            ABLATION_REFLEXES.iter().map(|r| r.to_string()).collect()
        } else {
            reflex_sets.to_vec()
        };
        let reflex_sets = names
            .into_iter()
            .map(|r| {
                engine::controller::parse_reflexes(&r)
                    .map(|bits| (r.clone(), bits))
                    .map_err(|m| BadInput(format!("{what_reflexes} {r:?}: {m}")))
            })
            .collect::<Result<_, _>>()?;
        Ok(Self {
            terrains,
            reflex_sets,
            starts,
            duration,
            seed,
            knee_is_fall: true,
        })
    }

    /// Runs every cell in one batch, `steps` steps per episode.
    pub fn run(
        &self,
        model: &Model,
        gains: &Gains,
        steps: u32,
        backend: &mut dyn Backend,
    ) -> Result<Ablation, engine::BackendError> {
        let starts = instance_starts(self.seed, self.starts);
        // Each column's terrains for the starts, as `simulate --batch` builds them
        // (`random:SEED:D` gives start i `random:(SEED+i):D`; any other spec is shared), packed
        // one after another.
        let columns: Vec<BatchTerrains> = self
            .terrains
            .iter()
            .map(|s| BatchTerrains::from_spec(s, starts.len()).expect("checked in new"))
            .collect();
        let mut offsets = Vec::with_capacity(columns.len());
        let mut profiles: Vec<Profile> = Vec::new();
        for col in &columns {
            offsets.push(profiles.len());
            profiles.extend(col.profiles.iter().cloned());
        }
        let set = TerrainSet::pack(&profiles);
        let c = ModelConsts::from_model(model);
        let mut setups = Vec::new();
        for &(_, bits) in &self.reflex_sets {
            for (t, col) in columns.iter().enumerate() {
                let params = InstanceParams {
                    terrain: t as u32,
                    controller: ControllerKind::Cpg as u32,
                    flags: FLAG_STOP_WHEN_DECIDED
                        | engine::state::knee_fall_flag(self.knee_is_fall),
                    reflexes: bits,
                };
                let offset = offsets[t];
                setups.extend(engine::episode::standing_setups(
                    &c,
                    &set,
                    params,
                    *gains,
                    &starts,
                    |i| (offset + col.index_of(i)) as u32,
                ));
            }
        }
        let results = backend.run(&c, &set, &setups, steps)?;
        let episodes: Vec<Episode> = results.iter().map(|r| r.episode(&c)).collect();
        let n = starts.len();
        let mut rows = Vec::new();
        let mut cells = episodes.chunks(n.max(1));
        for (reflexes, _) in &self.reflex_sets {
            for terrain in &self.terrains {
                let cell = cells.next().unwrap_or(&[]);
                rows.push(Row::of(reflexes, terrain, cell));
            }
        }
        Ok(Ablation {
            rows,
            terrains: self.terrains.clone(),
            reflex_sets: self.reflex_sets.iter().map(|(r, _)| r.clone()).collect(),
            starts: n,
            duration_s: self.duration,
            seed: self.seed,
        })
    }
}

impl Row {
    /// The cell of `reflexes` on `terrain` from its episodes.
    fn of(reflexes: &str, terrain: &str, cell: &[Episode]) -> Self {
        let n = cell.len().max(1) as f32;
        let crossed: Vec<f32> = cell.iter().filter_map(|e| e.t_cross_s).collect();
        let successes = cell.iter().filter(|e| e.success).count();
        let fell = cell.iter().filter(|e| e.fell).count();
        let stalled = cell
            .iter()
            .filter(|e| !e.success && !e.fell && !e.diverged)
            .count();
        Row {
            reflexes: reflexes.to_string(),
            terrain: terrain.to_string(),
            crossed_rate: crossed.len() as f32 / n,
            success_rate: successes as f32 / n,
            mean_time_s: (!crossed.is_empty())
                .then(|| crossed.iter().sum::<f32>() / crossed.len() as f32),
            fell_rate: fell as f32 / n,
            stalled_rate: stalled as f32 / n,
            mean_distance_m: cell.iter().map(|e| e.distance_m).sum::<f32>() / n,
            starts: cell.len(),
            successes,
            ci95: crate::stats::wilson95(successes as u64, cell.len() as u64),
        }
    }
}

impl Ablation {
    /// The table as Markdown: a row per reflex set, a column per terrain, `success% (mean time)`.
    pub fn table(&self) -> String {
        let out = self;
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
}
