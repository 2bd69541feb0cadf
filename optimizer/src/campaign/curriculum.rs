//! The curriculum, after legged_gym's terrain levels: each family's difficulty range is cut into
//! `levels` equal bands, and the search draws each family's scenarios from the band of its current
//! level, so that candidates are scored where their scores differ. After each CMA-ES generation a
//! family's level goes up one when the population crossed its episodes at least `promote` of the
//! time, and down one below `demote`. The selection and the held-out test always use the whole,
//! fixed distribution. The levels are part of the campaign's state (exact resume).

use serde::{Deserialize, Serialize};

use crate::campaign::objective::Outcome;
use crate::campaign::scenario::{Distribution, Scenario};
use crate::error::FieldError;

/// `[curriculum]` of a campaign.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CurriculumConfig {
    /// Whether the search draws from the levels' bands (false: the whole distribution).
    pub enabled: bool,
    /// Bands per family's difficulty range.
    pub levels: u32,
    /// The level every family starts at (0: the easiest band).
    pub start_level: u32,
    /// Success rate of the generation on a family at or above which its level goes up.
    pub promote: f64,
    /// Success rate below which it goes down.
    pub demote: f64,
}

impl Default for CurriculumConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            levels: 8,
            start_level: 0,
            promote: 0.8,
            demote: 0.4,
        }
    }
}

impl CurriculumConfig {
    /// Whether this is the default (off): such a table is left out of written campaigns, so that
    /// campaigns and checkpoints of builds before the curriculum read and write back unchanged.
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// Checks every field; the error names it.
    pub fn validate(&self) -> Result<(), FieldError> {
        if !(1..=100).contains(&self.levels) {
            return Err(FieldError::new(
                "curriculum.levels",
                format!("{}: expected 1 to 100 bands", self.levels),
            ));
        }
        if self.start_level >= self.levels {
            return Err(FieldError::new(
                "curriculum.start_level",
                format!(
                    "{}: expected a level below curriculum.levels ({})",
                    self.start_level, self.levels
                ),
            ));
        }
        let (d, p) = (self.demote, self.promote);
        if !(d.is_finite() && p.is_finite() && 0.0 <= d && d < p && p <= 1.0) {
            return Err(FieldError::new(
                "curriculum.promote",
                format!(
                    "promote = {p}, demote = {d}: expected success rates with 0 <= demote < promote <= 1"
                ),
            ));
        }
        Ok(())
    }
}

/// The levels: one per family of the distribution, in its order.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Curriculum {
    /// Each family's level, 0 to `levels − 1`.
    pub levels: Vec<u32>,
}

impl Curriculum {
    /// Every one of `families` at the configured start level.
    pub fn new(config: &CurriculumConfig, families: usize) -> Self {
        Self {
            levels: vec![config.start_level; families],
        }
    }

    /// `base` with each family's difficulty range narrowed to its level's band.
    pub fn distribution(&self, config: &CurriculumConfig, base: &Distribution) -> Distribution {
        let mut d = base.clone();
        let n = f64::from(config.levels.max(1));
        for (f, &level) in d.families.iter_mut().zip(&self.levels) {
            let [lo, hi] = f.difficulty;
            let w = (hi - lo) / n;
            let l = f64::from(level);
            f.difficulty = [lo + l * w, (lo + (l + 1.0) * w).min(hi)];
        }
        d
    }

