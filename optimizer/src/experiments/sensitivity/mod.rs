//! The sensitivity of walking to the model values the paper does not state
//! ([`engine::unstated`]): each value scaled alone over ±span around its default (a
//! one-at-a-time sweep), and all of them at once in a Latin hypercube. A point holds where flat
//! walking and the Fig. 12 course keep crossing. The command line's `experiment sensitivity` and
//! Python's `sensitivity` present what [`SensitivitySpec::run`] returns.

use std::fmt::Write as _;

use engine::controller::REFLEX_ALL;
use engine::inputs::BadInput;
use engine::starts::{SplitMix64, Start, instance_starts};
use engine::state::FLAG_STOP_WHEN_DECIDED;
use engine::terrains::{Profile, TerrainSet};
use engine::unstated::{UNSTATED, Unstated, unstated, unstated_names};
use engine::{Backend, ControllerKind, Gains, InstanceParams, Model, ModelConsts};
use serde::Serialize;

use crate::plot::Csv;

mod tornado;

/// The share of flat starts that must cross for flat walking to hold.
pub const FLAT_HOLDS: f32 = 0.9;
/// The share of course starts that must cross for the course to hold.
pub const COURSE_HOLDS: f32 = 0.6;
/// Grid points on each side of the default in the one-at-a-time sweep.
pub const SIDE_POINTS: i32 = 3;
/// The terrains of each point: flat walking and the paper's Fig. 12 course.
pub const SENSITIVITY_TERRAINS: [&str; 2] = ["flat", "course"];

/// What one model point did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PointResult {
    /// Share of the flat starts that crossed.
    pub flat_rate: f32,
    /// Share of the course starts that crossed.
    pub course_rate: f32,
    /// Why the model was refused (out of range, unstable at dt), if it was.
    pub refused: Option<String>,
}

impl PointResult {
    fn flat_holds(&self) -> bool {
        self.refused.is_none() && self.flat_rate >= FLAT_HOLDS
    }
    fn course_holds(&self) -> bool {
        self.refused.is_none() && self.course_rate >= COURSE_HOLDS
    }
}

/// One value's sweep.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ValueSweep {
    /// The unstated value's name.
    pub name: &'static str,
    /// Its default (the model's and gains' value).
    pub default: f32,
    /// The factors swept, ascending.
    pub factors: Vec<f32>,
    /// One result per factor.
    pub points: Vec<PointResult>,
    /// `[low, high]` factors of the contiguous range around 1 over which flat walking holds
    /// (null when it fails at the default itself).
    pub flat_range: Option<[f32; 2]>,
    /// The same for the course.
    pub course_range: Option<[f32; 2]>,
}

/// The contiguous range of factors around the default (index `mid`) where `holds` is true.
fn holding_range(factors: &[f32], mid: usize, holds: impl Fn(usize) -> bool) -> Option<[f32; 2]> {
    if !holds(mid) {
        return None;
    }
    let mut lo = mid;
    while lo > 0 && holds(lo - 1) {
        lo -= 1;
    }
    let mut hi = mid;
    while hi + 1 < factors.len() && holds(hi + 1) {
        hi += 1;
    }
    Some([factors[lo], factors[hi]])
}

/// A Latin hypercube sample's factors (one per value, in the sweep's order) and what it did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LhsSample {
    /// The factor on each value.
    pub factors: Vec<f32>,
    /// What the scaled model did.
    #[serde(flatten)]
    pub result: PointResult,
}

/// What to sweep, and on how many starts.
#[derive(Clone, Debug)]
pub struct SensitivitySpec {
    /// The values swept, in order.
    pub values: Vec<&'static Unstated>,
    /// The one-at-a-time sweep's half-width, a fraction in (0, 1); the hypercube spans half of it.
    pub span: f32,
    /// Latin hypercube samples.
    pub lhs: usize,
    /// Starts per terrain and point.
    pub starts: usize,
    /// Episode length, s.
    pub duration: f32,
    /// Seed of the starts and of the hypercube.
    pub seed: u64,
    /// A knee on the ground is a fall (`engine::state::FLAG_KNEE_FALLS`).
    pub knee_is_fall: bool,
}

