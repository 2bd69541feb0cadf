//! The scenario distribution: terrain families, each with a difficulty range (legged_gym style:
//! every terrain parameter is the `terrains` crate's linear function of a difficulty; [0, 1] spans
//! the paper's range and beyond 1, up to [`MAX_DIFFICULTY`], the same line extends past it), the
//! layout (where the feature starts, bump spacing), the initial CPG phase and the
//! start x.
//!
//! A scenario set is drawn for a `(split, generation)`: every candidate of a generation meets
//! the same set (common random numbers). Families are stratified by weight (largest remainder),
//! difficulties are stratified within each family (one draw per equal-width stratum), and every
//! other quantity is drawn from its own purpose's stream keyed by `(generation, index)`, so that
//! changing e.g. the phase range does not move any terrain.

use engine::ModelValueId;
use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::error::FieldError;
use crate::search::rng::{Purpose, Split, Stream};

mod drawn;
mod family;

pub use drawn::*;
pub use family::*;

fn default_phase() -> [f64; 2] {
    [0.0, 1.0]
}
fn default_start_x() -> [f64; 2] {
    [-0.05, 0.05]
}

/// The distribution: families, initial phase and start x.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Distribution {
    /// Terrain families.
    pub families: Vec<Family>,
    /// Initial CPG phase range within [0, 1].
    #[serde(default = "default_phase")]
    pub phase: [f64; 2],
    /// Trunk start x range, m (within [-1, 0.9]: before the features).
    #[serde(default = "default_start_x")]
    pub start_x_m: [f64; 2],
    /// Domain randomisation (legged_gym style): model value path → relative half-range `r`.
    /// Each scenario set holds `model_variants` variants of the model, each value of a variant
    /// scaled by a factor drawn uniformly in `[1 − r, 1 + r]`; scenario `i` runs variant
    /// `i mod model_variants`. Empty: every scenario runs the campaign's model.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub randomize_model: BTreeMap<String, f64>,
    /// Model variants per scenario set (with `randomize_model`).
    #[serde(default = "default_variants")]
    pub model_variants: u32,
    /// The ground's friction μ, drawn per scenario uniformly in `[low, high]` (absent: the
    /// model's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction: Option<[f64; 2]>,
    /// A payload at the trunk's centre as a fraction of the trunk's mass, drawn per scenario
    /// uniformly in `[low, high]` (absent: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub payload: Option<[f64; 2]>,
}

fn default_variants() -> u32 {
    4
}

fn check_range(field: &str, r: [f64; 2], lo: f64, hi: f64, what: &str) -> Result<(), FieldError> {
    if !r[0].is_finite() || !r[1].is_finite() {
        return Err(FieldError::new(
            field,
            format!("[{}, {}]: expected finite numbers ({what})", r[0], r[1]),
        ));
    }
    if r[0] > r[1] {
        return Err(FieldError::new(
            field,
            format!("[{}, {}]: inverted range; expected low <= high", r[0], r[1]),
        ));
    }
    if r[0] < lo || r[1] > hi {
        return Err(FieldError::new(
            field,
            format!("[{}, {}] leaves [{lo}, {hi}] ({what})", r[0], r[1]),
        ));
    }
    Ok(())
}