    /// Moves each family's level by the generation's outcomes (`outcomes[c][s]`, on `scenarios`):
    /// up one at a success rate ≥ `promote`, down one below `demote`. Returns one line per
    /// family that moved.
    pub fn tell(
        &mut self,
        config: &CurriculumConfig,
        names: &[&str],
        scenarios: &[Scenario],
        outcomes: &[Vec<Outcome>],
    ) -> Vec<String> {
        let mut tally = vec![(0usize, 0usize); self.levels.len()];
        for row in outcomes {
            for (s, o) in scenarios.iter().zip(row) {
                if let Some(t) = tally.get_mut(s.family) {
                    t.0 += usize::from(o.success);
                    t.1 += 1;
                }
            }
        }
        let mut moved = Vec::new();
        for (k, (&(won, n), level)) in tally.iter().zip(self.levels.iter_mut()).enumerate() {
            if n == 0 {
                continue;
            }
            let rate = won as f64 / n as f64;
            let before = *level;
            if rate >= config.promote && *level + 1 < config.levels {
                *level += 1;
            } else if rate < config.demote && *level > 0 {
                *level -= 1;
            }
            if *level != before {
                let name = names.get(k).copied().unwrap_or("?");
                moved.push(format!(
                    "curriculum: {name} level {before} -> {} ({won} of {n} episodes succeeded)",
                    *level
                ));
            }
        }
        moved
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::campaign::file::family as fam;
    use crate::campaign::scenario::FamilyKind;
    use crate::search::rng::Split;

    fn dist() -> Distribution {
        Distribution {
            families: vec![
                fam(FamilyKind::Step, [0.0, 1.6]),
                fam(FamilyKind::SlopeUp, [0.4, 0.8]),
            ],
            phase: [0.0, 1.0],
            start_x_m: [0.0, 0.0],
            randomize_model: Default::default(),
            model_variants: 4,
            friction: None,
            payload: None,
        }
    }

    fn outcome(success: bool) -> Outcome {
        Outcome {
            success,
            ..Outcome::infeasible()
        }
    }

    #[test]
    fn each_level_draws_its_own_band_of_the_familys_range() {
        let cfg = CurriculumConfig {
            enabled: true,
            levels: 4,
            ..CurriculumConfig::default()
        };
        let c = Curriculum { levels: vec![2, 3] };
        let d = c.distribution(&cfg, &dist());
        let a = d.families[0].difficulty;
        assert!(
            (a[0] - 0.8).abs() < 1e-12 && (a[1] - 1.2).abs() < 1e-12,
            "{a:?}"
        );
        let b = d.families[1].difficulty;
        assert!((b[0] - 0.7).abs() < 1e-12 && b[1] == 0.8, "{b:?}");
        for s in d.sample(5, Split::Search, 0, 40) {
            let [lo, hi] = d.families[s.family].difficulty;
            assert!((lo..=hi).contains(&s.difficulty));
        }
    }

    #[test]
    fn a_family_is_promoted_at_promote_and_demoted_below_demote() {
        let cfg = CurriculumConfig {
            enabled: true,
            levels: 3,
            ..CurriculumConfig::default()
        };
        let set = dist().sample(1, Split::Search, 0, 10);
        let step: Vec<bool> = set.iter().map(|s| s.family == 0).collect();
        // Two candidates: every step episode succeeds (rate 1), no slope episode (rate 0).
        let row: Vec<Outcome> = step.iter().map(|&s| outcome(s)).collect();
        let outcomes = vec![row.clone(), row];
        let mut cur = Curriculum { levels: vec![0, 1] };
        let moved = cur.tell(&cfg, &["step", "slope_up"], &set, &outcomes);
        assert_eq!(cur.levels, vec![1, 0]);
        assert_eq!(moved.len(), 2);
        assert!(
            moved[0].starts_with("curriculum: step level 0 -> 1"),
            "{moved:?}"
        );
        // At the top a family stays; at the bottom too.
        let mut cur = Curriculum { levels: vec![2, 0] };
        assert!(
            cur.tell(&cfg, &["step", "slope_up"], &set, &outcomes)
                .is_empty()
        );
        assert_eq!(cur.levels, vec![2, 0]);
        // Between demote and promote nothing moves: 0.5 here.
        let half: Vec<Vec<Outcome>> = vec![(0..set.len()).map(|i| outcome(i % 2 == 0)).collect()];
        let mut cur = Curriculum { levels: vec![1, 1] };
        let rates: Vec<f64> = (0..2)
            .map(|f| {
                let (won, n) = set
                    .iter()
                    .zip(&half[0])
                    .filter(|(s, _)| s.family == f)
                    .fold((0, 0), |(w, n), (_, o)| (w + usize::from(o.success), n + 1));
                won as f64 / n as f64
            })
            .collect();
        let expect: Vec<u32> = rates
            .iter()
            .map(|&r| {
                if r >= 0.8 {
                    2
                } else if r < 0.4 {
                    0
                } else {
                    1
                }
            })
            .collect();
        cur.tell(&cfg, &["step", "slope_up"], &set, &half);
        assert_eq!(cur.levels, expect, "rates {rates:?}");
    }

    #[test]
    fn bad_settings_name_their_field() {
        let bad = |c: CurriculumConfig| c.validate().unwrap_err().field;
        let d = CurriculumConfig::default();
        assert_eq!(
            bad(CurriculumConfig {
                levels: 0,
                ..d.clone()
            }),
            "curriculum.levels"
        );
        assert_eq!(
            bad(CurriculumConfig {
                start_level: 8,
                ..d.clone()
            }),
            "curriculum.start_level"
        );
        assert_eq!(
            bad(CurriculumConfig {
                promote: 0.3,
                ..d.clone()
            }),
            "curriculum.promote"
        );
        d.validate().unwrap();
    }
}
