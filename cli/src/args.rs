//! The command line: every command, flag and default, as clap parses them.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

/// Largest `--batch` accepted (about 2 GB of per-instance state on the CPU).
pub const MAX_BATCH: u64 = 1 << 22;
/// Largest `--threads` accepted.
pub const MAX_THREADS: u64 = 1024;

const ABOUT: &str = "A batched planar quadruped with a CPG controller \
                     (after Kimura, Fukuoka, Konaga 2001)";

const AFTER_HELP: &str = "Exit status: 0 success; 2 bad input (one line on stderr naming the file, \
field or flag and what was expected); 1 internal error. With --json, stdout holds exactly one \
JSON object. Units are SI (m, s, rad, N, N·m, J).";

/// `quadcpg`: the command line of the quadcpg simulator.
#[derive(Parser, Debug)]
#[command(name = "quadcpg", version, about = ABOUT, after_help = AFTER_HELP)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The commands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run one instance or a batch; prints per-instance metrics and a summary.
    #[command(long_about = SIMULATE_LONG)]
    Simulate(SimulateArgs),
    /// The free (uncoupled, no feedback) Matsuoka oscillator: does it oscillate, period, amplitude.
    Cpg(CpgArgs),
    /// The mechanical model: parameters, coordinate order, derived values; or MJCF / TOML.
    Model(ModelArgs),
    /// Build a terrain from a SPEC; describe it, print its profile (--json) or draw it (--svg).
    Terrain(TerrainArgs),
    /// Throughput of a backend: instance-steps per second of the CPG controller on a batch.
    Bench(BenchArgs),
    /// The paper's experiments: `ablation` (which reflexes cross which terrain, §4).
    Experiment(ExperimentArgs),
    /// A gain-optimisation campaign: CMA-ES (+ refinement), random search at the same budget,
    /// Table 1, a held-out test; with no CAMPAIGN.toml, the embedded default campaign.
    #[command(long_about = OPTIMIZE_LONG)]
    Optimize(OptimizeArgs),
    /// Score a gain table on held-out scenarios the search never saw, beside Table 1.
    Evaluate(EvaluateArgs),
    /// A finished campaign's tuned table as toml, json, csv or md, on stdout.
    Export(ExportArgs),
    /// The book's generated reference pages, and a check of Markdown files' links, commands and
    /// campaigns (for scripts/reference.sh and the tests; not a user command).
    #[command(hide = true)]
    Docs(DocsArgs),
}

/// `docs`.
#[derive(Args, Debug)]
pub struct DocsArgs {
    /// What to do.
    #[command(subcommand)]
    pub action: DocsAction,
}

/// `docs ACTION`.
#[derive(Subcommand, Debug)]
pub enum DocsAction {
    /// The command-line reference (Markdown, docs/src/cli.md) on stdout.
    Cli,
    /// The campaign-file reference (Markdown, docs/src/campaign-files.md) on stdout.
    Campaign,
    /// Check Markdown files: relative links resolve, `quadcpg` command lines parse, ```toml
    /// blocks load; every problem as FILE:LINE: on stderr, exit 2 if any.
    Check {
        /// The Markdown files.
        #[arg(value_name = "FILE", required = true)]
        files: Vec<PathBuf>,
    },
    /// Check the rendered book (`mdbook build docs`): every chapter of SUMMARY.md rendered, every
    /// relative href and src an existing file, every #anchor an id of its page, every figure
    /// loading (an SVG well-formed with an <svg> root, a PNG/JPEG/GIF with its signature); every
    /// problem as PAGE: on stderr, exit 2 if any.
    Book {
        /// The rendered book's directory (docs/book).
        #[arg(value_name = "DIR")]
        dir: PathBuf,
        /// The book's sources (default: DIR/../src).
        #[arg(long, value_name = "DIR")]
        src: Option<PathBuf>,
    },
    /// The Wilson 95% interval of SUCCESSES in N, as every table of the tool gives it
    /// (`optimizer::objective::wilson95`), as one JSON object: for scripts that count successes
    /// themselves.
    Wilson {
        /// Successes.
        #[arg(value_name = "SUCCESSES")]
        successes: u64,
        /// Trials (at least SUCCESSES).
        #[arg(value_name = "N")]
        n: u64,
    },
}

