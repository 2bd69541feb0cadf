//! The robustness envelope: each gain table's success against the severity of each disturbance,
//! and the severity at which it breaks. One batch holds every table, family, grid point and start,
//! so a backend steps them together; every point's starts are the same for every table.

use engine::disturbance::{
    DisturbanceSpec, FRICTION_RANGE, PAYLOAD_TRUNK_FRACTION, PUSH_DURATION, PUSH_DV_MAX, PushSpec,
};
use engine::episode::EpisodeSetup;
use engine::state::{FLAG_STOP_WHEN_DECIDED, STATUS_FELL, STATUS_STOOD};
use engine::terrains::BatchTerrains;
use engine::terrains::{
    MAX_BUMP_HEIGHT, MAX_DROP_HEIGHT, MAX_ROUGH_AMPLITUDE, MAX_SLOPE_DEG, MAX_STEP_HEIGHT,
};
use engine::{Backend, ControllerKind, Gains, InstanceParams, Model, ModelConsts};
use serde::{Deserialize, Serialize};

use crate::objective::wilson95;

mod output;

/// A family of disturbances, swept from mild to severe.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Family {
    /// `step:H`, a block across the path (cm).
    Step,
    /// `drop:H`, a step down (cm).
    Drop,
    /// `slope:+DEG` (deg).
    SlopeUp,
    /// `slope:-DEG` (deg).
    SlopeDown,
    /// `bumps:H` (cm).
    Bumps,
    /// `rough:SEED:A`, a fresh ground per start (cm).
    Rough,
    /// A forward push on flat ground (Δv, m/s).
    PushForward,
    /// A backward push on flat ground (Δv, m/s).
    PushBackward,
    /// Flat ground of friction μ, from 1 down.
    Friction,
    /// A payload on flat ground (% of the trunk's mass).
    Payload,
}

impl Family {
    /// Every family, in the order the envelope reports them.
    pub const ALL: [Family; 10] = [
        Family::Step,
        Family::Drop,
        Family::SlopeUp,
        Family::SlopeDown,
        Family::Bumps,
        Family::Rough,
        Family::PushForward,
        Family::PushBackward,
        Family::Friction,
        Family::Payload,
    ];