impl Distribution {
    /// Checks every field (`prefix` is the campaign's table, e.g. `scenarios`).
    pub fn validate(&self, prefix: &str) -> Result<(), FieldError> {
        if self.families.is_empty() {
            return Err(FieldError::new(
                &format!("{prefix}.families"),
                "no terrain family; give at least one [[scenarios.families]] with a kind",
            ));
        }
        for (i, f) in self.families.iter().enumerate() {
            let p = format!("{prefix}.families[{i}]");
            if !(f.weight.is_finite() && f.weight > 0.0) {
                return Err(FieldError::new(
                    &format!("{p}.weight"),
                    format!("{}: expected a finite number > 0", f.weight),
                ));
            }
            check_range(
                &format!("{p}.difficulty"),
                f.difficulty,
                0.0,
                MAX_DIFFICULTY,
                "difficulty",
            )?;
            check_range(&format!("{p}.position_m"), f.position_m, 0.0, 5.0, "m")?;
            check_range(&format!("{p}.bump_gap_m"), f.bump_gap_m, 0.0, 2.0, "m")?;
            if !(f.slope_run_m.is_finite() && f.slope_run_m > 0.0 && f.slope_run_m <= 10.0) {
                return Err(FieldError::new(
                    &format!("{p}.slope_run_m"),
                    format!("{}: expected a run in (0, 10] m", f.slope_run_m),
                ));
            }
            if !(1..=50).contains(&f.bump_count) {
                return Err(FieldError::new(
                    &format!("{p}.bump_count"),
                    format!("{}: expected 1 to 50 bumps", f.bump_count),
                ));
            }
        }
        check_range(
            &format!("{prefix}.phase"),
            self.phase,
            0.0,
            1.0,
            "CPG phase",
        )?;
        check_range(
            &format!("{prefix}.start_x_m"),
            self.start_x_m,
            -1.0,
            0.9,
            "m",
        )?;
        if let Some(mu) = self.friction {
            let [lo, hi] = engine::disturbance::FRICTION_RANGE.map(f64::from);
            check_range(&format!("{prefix}.friction"), mu, lo, hi, "friction μ")?;
        }
        if let Some(p) = self.payload {
            let [lo, hi] = engine::disturbance::PAYLOAD_TRUNK_FRACTION.map(f64::from);
            check_range(
                &format!("{prefix}.payload"),
                p,
                lo,
                hi,
                "fraction of the trunk's mass",
            )?;
        }
        if !(1..=64).contains(&self.model_variants) {
            return Err(FieldError::new(
                &format!("{prefix}.model_variants"),
                format!(
                    "{}: expected 1 to 64 model variants per set",
                    self.model_variants
                ),
            ));
        }
        for (path, &r) in &self.randomize_model {
            let f = format!(
                "{prefix}.randomize_model.{}",
                engine::model::printable(path)
            );
            let id = match ModelValueId::parse(path) {
                Some(id) if !id.is_sim() => id,
                _ => {
                    return Err(FieldError::new(
                        &f,
                        "expected a model path such as hip_motor.damping (no model. prefix, no sim.*)",
                    ));
                }
            };
            if !(r.is_finite() && r > 0.0 && r < 1.0) {
                return Err(FieldError::new(
                    &f,
                    format!("{r}: expected a relative half-range in (0, 1), e.g. 0.2 for ±20%"),
                ));
            }
            let base = engine::Model::default();
            let v = id.get(&base);
            for k in [1.0 - r, 1.0 + r] {
                crate::search::space::set_model_value(&base, id, v * k as f32)
                    .map_err(|e| FieldError::new(&f, e))?;
            }
        }
        Ok(())
    }

    /// The model scale factors of variant `k` of set `(master, split, generation)`, in path order
    /// (empty without domain randomisation).
    pub fn variant_scales(
        &self,
        master: u64,
        split: Split,
        generation: u64,
        k: u32,
    ) -> Vec<(ModelValueId, f64)> {
        let mut s = Stream::new(
            master,
            split,
            Purpose::ModelVariant,
            generation,
            u64::from(k),
        );
        // Drawn in the order of the paths' names (the map's), whatever their ids; a path that
        // names no model value is refused by `validate` before any scenario is drawn.
        self.randomize_model
            .iter()
            .filter_map(|(p, &r)| ModelValueId::parse(p).map(|id| (id, r)))
            .map(|(id, r)| (id, s.uniform(1.0 - r, 1.0 + r)))
            .collect()
    }

    /// How many scenarios of a set of `n` each family gets: proportional to the weights, by
    /// largest remainder (ties to the earlier family).
    pub fn family_counts(&self, n: usize) -> Vec<usize> {
        let total: f64 = self.families.iter().map(|f| f.weight).sum();
        let exact: Vec<f64> = self
            .families
            .iter()
            .map(|f| n as f64 * f.weight / total)
            .collect();
        let mut counts: Vec<usize> = exact.iter().map(|e| e.floor() as usize).collect();
        let mut left = n - counts.iter().sum::<usize>();
        let mut order: Vec<usize> = (0..counts.len()).collect();
        order.sort_by(|&a, &b| {
            let ra = exact[a] - exact[a].floor();
            let rb = exact[b] - exact[b].floor();
            rb.total_cmp(&ra).then(a.cmp(&b))
        });
        for &k in order.iter().cycle() {
            if left == 0 {
                break;
            }
            counts[k] += 1;
            left -= 1;
        }
        counts
    }