/// Which experiment.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ExperimentName {
    /// Reflex sets tsr, tsr+vsr, tsr+vsr+tr, all against flat, ±12°, 7°, a 3 cm step, 3 cm bumps
    /// and the Fig. 12 course: crossed rate and mean crossing time over varied starts.
    Ablation,
    /// Fig. 4: the robot's legs swinging from its held trunk (knees held), each driven by its
    /// own CPG with joint-angle feedback: half period against k_tsr, beside the leg's natural
    /// half period.
    Entrainment,
    /// Fig. 5: half the CPG walking period against leg length (0.15–0.35 m), τ matched to the
    /// swing leg's natural period.
    LegLength,
    /// Fig. 6: with the model's legs, half the walking period and the Joule loss against half the
    /// free CPG period.
    CpgPeriod,
    /// The basin: every unstated model value scaled alone over ±--span and all together in a
    /// Latin hypercube at ±--span/2; per value, the range over which flat walking (≥ 90% of
    /// starts) and the Fig. 12 course (≥ 60%) still hold.
    Sensitivity,
    /// The robustness envelope: Table 1's and every --gains table's success against the
    /// severity of each disturbance family (steps up and down, slopes, bumps, rough ground,
    /// pushes, friction, payload), and each curve's 90% and 50% edges.
    Envelope,
}

/// `experiment`.
#[derive(Args, Debug)]
pub struct ExperimentArgs {
    /// The experiment.
    #[arg(value_enum)]
    pub name: ExperimentName,
    /// Starts per cell (CPG phase and start x spread from --seed, as in simulate; default 16,
    /// envelope 64).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=4096))]
    pub starts: Option<u64>,
    /// Simulated time per start, s.
    #[arg(long, value_name = "S", default_value_t = 20.0, value_parser = positive_f32)]
    pub duration: f32,
    /// TOML model file.
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    /// Gain table, TOML or JSON; envelope: [LABEL=]FILE, repeatable, each beside Table 1.
    #[arg(long, value_name = "FILE", action = clap::ArgAction::Append)]
    pub gains: Vec<String>,
    /// Seed of the starts' spread.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub seed: u64,
    /// Directory for the experiment's CSV, SVG and Markdown summary (entrainment, leg-length,
    /// cpg-period; default: experiment-NAME).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub device: DeviceArgs,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// sensitivity: the one-at-a-time sweep's half-width as a fraction (default 0.3: ±30%); the
    /// Latin hypercube uses half of it.
    #[arg(long, value_name = "FRACTION")]
    pub span: Option<f32>,
    /// sensitivity: Latin hypercube samples (default 32; 0 for none).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(0..=10000))]
    pub lhs: Option<u64>,
    /// sensitivity: a comma list of the unstated values to sweep (default: all of them).
    #[arg(long, value_name = "LIST")]
    pub values: Option<String>,
    /// ablation: a terrain column (a Terrain SPEC, as simulate's --terrain); repeat it for more
    /// columns (default: flat, slope:7, slope:12, slope:-12, step:0.03, bumps:0.03, course).
    #[arg(long = "terrain", value_name = "SPEC", action = clap::ArgAction::Append)]
    pub terrains: Vec<String>,
    /// ablation: a row, a reflex set as --reflexes takes it (tsr,vsr); repeat it for more rows
    /// (default: tsr; tsr,vsr; tsr,vsr,tr; all).
    #[arg(long = "reflex-set", value_name = "LIST", action = clap::ArgAction::Append)]
    pub reflex_sets: Vec<String>,
    /// envelope: a family to sweep (step, drop, slope-up, slope-down, bumps, rough,
    /// push-forward, push-backward, friction, payload); repeat it for more (default: all).
    #[arg(long = "family", value_name = "NAME", action = clap::ArgAction::Append)]
    pub families: Vec<String>,
    /// A knee touching the ground is a fall, as the trunk is: the default (kneeling onto a block
    /// is not walking over it); kept for scripts written before it was.
    #[arg(long)]
    pub knee_falls: bool,
    /// A knee on the ground is not a fall: only the trunk touching is (the rule before
    /// `--knee-falls` became the default; a robot crawling on its knees may then cross).
    #[arg(long, conflicts_with = "knee_falls")]
    pub knees_allowed: bool,
    /// envelope: grid points per family, evenly over its default range.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(0..=64))]
    pub points: Option<u64>,
    /// envelope: keep each family's default grid; without it a grid whose curves still hold
    /// 50% at its end is widened (its span doubled, at its spacing) up to the family's limit.
    #[arg(long)]
    pub fixed_grid: bool,
    /// envelope: write one CSV row per table, family and point.
    #[arg(long, value_name = "FILE.csv")]
    pub csv: Option<PathBuf>,
    /// envelope: write an SVG, one panel per family, one curve per table with its band.
    #[arg(long, value_name = "FILE.svg")]
    pub svg: Option<PathBuf>,
}

