//! The envelope's families and their grids: what each family sweeps, its unit, its default
//! range and its limit (the most its inputs take), and the grid of severities, with its
//! widening past its end.

use engine::disturbance::{
    DisturbanceSpec, FRICTION_RANGE, PAYLOAD_TRUNK_FRACTION, PUSH_DURATION, PUSH_DV_MAX, PushSpec,
};
use engine::terrains::{
    MAX_BUMP_HEIGHT, MAX_DROP_HEIGHT, MAX_ROUGH_AMPLITUDE, MAX_SLOPE_DEG, MAX_STEP_HEIGHT,
};
use serde::{Deserialize, Serialize};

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

#[cfg(test)]
mod tests {
    use super::*;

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