/// What a sensitivity run found (the command line's `--json`, less its files).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Sensitivity {
    /// `"sensitivity"`.
    pub experiment: &'static str,
    /// The model and gains as given.
    pub baseline: PointResult,
    /// Each value's sweep.
    pub values: Vec<ValueSweep>,
    /// The hypercube's half-width (half the span).
    pub lhs_span: f32,
    /// Its samples.
    pub lhs_samples: usize,
    /// Samples where flat walking holds.
    pub lhs_flat_holds: usize,
    /// Samples where the course holds.
    pub lhs_course_holds: usize,
    /// Every sample.
    pub lhs: Vec<LhsSample>,
    /// Starts per terrain and point.
    pub starts: usize,
    /// Episode length, s.
    pub duration_s: f32,
    /// The sweep's half-width.
    pub span: f32,
    /// The seed.
    pub seed: u64,
}

impl SensitivitySpec {
    /// The values of a comma list given as `what` (every unstated value when `None`).
    pub fn values_from_list(
        what: &str,
        list: Option<&str>,
    ) -> Result<Vec<&'static Unstated>, BadInput> {
        let Some(list) = list else {
            return Ok(UNSTATED.iter().collect());
        };
        list.split(',')
            .map(|n| {
                unstated(n.trim()).ok_or_else(|| {
                    BadInput(format!(
                        "{what}: unknown value \"{}\"; expected a comma list of {}",
                        n.trim(),
                        unstated_names()
                    ))
                })
            })
            .collect()
    }

    /// The span given as `what`, checked: a fraction in (0, 1).
    pub fn check_span(what: &str, span: f32) -> Result<f32, BadInput> {
        if span > 0.0 && span < 1.0 {
            Ok(span)
        } else {
            Err(BadInput(format!(
                "{what} {span}: expected a fraction in (0, 1), e.g. 0.3 for ±30%"
            )))
        }
    }

    /// Runs the sweep and the hypercube for `model` and `gains`, `steps` steps per episode.
    pub fn run(
        &self,
        model: &Model,
        gains: &Gains,
        steps: u32,
        backend: &mut dyn Backend,
    ) -> Result<Sensitivity, engine::BackendError> {
        let starts = instance_starts(self.seed, self.starts);
        let profiles: Vec<Profile> = SENSITIVITY_TERRAINS
            .iter()
            .map(|s| Profile::from_spec(s).expect("built-in terrain specs are valid"))
            .collect();
        let set = TerrainSet::pack(&profiles);
        let flags = engine::state::knee_fall_flag(self.knee_is_fall);
        let baseline = run_point(backend, &set, model, gains, &starts, steps, flags)?;
        let span = self.span;
        let factors: Vec<f32> = (-SIDE_POINTS..=SIDE_POINTS)
            .map(|k| 1.0 + span * k as f32 / SIDE_POINTS as f32)
            .collect();
        let mid = SIDE_POINTS as usize;
        let mut sweeps = Vec::new();
        for u in &self.values {
            let mut points = Vec::new();
            for &f in &factors {
                points.push(if f == 1.0 {
                    baseline.clone()
                } else {
                    let (m, g) = engine::unstated::scaled(u, model, gains, f);
                    run_point(backend, &set, &m, &g, &starts, steps, flags)?
                });
            }
            let flat_range = holding_range(&factors, mid, |i| points[i].flat_holds());
            let course_range = holding_range(&factors, mid, |i| points[i].course_holds());
            sweeps.push(ValueSweep {
                name: u.name,
                default: u.get(model, gains),
                factors: factors.clone(),
                points,
                flat_range,
                course_range,
            });
        }
        let lhs_span = 0.5 * span;
        let mut rng = SplitMix64::new(self.seed ^ 0x5EED_1A75);
        let mut lhs = Vec::new();
        for unit in latin_hypercube(self.lhs, self.values.len(), &mut rng) {
            let f: Vec<f32> = unit
                .iter()
                .map(|&x| 1.0 + lhs_span * (2.0 * x as f32 - 1.0))
                .collect();
            let (mut m, mut g) = (model.clone(), *gains);
            for (u, &fi) in self.values.iter().zip(&f) {
                let v = u.get(&m, &g);
                u.set(&mut m, &mut g, v * fi);
            }
            let result = run_point(backend, &set, &m, &g, &starts, steps, flags)?;
            lhs.push(LhsSample { factors: f, result });
        }
        Ok(Sensitivity {
            experiment: "sensitivity",
            baseline,
            values: sweeps,
            lhs_span,
            lhs_samples: lhs.len(),
            lhs_flat_holds: lhs.iter().filter(|s| s.result.flat_holds()).count(),
            lhs_course_holds: lhs.iter().filter(|s| s.result.course_holds()).count(),
            lhs,
            starts: starts.len(),
            duration_s: self.duration,
            span,
            seed: self.seed,
        })
    }
}