impl ExperimentArgs {
    /// The starts per cell: --starts, or the experiment's default.
    pub fn starts_or(&self, default: u64) -> u64 {
        self.starts.unwrap_or(default)
    }

    /// The one gain table of an experiment that takes one (more is an error).
    pub fn one_gains(&self) -> Result<Option<PathBuf>, String> {
        match self.gains.as_slice() {
            [] => Ok(None),
            [g] => Ok(Some(PathBuf::from(g))),
            _ => Err("--gains: only experiment envelope takes more than one table".to_string()),
        }
    }
}

/// `--backend`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum BackendChoice {
    /// The rayon CPU backend.
    Cpu,
    /// The WGSL/wgpu GPU backend (any adapter, software ones included).
    Gpu,
    /// A hardware GPU when one exists, else the CPU (saying so on stderr).
    Auto,
}

/// `--controller`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ControllerChoice {
    /// The paper's CPG network with reflexes and the knee PD.
    Cpg,
    /// Joint PD holding the standing posture.
    Stand,
    /// Zero joint torques: a passive mechanism.
    #[value(name = "none")]
    Passive,
}

impl ControllerChoice {
    /// The engine's controller kind.
    pub fn kind(self) -> engine::ControllerKind {
        match self {
            Self::Cpg => engine::ControllerKind::Cpg,
            Self::Stand => engine::ControllerKind::Stand,
            Self::Passive => engine::ControllerKind::None,
        }
    }

    /// The name as `--controller` takes it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Cpg => "cpg",
            Self::Stand => "stand",
            Self::Passive => "none",
        }
    }
}

const SIMULATE_LONG: &str = "Run one instance or a batch of the robot and print per-instance \
metrics and a summary.

Instance 0 starts standing at trunk x = 0 with CPG phase 0. With --batch N > 1, instances \
1..N-1 are spread deterministically from --seed: a SplitMix64 stream (Steele, Lea, Flood 2014; \
state seeded with --seed) gives, for each instance in order, two uniform numbers \
u = (next() >> 11) / 2^53 in [0, 1): first the CPG phase (u), then the start-x offset \
(-0.05 + 0.1·u m). Instance i therefore starts the same whatever N is. With --terrain \
random:SEED[:D] (or rough:SEED:A), instance i walks random:(SEED+i):D (rough:(SEED+i):A); any \
other terrain is shared by all instances. With --push DV and no time, instance i's push time is \
drawn from [2, 3] s by its own SplitMix64 stream (seeded with --seed XOR a fixed salt), the same \
whatever N is. --init-state replaces the mechanical state of every instance (their CPG phases \
still differ).";