    /// The name `--family` takes.
    pub fn name(self) -> &'static str {
        match self {
            Family::Step => "step",
            Family::Drop => "drop",
            Family::SlopeUp => "slope-up",
            Family::SlopeDown => "slope-down",
            Family::Bumps => "bumps",
            Family::Rough => "rough",
            Family::PushForward => "push-forward",
            Family::PushBackward => "push-backward",
            Family::Friction => "friction",
            Family::Payload => "payload",
        }
    }

    /// The family of a name, or a one-line message listing them.
    pub fn parse(name: &str) -> Result<Family, String> {
        let n = name.trim().to_ascii_lowercase();
        Family::ALL
            .into_iter()
            .find(|f| f.name() == n)
            .ok_or_else(|| {
                let all: Vec<_> = Family::ALL.iter().map(|f| f.name()).collect();
                format!(
                    "unknown family {name:?}; expected one of {}",
                    all.join(", ")
                )
            })
    }

    /// The unit of its severity.
    pub fn unit(self) -> &'static str {
        match self {
            Family::Step | Family::Drop | Family::Bumps | Family::Rough => "cm",
            Family::SlopeUp | Family::SlopeDown => "deg",
            Family::PushForward | Family::PushBackward => "m/s",
            Family::Friction => "mu",
            Family::Payload => "% trunk",
        }
    }

    /// The default grid's mildest and most severe values: past where Table 1 and the shipped
    /// tables fail (friction falls from 1.0 to 0.1); `EnvelopeSpec::extend` widens a grid whose
    /// curves still hold at its end.
    pub fn default_range(self) -> [f64; 2] {
        match self {
            Family::Step | Family::Drop => [1.0, 10.0],
            Family::SlopeUp | Family::SlopeDown => [2.0, 30.0],
            Family::Bumps => [1.0, 6.0],
            Family::Rough => [0.5, 10.0],
            Family::PushForward | Family::PushBackward => [0.0, 1.2],
            Family::Friction => [1.0, 0.1],
            Family::Payload => [0.0, 150.0],
        }
    }

    /// The paper's own figure for this family, where it has one (3 cm obstacle, ±12° slopes,
    /// 3 cm bumps).
    pub fn paper_mark(self) -> Option<f64> {
        match self {
            Family::Step | Family::Bumps => Some(3.0),
            Family::SlopeUp | Family::SlopeDown => Some(12.0),
            _ => None,
        }
    }

    /// The smallest severity a grid may hold (a terrain feature needs a positive size; μ as
    /// `engine::disturbance::FRICTION_RANGE` allows).
    fn least(self) -> f64 {
        match self {
            Family::Step | Family::Drop | Family::Bumps | Family::Rough => 1e-3,
            Family::SlopeUp | Family::SlopeDown => 0.0,
            Family::PushForward | Family::PushBackward => 0.0,
            Family::Friction => tidy(f64::from(FRICTION_RANGE[0])),
            Family::Payload => 0.0,
        }
    }

    /// The largest severity a grid may hold: the bound the terrain specs and the disturbances
    /// themselves put on it (`terrains::spec`'s maxima, `engine::disturbance`'s ranges).
    fn most(self) -> f64 {
        let cm = |m: f32| tidy(f64::from(m) * 100.0);
        match self {
            Family::Step => cm(MAX_STEP_HEIGHT),
            Family::Drop => cm(MAX_DROP_HEIGHT),
            Family::Bumps => cm(MAX_BUMP_HEIGHT),
            Family::Rough => cm(MAX_ROUGH_AMPLITUDE),
            Family::SlopeUp | Family::SlopeDown => tidy(f64::from(MAX_SLOPE_DEG)),
            Family::PushForward | Family::PushBackward => tidy(f64::from(PUSH_DV_MAX)),
            Family::Friction => tidy(f64::from(FRICTION_RANGE[1])),
            Family::Payload => cm(PAYLOAD_TRUNK_FRACTION[1]),
        }
    }

    /// The most severe value the model takes in this family: the end of `least()..=most()`
    /// the family grows toward (μ falls, every other severity rises). A curve that still holds
    /// there is beyond the range.
    pub fn limit(self) -> f64 {
        match self {
            Family::Friction => self.least(),
            _ => self.most(),
        }
    }

    /// The terrain SPEC of its point at severity `v` (`rough` is seeded per start by the batch:
    /// start i walks `rough:(SEED+i):A`).
    pub fn terrain(self, v: f64, seed: u64) -> String {
        let m = v / 100.0;
        match self {
            Family::Step => format!("step:{m}"),
            Family::Drop => format!("drop:{m}"),
            Family::SlopeUp => format!("slope:{v}"),
            Family::SlopeDown => format!("slope:{}", -v),
            Family::Bumps => format!("bumps:{m}"),
            Family::Rough => format!("rough:{seed}:{m}"),
            _ => "flat".to_string(),
        }
    }

    /// The disturbances of its point at severity `v` on the model of trunk mass `trunk_kg`.
    pub fn disturbance(self, v: f64, trunk_kg: f32) -> DisturbanceSpec {
        let push = |dv: f64| PushSpec {
            dv: dv as f32,
            at: None,
            duration: PUSH_DURATION,
        };
        match self {
            Family::PushForward => DisturbanceSpec {
                push: Some(push(v)),
                ..Default::default()
            },
            Family::PushBackward => DisturbanceSpec {
                push: Some(push(-v)),
                ..Default::default()
            },
            Family::Friction => DisturbanceSpec {
                friction: Some(v as f32),
                ..Default::default()
            },
            Family::Payload => DisturbanceSpec {
                payload: Some((v / 100.0) as f32 * trunk_kg),
                ..Default::default()
            },
            _ => DisturbanceSpec::default(),
        }
    }
}