    /// The scenario set of `(master, split, generation)` with `n` scenarios.
    pub fn sample(&self, master: u64, split: Split, generation: u64, n: usize) -> Vec<Scenario> {
        let counts = self.family_counts(n);
        let mut out = Vec::with_capacity(n);
        let mut index = 0u64;
        for (k, (fam, &count)) in self.families.iter().zip(&counts).enumerate() {
            for stratum in 0..count {
                let stream = |p: Purpose| Stream::new(master, split, p, generation, index);
                let u = stream(Purpose::Difficulty).unit();
                let [dlo, dhi] = fam.difficulty;
                let difficulty = dlo + (dhi - dlo) * (stratum as f64 + u) / count as f64;
                let mut layout = stream(Purpose::Layout);
                let position_m = layout.uniform(fam.position_m[0], fam.position_m[1]);
                let bump_gap_m = layout.uniform(fam.bump_gap_m[0], fam.bump_gap_m[1]);
                let pair = (fam.kind == FamilyKind::Pair).then(|| {
                    let mut pick = stream(Purpose::Family);
                    let mut one = || {
                        let k = (pick.unit() * PAIR_FEATURES.len() as f64) as usize;
                        PAIR_FEATURES[k.min(PAIR_FEATURES.len() - 1)]
                    };
                    [one(), one()]
                });
                let phase = stream(Purpose::Phase)
                    .uniform(self.phase[0], self.phase[1])
                    .min(1.0 - 1e-7);
                let start_x_m =
                    stream(Purpose::StartX).uniform(self.start_x_m[0], self.start_x_m[1]);
                // The world's disturbances, from a stream of their own: the draws above are
                // those of every campaign before they existed.
                let mut world = stream(Purpose::Disturbance);
                let friction = self.friction.map(|[lo, hi]| world.uniform(lo, hi));
                let payload = self.payload.map(|[lo, hi]| world.uniform(lo, hi));
                let push = (fam.kind == FamilyKind::Push).then(|| {
                    let sign = if world.unit() < 0.5 { 1.0 } else { -1.0 };
                    let [t0, t1] = engine::disturbance::PUSH_DRAWN_FROM;
                    engine::Push {
                        dv: sign * push_dv_for(difficulty as f32),
                        start: world.uniform(f64::from(t0), f64::from(t1)) as f32,
                        duration: engine::disturbance::PUSH_DURATION,
                    }
                });
                let rough_seed = (fam.kind == FamilyKind::Rough).then(|| world.next_u64());
                let model_scale = if self.randomize_model.is_empty() {
                    Vec::new()
                } else {
                    self.variant_scales(
                        master,
                        split,
                        generation,
                        (index % u64::from(self.model_variants.max(1))) as u32,
                    )
                };
                out.push(Scenario {
                    model_scale,
                    family: k,
                    kind: fam.kind,
                    difficulty,
                    position_m,
                    slope_run_m: fam.slope_run_m,
                    bump_gap_m,
                    bump_count: fam.bump_count,
                    phase,
                    start_x_m,
                    pair,
                    friction,
                    payload,
                    push,
                    rough_seed,
                });
                index += 1;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::family::{default_gap, default_position};
    use super::*;
    use engine::terrains::step_height_for;

    fn fam(kind: FamilyKind, weight: f64) -> Family {
        Family {
            kind,
            weight,
            difficulty: [0.2, 0.6],
            position_m: default_position(),
            slope_run_m: 1.0,
            bump_gap_m: default_gap(),
            bump_count: 4,
        }
    }

    fn dist() -> Distribution {
        Distribution {
            families: vec![
                fam(FamilyKind::SlopeUp, 1.0),
                fam(FamilyKind::Step, 2.0),
                fam(FamilyKind::Bumps, 1.0),
            ],
            phase: [0.0, 1.0],
            start_x_m: [-0.05, 0.05],
            randomize_model: BTreeMap::new(),
            model_variants: 4,
            friction: None,
            payload: None,
        }
    }

    #[test]
    fn the_new_families_and_disturbances_leave_the_old_draws_as_they_were() {
        let old = dist().sample(7, Split::Search, 3, 40);
        let mut d = dist();
        d.friction = Some([0.4, 0.9]);
        d.payload = Some([0.0, 0.4]);
        let new = d.sample(7, Split::Search, 3, 40);
        let c = engine::ModelConsts::from_model(&engine::Model::default());
        for (a, b) in old.iter().zip(&new) {
            assert_eq!(a.profile(), b.profile());
            assert_eq!((a.phase, a.start_x_m), (b.phase, b.start_x_m));
            let mu = b.friction.unwrap();
            let p = b.payload.unwrap();
            assert!((0.4..0.9).contains(&mu) && (0.0..0.4).contains(&p));
            let dist = b.disturbance(&c);
            assert_eq!(dist.friction, mu as f32);
            assert_eq!(dist.payload, p as f32 * c.trunk_mass);
            assert_eq!(a.disturbance(&c), engine::Disturbance::NONE);
        }
        // Drop, rough and push scenarios: their features at their difficulty, pushes of both
        // signs inside [2, 3] s, a seed per rough ground.
        let d = Distribution {
            families: vec![
                fam(FamilyKind::Drop, 1.0),
                fam(FamilyKind::Rough, 1.0),
                fam(FamilyKind::Push, 2.0),
            ],
            ..dist()
        };
        let s = d.sample(9, Split::Search, 0, 40);
        let mut signs = [0, 0];
        let mut seeds = Vec::new();
        for x in &s {
            let p = x.profile();
            p.validate().unwrap();
            let dd = x.difficulty as f32;
            match x.kind {
                FamilyKind::Drop => {
                    assert!((p.end_height() + drop_height_for(dd)).abs() < 1e-6);
                }
                FamilyKind::Rough => {
                    let top = p.vertices.iter().map(|v| v.z).fold(0.0f32, f32::max);
                    assert!(top <= rough_amplitude_for(dd) + 1e-6 && top > 0.0);
                    seeds.push(x.rough_seed.unwrap());
                }
                FamilyKind::Push => {
                    let push = x.push.unwrap();
                    assert!((push.dv.abs() - push_dv_for(dd)).abs() < 1e-6);
                    assert!((2.0..=3.0).contains(&push.start));
                    signs[(push.dv > 0.0) as usize] += 1;
                    assert!(x.disturbance(&c).push_steps > 0);
                }
                _ => unreachable!(),
            }
        }
        assert!(signs[0] > 0 && signs[1] > 0, "pushes both ways: {signs:?}");
        seeds.sort_unstable();
        seeds.dedup();
        assert_eq!(seeds.len(), 10, "a ground per rough scenario");
        // And they go into a campaign file and back.
        let text = toml::to_string(&d).unwrap();
        let back: Distribution = toml::from_str(&text).unwrap();
        assert_eq!(back, d);
    }

    #[test]
    fn family_counts_follow_the_weights() {
        let d = dist();
        assert_eq!(d.family_counts(8), vec![2, 4, 2]);
        assert_eq!(d.family_counts(5), vec![1, 3, 1]);
        assert_eq!(d.family_counts(0), vec![0, 0, 0]);
        assert_eq!(d.family_counts(7).iter().sum::<usize>(), 7);
    }

    #[test]
    fn sets_repeat_per_generation_and_differ_between_generations_and_splits() {
        let d = dist();
        let a = d.sample(5, Split::Search, 3, 8);
        assert_eq!(a, d.sample(5, Split::Search, 3, 8));
        assert_ne!(a, d.sample(5, Split::Search, 4, 8));
        assert_ne!(a, d.sample(5, Split::Heldout, 3, 8));
        for s in &a {
            assert!((0.2..=0.6).contains(&s.difficulty));
            assert!((0.0..1.0).contains(&s.phase));
            s.profile().validate().unwrap();
        }
        // Difficulties are stratified within a family: the step family's four scenarios fall in
        // four distinct quarters of [0.2, 0.6].
        let mut q: Vec<usize> = a
            .iter()
            .filter(|s| s.kind == FamilyKind::Step)
            .map(|s| ((s.difficulty - 0.2) / 0.1) as usize)
            .collect();
        q.sort();
        assert_eq!(q, vec![0, 1, 2, 3]);
    }

    #[test]
    fn changing_the_phase_range_moves_no_terrain() {
        let d = dist();
        let mut e = dist();
        e.phase = [0.0, 0.5];
        let (a, b) = (
            d.sample(1, Split::Search, 0, 8),
            e.sample(1, Split::Search, 0, 8),
        );
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.profile(), y.profile());
            assert!(y.phase < 0.5);
        }
    }

    #[test]
    fn validation_names_the_field() {
        let mut d = dist();
        d.families[1].difficulty = [0.8, 0.2];
        assert_eq!(
            d.validate("scenarios").unwrap_err().field,
            "scenarios.families[1].difficulty"
        );
        let mut d = dist();
        d.families[0].weight = 0.0;
        assert_eq!(
            d.validate("scenarios").unwrap_err().field,
            "scenarios.families[0].weight"
        );
        let mut d = dist();
        d.families[0].difficulty = [0.0, MAX_DIFFICULTY + 0.1];
        let e = d.validate("scenarios").unwrap_err();
        assert_eq!(e.field, "scenarios.families[0].difficulty");
        assert!(e.message.contains("[0, 2]"), "{}", e.message);
    }

    #[test]
    fn difficulties_past_one_extend_each_family_past_the_paper() {
        let mut d = dist();
        d.families = vec![Family {
            kind: FamilyKind::Step,
            weight: 1.0,
            difficulty: [1.6, 1.7],
            position_m: [0.0, 0.0],
            slope_run_m: 1.0,
            bump_gap_m: [0.1, 0.1],
            bump_count: 4,
        }];
        d.validate("scenarios").unwrap();
        for s in d.sample(3, Split::Search, 0, 4) {
            assert!((1.6..=1.7).contains(&s.difficulty));
            let h = step_height_for(s.difficulty as f32);
            assert!((0.077..=0.082).contains(&h), "{h}");
            let top = (0..400)
                .map(|i| s.profile().height_at(i as f32 * 0.01))
                .fold(0.0f32, f32::max);
            assert!((top - h).abs() < 1e-6, "the block is {top} m high, not {h}");
        }
    }
}