/// `simulate`.
#[derive(Args, Debug)]
pub struct SimulateArgs {
    /// TOML model file (default: the built-in Patrush-I analogue; `quadcpg model --toml` prints
    /// a template).
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    /// Terrain SPEC: flat, slope:DEG, step:H, drop:H, bumps:H, rough:SEED:A, course,
    /// random:SEED[:DIFFICULTY], or pieces joined with '+'.
    #[arg(long, value_name = "SPEC", default_value = "flat")]
    pub terrain: String,
    /// Simulated time per instance, s.
    #[arg(long, value_name = "S", default_value_t = 10.0, value_parser = positive_f32)]
    pub duration: f32,
    /// Time step, s (overrides the model's sim.dt; checked against the contact's stability).
    #[arg(long, value_name = "S", value_parser = positive_f32)]
    pub dt: Option<f32>,
    /// Number of instances.
    #[arg(long, value_name = "N", default_value_t = 1,
          value_parser = clap::value_parser!(u64).range(1..=MAX_BATCH))]
    pub batch: u64,
    /// Seed of the SplitMix64 stream that spreads instances 1..N-1 (see `simulate --help`).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub device: DeviceArgs,
    /// Gain table, TOML or JSON (by the .json extension); missing gains keep Table 1 values.
    #[arg(long, value_name = "FILE")]
    pub gains: Option<PathBuf>,
    /// Reflexes: none, all, or a comma list of tsr,vsr,tr,er,fr.
    #[arg(long, value_name = "LIST", default_value = "all")]
    pub reflexes: String,
    /// Controller: cpg (the paper's), stand (PD posture hold), none (passive).
    #[arg(long, value_enum, default_value_t = ControllerChoice::Cpg)]
    pub controller: ControllerChoice,
    /// JSON {"q": [...], "qd": [...]} with 11 numbers each in the coordinate order of
    /// `quadcpg model --json` (qd may be left out: zero).
    #[arg(long, value_name = "FILE")]
    pub init_state: Option<PathBuf>,
    /// Hold the trunk fixed in the air.
    #[arg(long)]
    pub fix_base: bool,
    /// A knee touching the ground is a fall, as the trunk is: the default (kneeling onto a block
    /// is not walking over it); kept for scripts written before it was.
    #[arg(long)]
    pub knee_falls: bool,
    /// A knee on the ground is not a fall: only the trunk touching is (the rule before
    /// `--knee-falls` became the default; a robot crawling on its knees may then cross).
    #[arg(long, conflicts_with = "knee_falls")]
    pub knees_allowed: bool,
    /// Push the trunk horizontally: Δv in m/s, |Δv| at most 3 (negative: backward; the impulse
    /// over the whole robot's mass), over 0.1 s from T s (left out: drawn per instance from
    /// [2, 3] s, as the walk goes on).
    #[arg(long, value_name = "DV[@T]", allow_hyphen_values = true)]
    pub push: Option<String>,
    /// The ground's friction coefficient μ in [0.01, 2], for every instance (default: the
    /// model's contact.friction).
    #[arg(long, value_name = "MU", allow_negative_numbers = true)]
    pub friction: Option<f32>,
    /// kg added at the trunk's centre of mass, its inertia grown with it (negative lightens it),
    /// from −0.5 to 2 times the trunk's mass.
    #[arg(long, value_name = "KG", allow_negative_numbers = true)]
    pub payload: Option<f32>,
    /// CSV of instance 0, one row per step (time, q, qd, torques, N_Tr, feeds, forces, contacts).
    ///
    /// Columns: time, q_*, qd_* (coordinate order), delivered
    /// {leg}_hip_torque and _knee_torque, {leg}_ntr, _feed_e, _feed_f, the force sensor {leg}_fx,
    /// _fz (the ground's force on the lower link, world frame; fz > 0 supports), the contact bit
    /// mask, {leg}_foot_contact and push_force (N, the push's horizontal force on the trunk).
    #[arg(long, value_name = "FILE.csv")]
    pub trace: Option<PathBuf>,
    /// Record instance 0's telemetry as MCAP (zstd chunks, JSON-schema channels; open it in
    /// Foxglove).
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// Record every N-th step (with --record).
    #[arg(long, value_name = "N", default_value_t = 10,
          value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    pub record_stride: u64,
    /// Write a self-contained animated SVG of instance 0 walking over its terrain (opens in any
    /// browser; keyframes every 0.04 s of the trace, the view following the trunk), with a bar
    /// per sensed signal and per gain the table's schedule or blend moves.
    #[arg(long, value_name = "FILE.svg")]
    pub animate: Option<PathBuf>,
    /// Write SVG plots of instance 0 into DIR: N_Tr and vertical force per leg with the
    /// supporting phases shaded, a gait diagram, the terrain with the trunk's path, and the
    /// sensed signals with each gain the table's schedule moves.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// `cpg`.