/// `v` to the micro-unit a grid's values keep (an f32 bound read as f64, 0.15 m as 15 cm).
fn tidy(v: f64) -> f64 {
    (v * 1e6).round() / 1e6
}

/// One family's grid: its name and the severities, mild to severe.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Grid {
    /// The family.
    pub family: Family,
    /// The severities, in the family's unit.
    pub values: Vec<f64>,
}

impl Grid {
    /// `points` values evenly over the family's default range (one point: its mildest).
    pub fn default_of(family: Family, points: usize) -> Result<Self, String> {
        let [lo, hi] = family.default_range();
        Self::even(family, lo, hi, points)
    }

    /// The default grids of the families named in `names` (every family when it is empty),
    /// `points` each: the set-up of every envelope a user asks for. `what_family` and
    /// `what_points` are the arguments as the front end spells them.
    pub fn defaults_for<S: AsRef<str>>(
        names: &[S],
        points: usize,
        what_family: &str,
        what_points: &str,
    ) -> Result<Vec<Grid>, engine::inputs::BadInput> {
        let families: Vec<Family> = if names.is_empty() {
            Family::ALL.to_vec()
        } else {
            names
                .iter()
                .map(|n| Family::parse(n.as_ref()))
                .collect::<Result<_, _>>()
                .map_err(|m| engine::inputs::BadInput(format!("{what_family} {m}")))?
        };
        families
            .into_iter()
            .map(|f| Grid::default_of(f, points))
            .collect::<Result<_, _>>()
            .map_err(|m| engine::inputs::BadInput(format!("{what_points} {points}: {m}")))
    }

    /// `points` values evenly from `lo` to `hi`.
    pub fn even(family: Family, lo: f64, hi: f64, points: usize) -> Result<Self, String> {
        if points == 0 {
            return Err(format!(
                "{}: an empty grid; expected at least 1 point",
                family.name()
            ));
        }
        let values = (0..points)
            .map(|k| {
                if points == 1 {
                    lo
                } else {
                    lo + (hi - lo) * k as f64 / (points - 1) as f64
                }
            })
            .map(tidy)
            .collect();
        let g = Self { family, values };
        g.check()?;
        Ok(g)
    }

    /// The points that double this grid's span beyond its most severe end, at its last spacing,
    /// stopped at the family's limit; `None` at the limit, or for a grid of one point.
    pub fn widening(&self) -> Option<Grid> {
        let f = self.family;
        let (first, last) = (*self.values.first()?, *self.values.last()?);
        let n = self.values.len();
        if n < 2 {
            return None;
        }
        let spacing = (last - self.values[n - 2]).abs();
        let limit = f.limit();
        let room = (limit - last).abs();
        if spacing <= 0.0 || room <= 1e-9 * limit.abs().max(1.0) {
            return None;
        }
        let toward = (limit - last).signum();
        let span = ((last - first).abs()).min(room);
        let end = last + toward * span;
        let count = ((span / spacing) - 1e-9).ceil().max(1.0) as usize;
        let values = (1..=count)
            .map(|k| {
                if k == count {
                    end
                } else {
                    last + toward * span * k as f64 / count as f64
                }
            })
            .map(tidy)
            .collect();
        Some(Grid { family: f, values })
    }

    /// Checks every value is finite and within what the family can build.
    pub fn check(&self) -> Result<(), String> {
        let f = self.family;
        if self.values.is_empty() {
            return Err(format!(
                "{}: an empty grid; expected at least 1 point",
                f.name()
            ));
        }
        for v in &self.values {
            if !(v.is_finite() && *v >= f.least() && *v <= f.most()) {
                return Err(format!(
                    "{}: severity {v} {} is outside [{}, {}]",
                    f.name(),
                    f.unit(),
                    f.least(),
                    f.most()
                ));
            }
        }
        Ok(())
    }
}

/// A gain table with its label.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// What the reports call it.
    pub label: String,
    /// The gains.
    pub gains: Gains,
}