impl Sensitivity {
    /// `sensitivity.csv`: one row per value and factor of the one-at-a-time sweep.
    pub fn csv(&self) -> String {
        let mut csv = Csv::new([
            "value",
            "default",
            "factor",
            "flat_rate",
            "course_rate",
            "refused",
        ]);
        for s in &self.values {
            for (f, p) in s.factors.iter().zip(&s.points) {
                csv.row([
                    s.name.to_string(),
                    s.default.to_string(),
                    f.to_string(),
                    p.flat_rate.to_string(),
                    p.course_rate.to_string(),
                    p.refused.clone().unwrap_or_default(),
                ]);
            }
        }
        csv.text()
    }

    /// `lhs.csv`: one row per hypercube sample, its factor on each value and what it did.
    pub fn lhs_csv(&self) -> String {
        let header = self.values.iter().map(|v| v.name.to_string());
        let mut csv =
            Csv::new(header.chain(["flat_rate", "course_rate", "refused"].map(String::from)));
        for s in &self.lhs {
            let factors = s.factors.iter().map(f32::to_string);
            csv.row(factors.chain([
                s.result.flat_rate.to_string(),
                s.result.course_rate.to_string(),
                u8::from(s.result.refused.is_some()).to_string(),
            ]));
        }
        csv.text()
    }

    /// `summary.md`: the basin of each value and the hypercube's share that holds.
    pub fn summary_md(&self) -> String {
        let pct = |r: Option<[f32; 2]>| {
            r.map_or("fails at the default".into(), |[lo, hi]| {
                format!("{:+.0}% … {:+.0}%", 100.0 * (lo - 1.0), 100.0 * (hi - 1.0))
            })
        };
        let wide = |r: Option<[f32; 2]>| r.is_some_and(|[lo, hi]| lo <= 0.8001 && hi >= 1.1999);
        let both_wide = self
            .values
            .iter()
            .filter(|s| wide(s.flat_range) && wide(s.course_range))
            .count();
        let points = 2 * SIDE_POINTS + 1;
        let mut summary = format!(
            "# Sensitivity of walking to the unstated model values\n\n\
             Each value scaled alone over ±{:.0}% ({} points), all reflexes, {} starts × {} s per terrain; flat walking holds at ≥ {:.0}% of flat starts crossing, the Fig. 12 course at ≥ {:.0}%.\n\n\
             At the default: flat {:.0}%, course {:.0}%.\n\n\
             Values whose flat walking *and* course both hold over at least ±20%: {} of {}.\n\n\
             | value | default | flat walking holds | course holds |\n|---|---|---|---|\n",
            100.0 * self.span,
            points,
            self.starts,
            self.duration_s,
            100.0 * FLAT_HOLDS,
            100.0 * COURSE_HOLDS,
            100.0 * self.baseline.flat_rate,
            100.0 * self.baseline.course_rate,
            both_wide,
            self.values.len()
        );
        for s in &self.values {
            let _ = writeln!(
                summary,
                "| `{}` | {} | {} | {} |",
                s.name,
                s.default,
                pct(s.flat_range),
                pct(s.course_range)
            );
        }
        let n = self.lhs.len().max(1) as f32;
        let _ = write!(
            summary,
            "\nLatin hypercube, all {} values at once within ±{:.0}%, {} samples: flat walking holds in {} ({:.0}%), the course in {} ({:.0}%).\n",
            self.values.len(),
            100.0 * self.lhs_span,
            self.lhs.len(),
            self.lhs_flat_holds,
            100.0 * self.lhs_flat_holds as f32 / n,
            self.lhs_course_holds,
            100.0 * self.lhs_course_holds as f32 / n
        );
        summary
    }