#[derive(Args, Debug)]
pub struct CpgArgs {
    /// Gain table, TOML or JSON (by the .json extension); missing gains keep Table 1 values.
    #[arg(long, value_name = "FILE")]
    pub gains: Option<PathBuf>,
    /// Override u0, the constant external input.
    #[arg(long, value_name = "X", allow_negative_numbers = true, value_parser = finite_f32)]
    pub u0: Option<f32>,
    /// Override τ, s.
    #[arg(long, value_name = "S", allow_negative_numbers = true, value_parser = finite_f32)]
    pub tau: Option<f32>,
    /// Override τ', s.
    #[arg(long, value_name = "S", allow_negative_numbers = true, value_parser = finite_f32)]
    pub tau_prime: Option<f32>,
    /// Override β, the self-inhibition.
    #[arg(long, value_name = "X", allow_negative_numbers = true, value_parser = finite_f32)]
    pub beta: Option<f32>,
    /// Override w_fe, the extensor–flexor mutual inhibition (<= 0).
    #[arg(long, value_name = "X", allow_negative_numbers = true, value_parser = finite_f32)]
    pub w_fe: Option<f32>,
    /// Integrated time, s (the limit cycle is measured over the second half).
    #[arg(long, value_name = "S", default_value_t = engine::controller::CPG_CHECK_DURATION,
          value_parser = positive_f32)]
    pub duration: f32,
    /// Euler step, s.
    #[arg(long, value_name = "S", default_value_t = engine::controller::CPG_CHECK_DT,
          value_parser = positive_f32)]
    pub dt: f32,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// `model`.
#[derive(Args, Debug)]
pub struct ModelArgs {
    /// TOML model file (default: the built-in Patrush-I analogue).
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    /// Parameters, coordinate order and derived values as one JSON object.
    #[arg(long, conflicts_with_all = ["mjcf", "mjcf_ankle", "toml"])]
    pub json: bool,
    /// An equivalent MuJoCo MJCF model on stdout, its joints in the coordinate order (qpos = q); the passive ankle is not in it (--mjcf-ankle).
    #[arg(long, conflicts_with_all = ["toml", "mjcf_ankle"])]
    pub mjcf: bool,
    /// The MJCF with the passive ankle as MuJoCo joints: a foot body on a spring hinge after each knee (15 joints; quadcpg's 11 by name).
    #[arg(long, conflicts_with = "toml")]
    pub mjcf_ankle: bool,
    /// The model as TOML on stdout: a template to edit and pass back with --model.
    #[arg(long)]
    pub toml: bool,
}

/// `terrain`.
#[derive(Args, Debug)]
pub struct TerrainArgs {
    /// flat, slope:DEG, step:H, bumps:H, course, random:SEED[:DIFFICULTY], or pieces joined with
    /// '+' (e.g. slope:12+step:0.03).
    #[arg(value_name = "SPEC", allow_hyphen_values = true)]
    pub spec: String,
    /// Print the profile as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Write an SVG picture of the profile to FILE.
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
}

