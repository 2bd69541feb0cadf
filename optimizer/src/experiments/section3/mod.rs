//! The paper's Section 3 experiments (Figs. 4–6), for both front ends: `experiment entrainment |
//! leg-length | cpg-period` on the command line and `quadcpg.section3(...)` in Python. Each
//! returns its rows (as `--json` prints them), the files it writes (a CSV, its SVGs and a
//! Markdown summary) and the summary. The analyses themselves are [`entrainment`](mod@entrainment) (Fig. 4) and
//! [`walking`](mod@walking) (Figs. 5 and 6), run on any [`Backend`].

use engine::controller::{REFLEX_TSR, reflex_list};
use engine::{Backend, BackendError, Gains, Model};
use serde::Serialize;

use crate::plot::{Csv, line_chart};

pub mod entrainment;
pub mod walking;

pub use entrainment::*;
pub use walking::*;

/// The §3 experiments use the CPG with the tonic stretch reflex alone, as the paper's do.
pub const SECTION3_REFLEXES: u32 = REFLEX_TSR;

/// s: the entrained pendulum needs this long to settle on its limit cycle; a shorter duration
/// is raised to it.
pub const ENTRAINMENT_MIN_DURATION: f32 = 10.0;

/// Which figure of §3.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Figure {
    /// Fig. 4: a leg swinging from the held trunk, entrained by its CPG, against k_tsr.
    Entrainment,
    /// Fig. 5: the walking half period against leg length.
    LegLength,
    /// Fig. 6: the walking half period and the Joule loss against the free CPG period.
    CpgPeriod,
}

impl Figure {
    /// Every figure, in the paper's order.
    pub const ALL: [Figure; 3] = [Figure::Entrainment, Figure::LegLength, Figure::CpgPeriod];

    /// Its name on the command line (`experiment NAME`).
    pub fn name(self) -> &'static str {
        match self {
            Figure::Entrainment => "entrainment",
            Figure::LegLength => "leg-length",
            Figure::CpgPeriod => "cpg-period",
        }
    }

    /// Refuses, for `what` (`--gains`, `gains`), a table this figure would run without its
    /// schedule or blend: the entrainment drives a pendulum from the held trunk and senses nothing.
    pub fn check_gains(self, what: &str, gains: &Gains) -> engine::inputs::InputResult<()> {
        if self != Figure::Entrainment {
            return Ok(());
        }
        engine::inputs::without_schedule(
            what,
            gains,
            "experiment entrainment",
            "it drives a pendulum, not the robot, and senses nothing",
        )
    }

    /// The figure called `name`; the error lists every name.
    pub fn from_name(name: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|f| f.name() == name)
            .ok_or_else(|| {
                format!(
                    "{name:?}: no such experiment; expected entrainment, leg-length or cpg-period"
                )
            })
    }
}

/// What a §3 experiment gives: `json` is `experiment NAME --json` without its `files` (which
/// are the paths the front end wrote `files` to), `files` every file (name, contents) in the
/// order written, the summary last, and `duration_s` the simulated time per start it ran.
#[derive(Clone, Debug)]
pub struct Section3 {
    /// The rows and the run's settings.
    pub json: serde_json::Value,
    /// (file name, contents): a CSV, its SVGs, `summary.md`.
    pub files: Vec<(String, String)>,
    /// The Markdown summary (also `summary.md`).
    pub summary: String,
    /// s per start (the entrainment raises a shorter one to [`ENTRAINMENT_MIN_DURATION`]).
    pub duration_s: f32,
}

#[derive(Serialize)]
struct Out<T: Serialize> {
    experiment: &'static str,
    rows: Vec<T>,
    starts: usize,
    duration_s: f32,
    reflexes: String,
}

fn opt(v: Option<f32>) -> String {
    v.map_or(String::new(), |x| x.to_string())
}