/// What an envelope sweeps.
#[derive(Clone, Debug)]
pub struct EnvelopeSpec {
    /// The tables, Table 1 first.
    pub tables: Vec<Table>,
    /// The families' grids.
    pub grids: Vec<Grid>,
    /// Starts per point.
    pub starts: usize,
    /// s per episode.
    pub duration: f32,
    /// Seed of the starts, the push times and the rough grounds.
    pub seed: u64,
    /// A knee on the ground is a fall (`engine::state::FLAG_KNEE_FALLS`).
    pub knee_is_fall: bool,
    /// Widen each grid, doubling its span at its spacing up to the family's limit, until every
    /// table's curve has fallen below 50% or the limit is reached: so an edge is found, not
    /// bounded, wherever the model allows one.
    pub extend: bool,
}

/// One point of one table's curve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// The severity, in the family's unit.
    pub value: f64,
    /// Its terrain SPEC (start 0's, for rough ground).
    pub terrain: String,
    /// Its friction, payload (kg) and push, as `simulate --friction --payload --push` take them.
    pub disturbance: DisturbanceSpec,
    /// Starts run.
    pub starts: usize,
    /// Starts that crossed and stood `sim.success_hold` s later.
    pub successes: usize,
    /// `successes / starts`.
    pub success_rate: f64,
    /// Wilson 95% interval of the success rate.
    pub ci95: [f64; 2],
    /// Fraction that fell.
    pub fell_rate: f64,
    /// Fraction neither successful nor fallen (stopped short, or crossed and fell after).
    pub stalled_rate: f64,
    /// Mean time to the goal line of those that crossed, s.
    pub mean_time_s: Option<f64>,
}

/// Where a curve crosses a success threshold: the interpolated severity and the interval its
/// neighbours allow (the crossings of the Wilson bounds' curves), or which end of the grid it is
/// beyond.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Edge {
    /// The success rate it is the edge of.
    pub threshold: f64,
    /// The interpolated severity (the grid's end when `beyond` says so).
    pub value: f64,
    /// The severities where the curves of the Wilson lower and upper bounds cross, the smaller
    /// first (μ falls as friction grows severe, so its lower bound crosses at the larger μ).
    pub interval: [f64; 2],
    /// The grid's points around the crossing: the last at or above the threshold and the first
    /// below it (the grid's end twice when `beyond` says so). The edge's resolution.
    pub bracket: [f64; 2],
    /// `"mildest"` when even the mildest point is below the threshold; `"most-severe"` when the
    /// most severe point still holds it, and `"limit"` when that point is also the family's
    /// limit (`Family::limit`: beyond the range the model takes); absent when the curve crosses
    /// inside the grid.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub beyond: Option<String>,
}

/// One table's curve over one family.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Curve {
    /// The table's label.
    pub table: String,
    /// The family.
    pub family: Family,
    /// The family's unit.
    pub unit: String,
    /// The points, mild to severe.
    pub points: Vec<Point>,
    /// The last severity with success ≥ 90%.
    pub edge90: Edge,
    /// The last severity with success ≥ 50%.
    pub edge50: Edge,
}

/// The envelope: every table's curves.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Envelope {
    /// Per table and family, in the spec's order (tables outer).
    pub curves: Vec<Curve>,
    /// Starts per point.
    pub starts: usize,
    /// s per episode.
    pub duration_s: f32,
    /// The seed.
    pub seed: u64,
    /// Episodes run.
    pub episodes: usize,
}

/// The edge at `threshold` of the curve `ys` over `xs` (mild to severe): the first point below
/// the threshold, interpolated linearly against the point before it.
fn crossing(xs: &[f64], ys: &[f64], threshold: f64) -> (f64, Option<&'static str>) {
    match ys.iter().position(|&y| y < threshold) {
        None => (*xs.last().unwrap_or(&0.0), Some("most-severe")),
        Some(0) => (xs[0], Some("mildest")),
        Some(k) => {
            let (x0, x1, y0, y1) = (xs[k - 1], xs[k], ys[k - 1], ys[k]);
            let t = if y0 > y1 {
                (y0 - threshold) / (y0 - y1)
            } else {
                0.0
            };
            (x0 + t * (x1 - x0), None)
        }
    }
}