/// `bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    #[command(flatten)]
    pub device: DeviceArgs,
    /// Number of instances.
    #[arg(long, value_name = "N", default_value_t = 1024,
          value_parser = clap::value_parser!(u64).range(1..=MAX_BATCH))]
    pub batch: u64,
    /// Steps per instance.
    #[arg(long, value_name = "N", default_value_t = 2000,
          value_parser = clap::value_parser!(u64).range(1..=u32::MAX as u64))]
    pub steps: u64,
    /// Terrain SPEC (random:SEED[:D] gives instance i random:(SEED+i):D).
    #[arg(long, value_name = "SPEC", default_value = "flat")]
    pub terrain: String,
    /// Seed of the instances' start spread (as in simulate).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub seed: u64,
    /// Gain table every instance runs, TOML or JSON (default Table 1): with a `[schedule]` or
    /// `[blend]`, the bench times the scheduled step.
    #[arg(long, value_name = "FILE")]
    pub gains: Option<PathBuf>,
    /// How the CPU backend steps: auto (16 instances side by side on the instruction set this
    /// machine runs fastest, timed once per process; QUADCPG_SIMD=NAME names it instead), none
    /// (one at a time: the scalar reference path), or sse2, avx2, avx512 (16 lanes compiled for
    /// that instruction set). Needs --backend cpu.
    #[arg(long, value_name = "ISA", default_value = "auto")]
    pub simd: String,
    /// Also time the scalar path on the same batch in the same sitting, check that both give
    /// bitwise the same results, and report the ratio. Needs --backend cpu.
    #[arg(long)]
    pub compare: bool,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

const OPTIMIZE_LONG: &str = "Run a gain-optimisation campaign and write its run directory.

