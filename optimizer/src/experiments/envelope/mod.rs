//! The robustness envelope: each gain table's success against the severity of each disturbance,
//! and the severity at which it breaks. One batch holds every table, family, grid point and start,
//! so a backend steps them together; every point's starts are the same for every table.

use engine::disturbance::DisturbanceSpec;
use engine::episode::EpisodeSetup;
use engine::state::{FLAG_STOP_WHEN_DECIDED, STATUS_FELL, STATUS_STOOD};
use engine::terrains::BatchTerrains;
use engine::{Backend, ControllerKind, Gains, InstanceParams, Model, ModelConsts};
use serde::{Deserialize, Serialize};

use crate::stats::wilson95;

mod grid;
mod output;

pub use grid::{Family, Grid};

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
        if self.extend {
            self.widen(model, reflexes, backend, &mut grids, &mut points)?;
        }
        let episodes = self.starts * points.iter().flatten().map(Vec::len).sum::<usize>();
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

    /// Widens each of `grids` whose curves (`points`, `[table][grid][point]`) do not all fall
    /// below 50% by its end, running the new points, until none is due or each is at its
    /// family's limit ([`Grid::widening`]).
    fn widen(
        &self,
        model: &Model,
        reflexes: u32,
        backend: &mut dyn Backend,
        grids: &mut [Grid],
        points: &mut [Vec<Vec<Point>>],
    ) -> Result<(), EnvelopeError> {
        loop {
            // Each grid's widening, where one is due, and which grid it widens.
            let wider: Vec<(usize, Grid)> = grids
                .iter()
                .enumerate()
                .filter(|(k, _)| points.iter().any(|t| holds_to_the_end(&t[*k], 0.5)))
                .filter_map(|(k, g)| g.widening().map(|w| (k, w)))
                .collect();
            if wider.is_empty() {
                return Ok(());
            }
            let new_grids: Vec<Grid> = wider.iter().map(|(_, g)| g.clone()).collect();
            for g in &new_grids {
                g.check().map_err(EnvelopeError::BadInput)?;
            }
            let more = self.run_points(model, reflexes, backend, &new_grids)?;
            for (j, (k, g)) in wider.iter().enumerate() {
                grids[*k].values.extend_from_slice(&g.values);
                for (t, m) in points.iter_mut().zip(&more) {
                    t[*k].extend(m[j].iter().cloned());
                }
            }
        }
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
}