    /// `sensitivity.svg`: the tornado chart of the sweep ([`tornado::tornado_svg`]).
    pub fn tornado_svg(&self) -> String {
        tornado::tornado_svg(&self.values, self.span)
    }
}

/// Runs one model point: flat and course, every start, all reflexes.
fn run_point(
    backend: &mut dyn Backend,
    set: &TerrainSet,
    model: &Model,
    gains: &Gains,
    starts: &[Start],
    steps: u32,
    flags: u32,
) -> Result<PointResult, engine::BackendError> {
    if let Err(e) = model.validate().and_then(|()| gains.validate()) {
        return Ok(PointResult {
            flat_rate: 0.0,
            course_rate: 0.0,
            refused: Some(e.to_string()),
        });
    }
    let c = ModelConsts::from_model(model);
    let mut setups = Vec::with_capacity(SENSITIVITY_TERRAINS.len() * starts.len());
    for t in 0..SENSITIVITY_TERRAINS.len() {
        let params = InstanceParams {
            terrain: t as u32,
            controller: ControllerKind::Cpg as u32,
            flags: FLAG_STOP_WHEN_DECIDED | flags,
            reflexes: REFLEX_ALL,
        };
        setups.extend(engine::episode::standing_setups(
            &c,
            set,
            params,
            *gains,
            starts,
            |_| t as u32,
        ));
    }
    let results = backend.run(&c, set, &setups, steps)?;
    let rate = |cell: &[engine::EpisodeResult]| {
        cell.iter().filter(|r| r.episode(&c).success).count() as f32 / cell.len() as f32
    };
    let (flat, course) = results.split_at(starts.len());
    Ok(PointResult {
        flat_rate: rate(flat),
        course_rate: rate(course),
        refused: None,
    })
}

/// A Latin hypercube sample of `n` points in `dims` dimensions, each coordinate in [0, 1): every
/// dimension's n strata are each hit once, in an order shuffled by `rng`.
pub fn latin_hypercube(n: usize, dims: usize, rng: &mut SplitMix64) -> Vec<Vec<f64>> {
    let mut out = vec![Vec::with_capacity(dims); n];
    for _ in 0..dims {
        let mut perm: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            let j = (rng.next_u64() % (i as u64 + 1)) as usize;
            perm.swap(i, j);
        }
        for (row, p) in out.iter_mut().zip(perm) {
            row.push((p as f64 + rng.next_unit()) / n as f64);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holding_range_is_the_contiguous_run_around_the_default() {
        let f = [0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3];
        let holds = [false, true, true, true, true, false, true];
        assert_eq!(holding_range(&f, 3, |i| holds[i]), Some([0.8, 1.1]));
        assert_eq!(holding_range(&f, 3, |i| i != 3), None);
        assert_eq!(holding_range(&f, 3, |_| true), Some([0.7, 1.3]));
    }

    #[test]
    fn latin_hypercube_hits_every_stratum_of_every_dimension_once() {
        let n = 10;
        let pts = latin_hypercube(n, 4, &mut SplitMix64::new(3));
        for d in 0..4 {
            let mut strata: Vec<usize> = pts.iter().map(|p| (p[d] * n as f64) as usize).collect();
            strata.sort_unstable();
            assert_eq!(strata, (0..n).collect::<Vec<_>>(), "dimension {d}");
        }
    }
}