Stages: CMA-ES (ask/tell, mirrored bounds, IPOP restarts) on per-generation scenario sets \
(common random numbers), with a noise treatment that adapts the episodes per candidate to how \
well two halves of each set agree on the ranking; an optional clarabel trust-region refinement; \
random search (if report.random_search) at exactly the same number of episodes; a selection \
among a few candidates on a validation set; and a held-out test of the tuned gains (random \
search's best) and Table 1 on fresh seeds. An episode succeeds when the robot crosses the goal \
line and still stands 2 s later; it stops once decided. Search bounds may name model values as \
\"model.<path>\" (co-design), and [scenarios.randomize_model] randomises model values per scenario.

DIR receives campaign.toml (the resolved campaign), checkpoint.json (after every batch, written \
atomically), history.csv, objective.svg/.csv, best.toml, best.json (the bare table, loadable with \
--gains), best.provenance.json, best.csv, report.md, and best.model.toml when model values were \
searched, and run.lock. A DIR that is not empty is refused unless --resume is given; --resume \
continues from checkpoint.json and ends as an uninterrupted run would (on the CPU backend). One \
process at a time writes a DIR: while it runs it holds run.lock (the operating system's file lock, \
released however the process ends, a SIGKILL included), and a second optimize, or a Python \
Campaign, on the same DIR exits 2 naming the holder's process id. \
`quadcpg optimize --print-default` prints the default campaign as a template; `--list-presets` \
names the embedded campaigns (`frontier-preview-round2`, the default, a gain schedule searched \
again from the shipped preview table; `frontier-preview-from-best`, its first round from the best \
fixed table; `frontier`, one fixed table; `paper`, the paper's terrains), and \
`--preset NAME` runs one.";

/// `optimize`.
#[derive(Args, Debug)]
pub struct OptimizeArgs {
    /// Campaign file (TOML); default: the embedded default campaign.
    #[arg(value_name = "CAMPAIGN.toml")]
    pub campaign: Option<PathBuf>,
    /// Run directory (created if missing; must be empty unless --resume).
    #[arg(long, value_name = "DIR", required_unless_present_any = ["print_default", "list_presets"])]
    pub out: Option<PathBuf>,
    /// Continue the campaign whose checkpoint.json is in DIR.
    #[arg(long)]
    pub resume: bool,
    /// Stop (resumably) after N batches of this invocation.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub stop_after: Option<u64>,
    /// Run the embedded campaign NAME instead of a file (`--list-presets` names them; the
    /// default is the first, `frontier`).
    #[arg(long, value_name = "NAME", conflicts_with = "campaign")]
    pub preset: Option<String>,
    /// List the embedded campaigns with a line on each, and exit.
    #[arg(long, conflicts_with_all = ["campaign", "resume", "preset", "print_default"])]
    pub list_presets: bool,
    /// Print the embedded default campaign (or --preset NAME's) as a template, and exit.
    #[arg(long, conflicts_with_all = ["campaign", "resume"])]
    pub print_default: bool,
    /// TOML model file (default: the built-in Patrush-I analogue).
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    #[command(flatten)]
    pub device: DeviceArgs,
    /// Print one JSON object on stdout at the end.
    #[arg(long)]
    pub json: bool,
}

/// Where a command's batches run: the device and the CPU's threads.
#[derive(Args, Clone, Copy, Debug)]
pub struct DeviceArgs {
    /// Which device steps the batches.
    #[arg(long, value_enum, default_value_t = BackendChoice::Auto)]
    pub backend: BackendChoice,
    /// CPU threads (default: all cores).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=MAX_THREADS))]
    pub threads: Option<u64>,
}

/// `evaluate`.
#[derive(Args, Debug)]
pub struct EvaluateArgs {
    /// Gain table to score, TOML or JSON (as export writes it).
    #[arg(long, value_name = "FILE")]
    pub gains: PathBuf,
    /// Held-out episodes (scenarios drawn from the campaign's distribution).
    #[arg(long, value_name = "N", default_value_t = 200,
          value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    pub episodes: u64,
    /// Seed of the held-out scenario set (its streams are disjoint from every search's).
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Exit with status 3 when the success rate is below RATE (in [0, 1]).
    #[arg(long, value_name = "RATE", value_parser = unit_f64)]
    pub min_success: Option<f64>,
    /// Do not run Table 1 beside the table (`table1` is then null): half the episodes, for
    /// studies that score many tables on one held-out set.
    #[arg(long)]
    pub no_table1: bool,
    /// Campaign whose scenario distribution, duration and reflexes to use (default: the
    /// embedded default campaign).
    #[arg(long, value_name = "CAMPAIGN.toml")]
    pub campaign: Option<PathBuf>,
    /// TOML model file.
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    #[command(flatten)]
    pub device: DeviceArgs,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// `export --format`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ExportFormat {
    /// best.toml: the gain table, provenance in comments.
    Toml,
    /// best.json: the bare gain table.
    Json,
    /// best.csv: gain, value, Table 1, searched range; provenance in comments.
    Csv,
    /// report.md.
    Md,
}

/// `export`.
#[derive(Args, Debug)]
pub struct ExportArgs {
    /// A finished campaign's run directory.
    #[arg(value_name = "RUN_DIR")]
    pub run_dir: PathBuf,
    /// Output format.
    #[arg(long, value_enum, default_value_t = ExportFormat::Toml)]
    pub format: ExportFormat,
    /// Same as --format json.
    #[arg(long, conflicts_with = "format")]
    pub json: bool,
    /// The co-designed model instead of the gain table (as best.model.toml; for campaigns that
    /// searched `model.*` values).
    #[arg(long, conflicts_with_all = ["format", "json"])]
    pub model: bool,
}

/// A number in [0, 1].
fn unit_f64(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if (0.0..=1.0).contains(&v) => Ok(v),
        _ => Err("expected a number in [0, 1]".into()),
    }
}

/// A finite number.
fn finite_f32(s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err("expected a finite number".into()),
    }
}

/// A finite number > 0.
fn positive_f32(s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err("expected a finite number > 0".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn the_command_line_definition_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn number_parsers_reject_nan_infinity_and_non_positive_values() {
        assert!(positive_f32("nan").is_err());
        assert!(positive_f32("inf").is_err());
        assert!(positive_f32("0").is_err());
        assert!(positive_f32("-1").is_err());
        assert_eq!(positive_f32("0.5"), Ok(0.5));
        assert!(finite_f32("NaN").is_err());
        assert_eq!(finite_f32("-3"), Ok(-3.0));
    }
}