/// The edge of `points` at `threshold`.
pub fn edge(points: &[Point], threshold: f64) -> Edge {
    let xs: Vec<f64> = points.iter().map(|p| p.value).collect();
    let rate: Vec<f64> = points.iter().map(|p| p.success_rate).collect();
    let lo: Vec<f64> = points.iter().map(|p| p.ci95[0]).collect();
    let hi: Vec<f64> = points.iter().map(|p| p.ci95[1]).collect();
    let (value, beyond) = crossing(&xs, &rate, threshold);
    let (a, _) = crossing(&xs, &lo, threshold);
    let (b, _) = crossing(&xs, &hi, threshold);
    let bracket = match rate.iter().position(|&y| y < threshold) {
        Some(k) if k > 0 => [xs[k - 1], xs[k]],
        _ => [value, value],
    };
    Edge {
        threshold,
        value,
        interval: [a.min(b), a.max(b)],
        bracket,
        beyond: beyond.map(str::to_string),
    }
}

/// Why an envelope could not run.
#[derive(Debug, thiserror::Error)]
pub enum EnvelopeError {
    /// A bad grid, spec or disturbance; the message names it.
    #[error("{0}")]
    BadInput(String),
    /// The backend failed.
    #[error(transparent)]
    Backend(#[from] engine::BackendError),
}

impl EnvelopeSpec {
    /// Checks the spec against `model` before anything runs: non-empty tables and grids, the
    /// grids' values, every point's terrain and disturbance.
    pub fn check(&self, model: &Model) -> Result<(), EnvelopeError> {
        let bad = |m: String| Err(EnvelopeError::BadInput(m));
        if self.tables.is_empty() {
            return bad("no gain table; expected at least Table 1".into());
        }
        if self.grids.is_empty() {
            return bad("no family; expected at least one".into());
        }
        if self.starts == 0 {
            return bad("0 starts per point; expected at least 1".into());
        }
        for g in &self.grids {
            g.check().map_err(EnvelopeError::BadInput)?;
            for &v in &g.values {
                engine::terrains::Profile::from_spec(&g.family.terrain(v, self.seed))
                    .map_err(|e| EnvelopeError::BadInput(format!("{}: {e}", g.family.name())))?;
                g.family
                    .disturbance(v, model.trunk.mass)
                    .check(model, self.duration, ["friction", "payload", "push"])
                    .map_err(|e| {
                        EnvelopeError::BadInput(format!(
                            "{} at {v} {}: {}: {}",
                            g.family.name(),
                            g.family.unit(),
                            e.field,
                            e.message
                        ))
                    })?;
            }
        }
        Ok(())
    }