/// Runs `figure` on `backend` with `model` and `gains`: `starts` starts per point (the walking
/// sweeps) for `duration` s each.
pub fn run(
    figure: Figure,
    backend: &mut dyn Backend,
    model: &Model,
    gains: &Gains,
    starts: usize,
    duration: f32,
) -> Result<Section3, BackendError> {
    let name = figure.name();
    let mut files: Vec<(String, String)> = Vec::new();
    let (json, summary, duration_s) = match figure {
        Figure::Entrainment => {
            let duration = duration.max(ENTRAINMENT_MIN_DURATION);
            let rows = entrainment(backend, model, gains, &ENTRAINMENT_K, duration)?;
            let mut csv = Csv::new([
                "k_tsr",
                "half_period_s",
                "natural_half_period_s",
                "free_cpg_half_period_s",
                "amplitude_rad",
            ]);
            for r in &rows {
                csv.row([
                    r.k_tsr.to_string(),
                    opt(r.half_period_s),
                    r.natural_half_period_s.to_string(),
                    r.free_cpg_half_period_s.to_string(),
                    r.amplitude_rad.to_string(),
                ]);
            }
            files.push(("entrainment.csv".into(), csv.text()));
            let pts = |f: fn(&EntrainmentRow) -> Option<f32>| {
                rows.iter()
                    .map(|r| (f64::from(r.k_tsr), f(r).map(f64::from)))
                    .collect::<Vec<_>>()
            };
            files.push((
                "entrainment.svg".into(),
                line_chart(
                    "Fig. 4: half period of a leg pendulum entrained by a CPG",
                    "k_tsr (1/rad)",
                    "half period (s)",
                    &[
                        ("entrained", pts(|r| r.half_period_s)),
                        ("pendulum T_sw/2", pts(|r| Some(r.natural_half_period_s))),
                    ],
                ),
            ));
            let mono = rows
                .windows(2)
                .all(|w| match (w[0].half_period_s, w[1].half_period_s) {
                    (Some(a), Some(b)) => b < a,
                    _ => false,
                });
            let summary = format!(
                "# Fig. 4: entrainment\n\nThe robot's legs swinging from its trunk held in the air (knees held at the stance angle by a stiff PD, the trot network's links cut), each driven by its own CPG with the tonic stretch reflex; τ, τ' scaled so the free CPG period equals the leg's natural period T_sw = {:.3} s. The left fore hip is measured over the second half of the run.\n\n| k_tsr | half period (s) | amplitude (rad) |\n|---|---|---|\n{}\nThe entrained half period {} with k_tsr (the paper: the larger k_tsr, the smaller the period).\n",
                2.0 * rows[0].natural_half_period_s,
                rows.iter()
                    .map(|r| format!(
                        "| {} | {} | {:.3} |\n",
                        r.k_tsr,
                        r.half_period_s.map_or("—".into(), |v| format!("{v:.3}")),
                        r.amplitude_rad
                    ))
                    .collect::<String>(),
                if mono {
                    "decreases monotonically"
                } else {
                    "does NOT decrease monotonically"
                }
            );
            let out = Out {
                experiment: name,
                rows,
                starts: 1,
                duration_s: duration,
                reflexes: "tsr".into(),
            };
            (serde_json::to_value(out), summary, duration)
        }
        Figure::LegLength | Figure::CpgPeriod => {
            let leg_length = figure == Figure::LegLength;
            let fig6_title = format!(
                "Fig. 6: half walking period against half the free CPG period ({:.2} m legs)",
                model.leg.thigh_length + model.leg.shank_length
            );
            let (rows, xname, xlabel, title): (Vec<WalkRow>, &str, &str, &str) = if leg_length {
                (
                    leg_length_sweep(
                        backend,
                        model,
                        gains,
                        SECTION3_REFLEXES,
                        &LEG_LENGTHS,
                        starts,
                        duration,
                    )?,
                    "leg_length_m",
                    "leg length (m)",
                    "Fig. 5: half walking period against leg length (T_cpg matched to T_sw)",
                )
            } else {
                (
                    cpg_period_sweep(
                        backend,
                        model,
                        gains,
                        SECTION3_REFLEXES,
                        &cpg_half_periods(),
                        starts,
                        duration,
                    )?,
                    "free_cpg_half_period_s",
                    "half free CPG period (s)",
                    &fig6_title,
                )
            };
            let x = |r: &WalkRow| {
                if leg_length {
                    f64::from(r.leg_length_m)
                } else {
                    f64::from(r.free_cpg_half_period_s)
                }
            };
            let mut csv = Csv::new([
                "leg_length_m",
                "free_cpg_half_period_s",
                "natural_half_period_s",
                "walking_half_period_s",
                "stance_free_duration_s",
                "stable_rate",
                "joule_per_m",
                "speed_mps",
            ]);
            for r in &rows {
                csv.row([
                    r.leg_length_m.to_string(),
                    r.free_cpg_half_period_s.to_string(),
                    r.natural_half_period_s.to_string(),
                    opt(r.walking_half_period_s),
                    opt(r.stance_free_duration_s),
                    r.stable_rate.to_string(),
                    opt(r.joule_per_m),
                    opt(r.speed_mps),
                ]);
            }
            files.push((format!("{name}.csv"), csv.text()));
            let pts = |f: &dyn Fn(&WalkRow) -> Option<f32>| {
                rows.iter()
                    .map(|r| (x(r), f(r).map(f64::from)))
                    .collect::<Vec<_>>()
            };
            files.push((
                format!("{name}.svg"),
                line_chart(
                    title,
                    xlabel,
                    "s",
                    &[
                        ("walking T_cpg^w/2", pts(&|r| r.walking_half_period_s)),
                        ("swing leg T_sw/2", pts(&|r| Some(r.natural_half_period_s))),
                        (
                            "stance free motion D_sp",
                            pts(&|r| r.stance_free_duration_s),
                        ),
                        (
                            "free CPG T_cpg^0/2",
                            pts(&|r| Some(r.free_cpg_half_period_s)),
                        ),
                    ],
                ),
            ));
            files.push((
                format!("{name}-energy.svg"),
                line_chart(
                    "Joule loss per metre (stable starts)",
                    xlabel,
                    "J/m",
                    &[("Joule loss", pts(&|r| r.joule_per_m))],
                ),
            ));
            let stable: Vec<&WalkRow> = rows.iter().filter(|r| r.stable_rate >= 0.5).collect();
            let band = match (stable.first(), stable.last()) {
                (Some(a0), Some(b0)) => format!("{:.3}–{:.3}", x(a0), x(b0)),
                _ => "none".into(),
            };
            let best = stable
                .iter()
                .filter(|r| r.joule_per_m.is_some())
                .min_by(|p, q| p.joule_per_m.partial_cmp(&q.joule_per_m).unwrap());
            let summary = format!(
                "# {title}\n\nCPG with the tonic stretch reflex, {starts} starts per point, {duration} s each on flat ground. A point is stable when at least half of its starts walk (at 0.1 m/s or more) without falling.\n\n- stable band ({xname}): {band}\n- least Joule loss per metre: {}\n\n| {xname} | walking half period (s) | stable | J/m |\n|---|---|---|---|\n{}",
                best.map_or("—".into(), |r| format!(
                    "{:.2} J/m at {:.3}",
                    r.joule_per_m.unwrap(),
                    x(r)
                )),
                rows.iter()
                    .map(|r| format!(
                        "| {:.3} | {} | {:.0}% | {} |\n",
                        x(r),
                        r.walking_half_period_s
                            .map_or("—".into(), |v| format!("{v:.3}")),
                        100.0 * r.stable_rate,
                        r.joule_per_m.map_or("—".into(), |v| format!("{v:.2}"))
                    ))
                    .collect::<String>()
            );
            let out = Out {
                experiment: name,
                rows,
                starts,
                duration_s: duration,
                reflexes: reflex_list(SECTION3_REFLEXES),
            };
            (serde_json::to_value(out), summary, duration)
        }
    };
    // Plain rows of numbers and strings: serialising them cannot fail.
    let json = json.expect("the rows serialise");
    files.push(("summary.md".into(), summary.clone()));
    Ok(Section3 {
        json,
        files,
        summary,
        duration_s,
    })
}