    /// Runs every table over every grid on `backend`, the model `model`, reflexes `reflexes`;
    /// with `extend`, then widens each grid whose curves do not all fall below 50% by its end
    /// (below).
    pub fn run(
        &self,
        model: &Model,
        reflexes: u32,
        backend: &mut dyn Backend,
    ) -> Result<Envelope, EnvelopeError> {
        self.check(model)?;
        let mut grids = self.grids.clone();
        let mut points = self.run_points(model, reflexes, backend, &grids)?;
        let mut episodes =
            self.tables.len() * self.starts * grids.iter().map(|g| g.values.len()).sum::<usize>();
        loop {
            if !self.extend {
                break;
            }
            // Each grid's widening, where one is due, and which grid it widens.
            let wider: Vec<(usize, Grid)> = grids
                .iter()
                .enumerate()
                .filter(|(k, _)| points.iter().any(|t| holds_to_the_end(&t[*k], 0.5)))
                .filter_map(|(k, g)| g.widening().map(|w| (k, w)))
                .collect();
            if wider.is_empty() {
                break;
            }
            let new_grids: Vec<Grid> = wider.iter().map(|(_, g)| g.clone()).collect();
            for g in &new_grids {
                g.check().map_err(EnvelopeError::BadInput)?;
            }
            let more = self.run_points(model, reflexes, backend, &new_grids)?;
            episodes += self.tables.len()
                * self.starts
                * new_grids.iter().map(|g| g.values.len()).sum::<usize>();
            for (j, (k, g)) in wider.iter().enumerate() {
                grids[*k].values.extend_from_slice(&g.values);
                for (t, m) in points.iter_mut().zip(&more) {
                    t[*k].extend(m[j].iter().cloned());
                }
            }
        }
        let mut curves = Vec::new();
        for (table, per_grid) in self.tables.iter().zip(points) {
            for (g, points) in grids.iter().zip(per_grid) {
                curves.push(Curve::of(&table.label, g.family, points));
            }
        }
        Ok(Envelope {
            curves,
            starts: self.starts,
            duration_s: self.duration,
            seed: self.seed,
            episodes,
        })
    }

    /// Every table's points over `grids`, stepped in one batch: `[table][grid][point]`. A
    /// point's starts, terrain and disturbance depend only on its value and the seed, so a
    /// point is the same whichever batch runs it.
    fn run_points(
        &self,
        model: &Model,
        reflexes: u32,
        backend: &mut dyn Backend,
        grids: &[Grid],
    ) -> Result<Vec<Vec<Vec<Point>>>, EnvelopeError> {
        let c = ModelConsts::from_model(model);
        let starts = engine::starts::instance_starts(self.seed, self.starts);
        // Every (family, point)'s terrains, packed in one set; each table's batch indexes it.
        let mut profiles = Vec::new();
        let mut first_profile = Vec::new();
        let mut per_start = Vec::new();
        for g in grids {
            for &v in &g.values {
                let spec = g.family.terrain(v, self.seed);
                let t = BatchTerrains::from_spec(&spec, self.starts)
                    .map_err(|m| EnvelopeError::BadInput(format!("{}: {m}", g.family.name())))?;
                first_profile.push(profiles.len());
                per_start.push(t.per_instance);
                profiles.extend(t.profiles);
            }
        }
        let set = engine::terrains::TerrainSet::pack(&profiles);
        let base = InstanceParams {
            terrain: 0,
            controller: ControllerKind::Cpg as u32,
            flags: FLAG_STOP_WHEN_DECIDED | engine::state::knee_fall_flag(self.knee_is_fall),
            reflexes,
        };
        let mut setups: Vec<EpisodeSetup> = Vec::new();
        for table in &self.tables {
            let mut point = 0;
            for g in grids {
                for &v in &g.values {
                    let (first, each) = (first_profile[point], per_start[point]);
                    let mut s = engine::episode::standing_setups(
                        &c,
                        &set,
                        base,
                        table.gains,
                        &starts,
                        |i| (first + if each { i } else { 0 }) as u32,
                    );
                    let d = g.family.disturbance(v, model.trunk.mass);
                    for (s, d) in s
                        .iter_mut()
                        .zip(d.for_instances(c.dt, self.seed, self.starts))
                    {
                        s.disturbance = d;
                    }
                    setups.extend(s);
                    point += 1;
                }
            }
        }
        let steps = engine::model::steps_in(f64::from(self.duration), f64::from(c.dt)) as u32;
        let results = backend.run(&c, &set, &setups, steps)?;
        let mut at = 0;
        let mut out = Vec::with_capacity(self.tables.len());
        for _ in &self.tables {
            let mut per_grid = Vec::with_capacity(grids.len());
            for g in grids {
                let mut points = Vec::with_capacity(g.values.len());
                for &v in &g.values {
                    let rs = &results[at..at + self.starts];
                    at += self.starts;
                    let d = g.family.disturbance(v, model.trunk.mass);
                    points.push(point_of(v, g.family.terrain(v, self.seed), d, rs));
                }
                per_grid.push(points);
            }
            out.push(per_grid);
        }
        Ok(out)
    }
}

/// Whether the curve of `points` is at or above `threshold` at its most severe point.
fn holds_to_the_end(points: &[Point], threshold: f64) -> bool {
    points.last().is_some_and(|p| p.success_rate >= threshold)
}

impl Curve {
    /// The curve of `table` over `family` through `points` (mild to severe), with its edges; an
    /// edge past a grid that reaches the family's limit is `beyond = "limit"`.
    pub fn of(table: &str, family: Family, points: Vec<Point>) -> Curve {
        let at_limit = points.last().is_some_and(|p| {
            (p.value - family.limit()).abs() <= 1e-9 * family.limit().abs().max(1.0)
        });
        let mark = |mut e: Edge| {
            if at_limit && e.beyond.as_deref() == Some("most-severe") {
                e.beyond = Some("limit".into());
            }
            e
        };
        Curve {
            table: table.to_string(),
            family,
            unit: family.unit().to_string(),
            edge90: mark(edge(&points, 0.9)),
            edge50: mark(edge(&points, 0.5)),
            points,
        }
    }
}

/// One point's statistics from its starts' results.
fn point_of(
    value: f64,
    terrain: String,
    disturbance: DisturbanceSpec,
    rs: &[engine::EpisodeResult],
) -> Point {
    let n = rs.len();
    let successes = rs
        .iter()
        .filter(|r| r.state.status & STATUS_STOOD != 0)
        .count();
    let fell = rs
        .iter()
        .filter(|r| r.state.status & STATUS_FELL != 0 && r.state.status & STATUS_STOOD == 0)
        .count();
    let times: Vec<f64> = rs
        .iter()
        .filter(|r| r.metrics.t_cross >= 0.0)
        .map(|r| f64::from(r.metrics.t_cross))
        .collect();
    let nf = n.max(1) as f64;
    Point {
        value,
        terrain,
        disturbance,
        starts: n,
        successes,
        success_rate: successes as f64 / nf,
        ci95: wilson95(successes as u64, n as u64),
        fell_rate: fell as f64 / nf,
        stalled_rate: (n - successes - fell) as f64 / nf,
        mean_time_s: (!times.is_empty()).then(|| times.iter().sum::<f64>() / times.len() as f64),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(value: f64, successes: usize, n: usize) -> Point {
        Point {
            value,
            terrain: String::new(),
            disturbance: DisturbanceSpec::default(),
            starts: n,
            successes,
            success_rate: successes as f64 / n as f64,
            ci95: wilson95(successes as u64, n as u64),
            fell_rate: 0.0,
            stalled_rate: 0.0,
            mean_time_s: None,
        }
    }

    #[test]
    fn the_edge_interpolates_between_the_last_point_above_and_the_first_below() {
        let points = [
            pt(1.0, 64, 64),
            pt(2.0, 60, 64),
            pt(3.0, 32, 64),
            pt(4.0, 0, 64),
        ];
        let e = edge(&points, 0.9);
        // 60/64 = 0.9375 at 2, 0.5 at 3: 0.9 is crossed 0.0375/0.4375 of the way.
        assert!((e.value - (2.0 + 0.0375 / 0.4375)).abs() < 1e-12, "{e:?}");
        assert_eq!(e.beyond, None);
        assert_eq!(e.bracket, [2.0, 3.0]);
        let e50 = edge(&points, 0.5);
        // 0.5 at 3 is not below 0.5: the crossing is between 3 and 4, at 3.
        assert!((e50.value - 3.0).abs() < 1e-12);
        // The Wilson curves bracket it.
        assert!(
            e.interval[0] <= e.value && e.value <= e.interval[1],
            "{e:?}"
        );
    }

    #[test]
    fn an_edge_beyond_the_grid_says_which_end() {
        let all = [pt(1.0, 64, 64), pt(2.0, 64, 64)];
        let e = edge(&all, 0.9);
        assert_eq!((e.value, e.beyond.as_deref()), (2.0, Some("most-severe")));
        let none = [pt(1.0, 10, 64), pt(2.0, 0, 64)];
        let e = edge(&none, 0.5);
        assert_eq!((e.value, e.beyond.as_deref()), (1.0, Some("mildest")));
    }

    #[test]
    fn a_grid_widens_by_its_span_at_its_spacing_and_stops_at_the_familys_limit() {
        // Payload 0..150 % in 8 points (spacing 21.4): 50 % of room left, so three points.
        let g = Grid::default_of(Family::Payload, 8).unwrap();
        let w = g.widening().unwrap();
        assert_eq!(w.values, vec![166.666667, 183.333333, 200.0]);
        assert_eq!(Family::Payload.limit(), 200.0);
        let at_limit = Grid::even(Family::Payload, 0.0, 200.0, 3).unwrap();
        assert_eq!(at_limit.widening(), None, "nothing past the limit");
        // Friction widens downward, to μ 0.01.
        let f = Grid::even(Family::Friction, 1.0, 0.8, 2).unwrap();
        assert_eq!(f.widening().unwrap().values, vec![0.6]);
        let f = Grid::default_of(Family::Friction, 8).unwrap();
        assert_eq!(f.widening().unwrap().values, vec![0.01]);
        // A step grid 1..4 cm at 1 cm doubles to 7 cm in three points.
        let s = Grid::even(Family::Step, 1.0, 4.0, 4).unwrap();
        assert_eq!(s.widening().unwrap().values, vec![5.0, 6.0, 7.0]);
        assert_eq!(
            Grid::even(Family::Step, 4.0, 4.0, 1).unwrap().widening(),
            None
        );
        for f in Family::ALL {
            let mut g = Grid::default_of(f, 5).unwrap();
            let mut rounds = 0;
            while let Some(w) = g.widening() {
                w.check().unwrap();
                g.values.extend(w.values);
                rounds += 1;
                assert!(
                    rounds < 20,
                    "{}: widening never reaches the limit",
                    f.name()
                );
            }
            assert_eq!(g.values.last(), Some(&f.limit()), "{}", f.name());
        }
    }

    #[test]
    fn a_curve_holding_at_the_familys_limit_is_beyond_the_range_and_short_of_it_is_not() {
        let holds = |v: f64| vec![pt(0.0, 64, 64), pt(v, 64, 64)];
        let c = Curve::of("t", Family::Payload, holds(200.0));
        assert_eq!(c.edge90.beyond.as_deref(), Some("limit"));
        assert_eq!(c.edge50.beyond.as_deref(), Some("limit"));
        let c = Curve::of("t", Family::Payload, holds(150.0));
        assert_eq!(c.edge90.beyond.as_deref(), Some("most-severe"));
        let falls = vec![pt(0.0, 64, 64), pt(200.0, 10, 64)];
        assert_eq!(Curve::of("t", Family::Payload, falls).edge90.beyond, None);
    }

    #[test]
    fn grids_refuse_empty_and_out_of_range_and_families_parse_by_name() {
        assert!(
            Grid::even(Family::Step, 1.0, 10.0, 0)
                .unwrap_err()
                .contains("empty grid")
        );
        assert!(
            Grid::even(Family::Step, -1.0, 10.0, 3)
                .unwrap_err()
                .contains("outside")
        );
        assert!(Grid::even(Family::Friction, 0.0, 1.0, 3).is_err());
        let g = Grid::default_of(Family::Friction, 8).unwrap();
        assert_eq!(g.values.first(), Some(&1.0));
        assert_eq!(g.values.last(), Some(&0.1));
        for f in Family::ALL {
            assert_eq!(Family::parse(f.name()), Ok(f));
            Grid::default_of(f, 6).unwrap();
        }
        assert!(
            Family::parse("hill")
                .unwrap_err()
                .contains("expected one of step, drop")
        );
    }
}
