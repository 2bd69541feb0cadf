//! The search space: a subset of the gain table's fields, each with bounds inside the table's
//! own bounds ([`engine::GAIN_BOUNDS`]), and any number of the model as `model.<path>` (for example
//! `model.hip_motor.damping`): co-design of the gains with the model they need. The optimisers
//! work in the unit box `[0, 1]^n`; [`SearchSpace::gains`] maps a point of it to a full gain
//! table and [`SearchSpace::model_values`] to the model values it sets.
//!
//! Names are parsed once, here, into typed ids ([`ParamId`]: an [`engine::GainId`] or an
//! [`engine::ModelValueId`]); everything downstream (candidates, work batches, reports) carries
//! the ids, and writes them as the same names. A leg mass is set with the trunk's moved by the
//! opposite amount, keeping the paper's 5.2 kg (`engine::model_values`); the model must validate
//! at both bounds. `model.sim.*` (integration settings) cannot be searched.

use engine::senses::{NSIGNALS, SignalId};
use engine::{GainId, Gains, Model, ModelValueId};
use serde::{Deserialize, Serialize};

use crate::error::FieldError;

pub use engine::param::{BLEND_PREFIX, BlendWord, MODEL_PREFIX, ParamId, SCHEDULE_PREFIX};

/// Searched model values with what they are set to: a candidate's model, relative to the
/// campaign's base model. Written as `[["model.<path>", value], ...]` (the checkpoint's form).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ModelValues(pub Vec<(ModelValueId, f64)>);

impl ModelValues {
    /// True when no model value is set.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// How many values are set.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// The values, in order.
    pub fn iter(&self) -> impl Iterator<Item = &(ModelValueId, f64)> {
        self.0.iter()
    }

    /// `model.path = value, ...` (for messages).
    pub fn describe(&self) -> String {
        self.0
            .iter()
            .map(|(id, v)| format!("{MODEL_PREFIX}{id} = {v}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

impl Serialize for ModelValues {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let pairs: Vec<(ParamId, f64)> = self
            .0
            .iter()
            .map(|&(id, v)| (ParamId::Model(id), v))
            .collect();
        pairs.serialize(s)
    }
}

impl<'de> Deserialize<'de> for ModelValues {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let pairs = Vec::<(ParamId, f64)>::deserialize(d)?;
        pairs
            .into_iter()
            .map(|(p, v)| match p {
                ParamId::Model(id) => Ok((id, v)),
                ParamId::Gain(_) | ParamId::Schedule(..) | ParamId::Blend(_) => {
                    Err(serde::de::Error::custom(format!(
                        "{p} is a gain table's word, not a model value"
                    )))
                }
            })
            .collect::<Result<Vec<_>, _>>()
            .map(Self)
    }
}

/// `base` with model value `id` set to `v`, validated.
pub fn set_model_value(base: &Model, id: ModelValueId, v: f32) -> Result<Model, String> {
    let m = id.with(base, v);
    m.validate()
        .map_err(|e| format!("{MODEL_PREFIX}{id} at {v}: {e}"))?;
    Ok(m)
}

/// One searched gain or model value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Param {
    /// The gain, or the model value.
    #[serde(rename = "name")]
    pub id: ParamId,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

/// The searched gains, in gain-table order, then the model values by name.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SearchSpace {
    /// Parameters.
    pub params: Vec<Param>,
}

/// How many search spaces this process has built from bounds ([`SearchSpace::new`]): what a
/// test reads to hold that a campaign builds its space once, not once per batch.
pub fn spaces_built() -> usize {
    SPACES_BUILT.load(std::sync::atomic::Ordering::Relaxed)
}

static SPACES_BUILT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

impl SearchSpace {
    /// A space from `(name, [lo, hi])` pairs (any order; kept in table order). `field` prefixes
    /// the field names in errors (e.g. `search.bounds`).
    pub fn new(field: &str, bounds: &[(String, [f64; 2])]) -> Result<Self, FieldError> {
        SPACES_BUILT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        if bounds.is_empty() {
            return Err(FieldError::new(
                field,
                format!(
                    "no gain to search; name at least one, e.g. k_tsr = [2.0, 20.0] (gains: {})",
                    GainId::names()
                ),
            ));
        }
        let mut params = Vec::new();
        for (name, [lo, hi]) in bounds {
            let f = format!("{field}.{name}");
            if let Some(path) = name.strip_prefix(MODEL_PREFIX) {
                let Some(id) = ModelValueId::parse(path) else {
                    return Err(FieldError::new(
                        &f,
                        format!(
                            "the model has no field {path:?}; expected model.<one of {}>",
                            ModelValueId::paths()
                        ),
                    ));
                };
                if id.is_sim() {
                    return Err(FieldError::new(
                        &f,
                        "sim.* are integration settings, not model values; they cannot be searched",
                    ));
                }
                if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                    return Err(FieldError::new(
                        &f,
                        format!("[{lo}, {hi}]: expected finite bounds with low < high"),
                    ));
                }
                let (l32, h32) = (*lo as f32, *hi as f32);
                for v in [l32, h32] {
                    set_model_value(&Model::default(), id, v)
                        .map_err(|e| FieldError::new(&f, e))?;
                }
                params.push(Param {
                    id: ParamId::Model(id),
                    lo: f64::from(l32),
                    hi: f64::from(h32),
                });
                continue;
            }
            if let Some(pair) = name.strip_prefix(SCHEDULE_PREFIX) {
                params.push(schedule_param(&f, pair, *lo, *hi)?);
                continue;
            }
            if let Some(rest) = name.strip_prefix(BLEND_PREFIX) {
                params.push(blend_param(&f, rest, *lo, *hi)?);
                continue;
            }
            let Some(id) = GainId::parse(name) else {
                return Err(FieldError::new(
                    &f,
                    format!(
                        "no gain is named {name:?}; expected one of {}",
                        GainId::names()
                    ),
                ));
            };
            let (tlo, thi) = id.bounds();
            if !lo.is_finite() || !hi.is_finite() {
                return Err(FieldError::new(
                    &f,
                    format!("[{lo}, {hi}]: bounds must be finite numbers (NaN or infinite given)"),
                ));
            }
            if lo >= hi {
                return Err(FieldError::new(
                    &f,
                    format!("[{lo}, {hi}]: inverted or empty bounds; expected low < high"),
                ));
            }
            let (l32, h32) = (*lo as f32, *hi as f32);
            if l32 < tlo || h32 > thi {
                return Err(FieldError::new(
                    &f,
                    format!("[{lo}, {hi}] leaves the gain's own bounds [{tlo}, {thi}]"),
                ));
            }
            if l32 >= h32 {
                return Err(FieldError::new(
                    &f,
                    format!("[{lo}, {hi}]: the bounds are equal at 32-bit precision"),
                ));
            }
            params.push(Param {
                id: ParamId::Gain(id),
                lo: f64::from(l32),
                hi: f64::from(h32),
            });
        }
        // Gains in table order, then the schedule's Δ (by gain, then signal), then the blend's
        // words (by gate, its inputs before its shifts), then model values by name.
        params.sort_by_key(|p| match p.id {
            ParamId::Gain(g) => (0, g as usize, ""),
            ParamId::Schedule(g, s) => (1, g as usize * NSIGNALS + s as usize, ""),
            ParamId::Blend(BlendWord::Gate(k, i)) => (2, k * 1000 + i.index(), ""),
            ParamId::Blend(BlendWord::Shift(k, g)) => (2, k * 1000 + 100 + g as usize, ""),
            ParamId::Model(m) => (3, 0, m.path()),
        });
        if let Some(w) = params.windows(2).find(|w| w[0].id == w[1].id) {
            return Err(FieldError::new(
                &format!("{field}.{}", w[0].id),
                "named twice".to_string(),
            ));
        }
        Ok(Self { params })
    }

    /// Dimension.
    pub fn dim(&self) -> usize {
        self.params.len()
    }

    /// The bounds of parameter `id`, if it is searched.
    pub fn bounds(&self, id: ParamId) -> Option<(f64, f64)> {
        self.params
            .iter()
            .find(|p| p.id == id)
            .map(|p| (p.lo, p.hi))
    }

    /// Names in order (`k_tsr`, `model.hip_motor.damping`).
    pub fn names(&self) -> Vec<String> {
        self.params.iter().map(|p| p.id.name()).collect()
    }

    /// The value of parameter `p` at unit coordinate `u` (clamped to `[0, 1]`, then to the
    /// bounds at 32-bit precision).
    fn value(p: &Param, u: f64) -> f32 {
        let u = if u.is_finite() {
            u.clamp(0.0, 1.0)
        } else {
            0.5
        };
        let v = (p.lo + u * (p.hi - p.lo)) as f32;
        v.clamp(p.lo as f32, p.hi as f32)
    }

    /// The gain table `base` with the searched gains set from unit-box point `u`.
    pub fn gains(&self, base: &Gains, u: &[f64]) -> Gains {
        let mut g = *base;
        for (p, &u) in self.params.iter().zip(u) {
            match p.id {
                ParamId::Gain(id) => g.set(id, Self::value(p, u)),
                ParamId::Schedule(id, s) => g.schedule.set(id, s, Self::value(p, u)),
                ParamId::Blend(w) => w.set(&mut g, Self::value(p, u)),
                ParamId::Model(_) => {}
            }
        }
        g
    }

    /// True when some searched value is a model value.
    pub fn has_model(&self) -> bool {
        self.params.iter().any(|p| p.id.model().is_some())
    }

    /// The searched model values at unit point `u`.
    pub fn model_values(&self, u: &[f64]) -> ModelValues {
        ModelValues(
            self.params
                .iter()
                .zip(u)
                .filter_map(|(p, &u)| p.id.model().map(|id| (id, f64::from(Self::value(p, u)))))
                .collect(),
        )
    }

    /// The values of every searched parameter at unit point `u` (as [`Self::gains`] and
    /// [`Self::model_values`] set them).
    pub fn values(&self, u: &[f64]) -> Vec<f64> {
        self.params
            .iter()
            .zip(u)
            .map(|(p, &u)| f64::from(Self::value(p, u)))
            .collect()
    }

    /// The unit-box point of `gains`' searched values (clamped into the box); a model value at
    /// `model`'s.
    pub fn unit_of(&self, gains: &Gains, model: &Model) -> Vec<f64> {
        self.params
            .iter()
            .map(|p| {
                let v = match p.id {
                    ParamId::Model(id) => id.get(model),
                    ParamId::Gain(id) => gains.get(id),
                    ParamId::Schedule(id, s) => gains.schedule.get(id, s),
                    ParamId::Blend(w) => w.get(gains),
                };
                ((f64::from(v) - p.lo) / (p.hi - p.lo)).clamp(0.0, 1.0)
            })
            .collect()
    }
}

/// A searched Δ of the schedule, `schedule.<gain>.<signal>` (`pair` is `<gain>.<signal>`), with
/// bounds inside the Δ's own limit ([`engine::schedule::delta_limit`]).
fn schedule_param(field: &str, pair: &str, lo: f64, hi: f64) -> Result<Param, FieldError> {
    let bad = |m: String| FieldError::new(field, m);
    let Some((gain, signal)) = pair.split_once('.') else {
        return Err(bad(format!(
            "expected {SCHEDULE_PREFIX}<gain>.<signal>, e.g. schedule.u0.pitch (signals: {})",
            SignalId::names()
        )));
    };
    let Some(g) = GainId::parse(gain) else {
        return Err(bad(format!(
            "no gain is named {gain:?}; expected one of {}",
            GainId::names()
        )));
    };
    let Some(sig) = SignalId::parse(signal) else {
        return Err(bad(format!(
            "no signal is named {signal:?}; expected one of {}",
            SignalId::names()
        )));
    };
    if engine::schedule::UNSCHEDULABLE.contains(&g) {
        return Err(bad(format!(
            "{g} is a switch between two rules, not a gain that can follow a signal"
        )));
    }
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(bad(format!(
            "[{lo}, {hi}]: expected finite bounds with low < high"
        )));
    }
    let limit = engine::schedule::delta_limit(g, sig);
    let (l32, h32) = (lo as f32, hi as f32);
    if l32 < -limit || h32 > limit {
        return Err(bad(format!(
            "[{lo}, {hi}] leaves the Δ's own bounds [-{limit}, {limit}] (the gain's whole range \
             at {sig} = {} {})",
            sig.signal().scale,
            sig.signal().unit
        )));
    }
    if l32 >= h32 {
        return Err(bad(format!(
            "[{lo}, {hi}]: the bounds are equal at 32-bit precision"
        )));
    }
    Ok(Param {
        id: ParamId::Schedule(g, sig),
        lo: f64::from(l32),
        hi: f64::from(h32),
    })
}

/// A searched word of the blend, `blend.<k>.gate.<input>` or `blend.<k>.shift.<gain>` (`rest`
/// follows `blend.`), with bounds inside the word's own limit ([`BlendWord::limit`]).
fn blend_param(field: &str, rest: &str, lo: f64, hi: f64) -> Result<Param, FieldError> {
    let bad = |m: String| FieldError::new(field, m);
    let Some(w) = BlendWord::parse(rest) else {
        return Err(bad(format!(
            "expected {BLEND_PREFIX}<0 to {}>.gate.<bias or a signal> or \
             {BLEND_PREFIX}<k>.shift.<gain>, e.g. blend.0.gate.stumble (signals: {}; gains: {})",
            engine::schedule::NGATES - 1,
            SignalId::names(),
            GainId::names()
        )));
    };
    if let BlendWord::Shift(_, g) = w
        && engine::schedule::UNSCHEDULABLE.contains(&g)
    {
        return Err(bad(format!(
            "{g} is a switch between two rules, not a gain that can be blended"
        )));
    }
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(bad(format!(
            "[{lo}, {hi}]: expected finite bounds with low < high"
        )));
    }
    let limit = w.limit();
    let (l32, h32) = (lo as f32, hi as f32);
    if l32 < -limit || h32 > limit {
        return Err(bad(format!(
            "[{lo}, {hi}] leaves the word's own bounds [-{limit}, {limit}]"
        )));
    }
    if l32 >= h32 {
        return Err(bad(format!(
            "[{lo}, {hi}]: the bounds are equal at 32-bit precision"
        )));
    }
    Ok(Param {
        id: ParamId::Blend(w),
        lo: f64::from(l32),
        hi: f64::from(h32),
    })
}

/// Applies searched model values to `base`, and validates the result (once, after all of them
/// are set).
pub fn apply_model_values(base: &Model, values: &ModelValues) -> Result<Model, String> {
    let m = assign_model_values(base, values);
    m.validate()
        .map_err(|e| format!("{}: {e}", values.describe()))?;
    Ok(m)
}

/// Applies searched model values to `base` without validating the result: a candidate's model,
/// which the runner checks (a combination of values that is unstable counts as failed episodes,
/// not as an error; see `Evaluator::outcomes_of_pairs`).
pub fn assign_model_values(base: &Model, values: &ModelValues) -> Model {
    let mut m = base.clone();
    for &(id, v) in values.iter() {
        id.set(&mut m, v as f32);
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn model_values_are_searched_beside_gains() {
        let s = SearchSpace::new(
            "search.bounds",
            &[
                b("model.hip_motor.damping", 0.1, 0.5),
                b("k_tsr", 2.0, 20.0),
                b("model.leg.thigh_mass", 0.2, 0.4),
            ],
        )
        .unwrap();
        assert_eq!(
            s.names(),
            ["k_tsr", "model.hip_motor.damping", "model.leg.thigh_mass"]
        );
        assert!(s.has_model());
        let u = [0.5, 0.25, 1.0];
        assert_eq!(s.gains(&Gains::default(), &u).k_tsr, 11.0);
        let mv = s.model_values(&u);
        assert_eq!(mv.0[0].0, ModelValueId::of("hip_motor.damping"));
        assert_eq!(mv.0[0].1, f64::from(0.2f32));
        // Written as the campaign's names, and read back to the same ids; a gain is refused.
        let json = serde_json::to_string(&mv).unwrap();
        assert!(
            json.starts_with(r#"[["model.hip_motor.damping",0.2"#),
            "{json}"
        );
        assert_eq!(serde_json::from_str::<ModelValues>(&json).unwrap(), mv);
        let e = serde_json::from_str::<ModelValues>(r#"[["k_tsr", 1.0]]"#).unwrap_err();
        assert!(e.to_string().contains("not a model value"), "{e}");
        let e = serde_json::from_str::<ModelValues>(r#"[["model.hip_motor.dampng", 1.0]]"#)
            .unwrap_err();
        assert!(e.to_string().contains("neither a gain"), "{e}");
        let base = Model::default();
        let m = apply_model_values(&base, &mv).unwrap();
        assert!((m.hip_motor.damping - 0.2).abs() < 1e-7);
        assert!((m.leg.thigh_mass - 0.4).abs() < 1e-7);
        // A leg mass keeps the robot's total mass (the trunk gives the difference).
        assert!((m.total_mass() - base.total_mass()).abs() < 1e-4);
        let back = s.unit_of(&s.gains(&Gains::default(), &u), &m);
        for (a, b) in back.iter().zip(u) {
            assert!((a - b).abs() < 1e-6, "{back:?}");
        }
        // Bad model names and bounds name the field.
        let e = SearchSpace::new("search.bounds", &[b("model.hip_motor.dampng", 0.1, 0.5)])
            .unwrap_err();
        assert_eq!(e.field, "search.bounds.model.hip_motor.dampng");
        assert!(e.message.contains("no field"), "{e}");
        let e = SearchSpace::new("search.bounds", &[b("model.sim.dt", 0.0001, 0.001)]).unwrap_err();
        assert!(e.message.contains("integration"), "{e}");
        let e = SearchSpace::new("search.bounds", &[b("model.trunk.mass", -1.0, 3.0)]).unwrap_err();
        assert!(e.message.contains("trunk.mass"), "{e}");
    }

    fn b(name: &str, lo: f64, hi: f64) -> (String, [f64; 2]) {
        (name.to_string(), [lo, hi])
    }

    #[test]
    fn spaces_keep_table_order_and_map_the_unit_box() {
        let s = SearchSpace::new(
            "search.bounds",
            &[b("k_fr", 0.0, 100.0), b("k_tsr", 2.0, 20.0)],
        )
        .unwrap();
        assert_eq!(s.names(), ["k_tsr", "k_fr"]);
        let g = s.gains(&Gains::default(), &[0.5, 1.0]);
        assert_eq!(g.k_tsr, 11.0);
        assert_eq!(g.k_fr, 100.0);
        assert_eq!(g.u0, Gains::default().u0);
        let u = s.unit_of(&g, &Model::default());
        assert!((u[0] - 0.5).abs() < 1e-7 && (u[1] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_schedules_deltas_are_searched_beside_the_gains_and_named_by_gain_and_signal() {
        let s = SearchSpace::new(
            "search.bounds",
            &[
                b("schedule.u0.pitch", -20.0, 20.0),
                b("k_tsr", 2.0, 20.0),
                b("schedule.knee_swing_offset.stumble", -0.5, 0.5),
            ],
        )
        .unwrap();
        assert_eq!(
            s.names(),
            [
                "k_tsr",
                "schedule.u0.pitch",
                "schedule.knee_swing_offset.stumble"
            ]
        );
        let g = s.gains(&Gains::default(), &[0.5, 0.75, 0.5]);
        assert_eq!(g.schedule.get(GainId::u0, SignalId::Pitch), 10.0);
        assert_eq!(
            g.schedule.get(GainId::knee_swing_offset, SignalId::Stumble),
            0.0
        );
        let u = s.unit_of(&g, &Model::default());
        assert!((u[1] - 0.75).abs() < 1e-7, "{u:?}");
        for (name, want) in [
            ("schedule.u0.pich", "no signal"),
            ("schedule.u1.pitch", "no gain"),
            ("schedule.u0", "expected schedule."),
            ("schedule.knee_touchdown.pitch", "switch"),
        ] {
            let e = SearchSpace::new("search.bounds", &[b(name, -1.0, 1.0)]).unwrap_err();
            assert_eq!(e.field, format!("search.bounds.{name}"));
            assert!(e.message.contains(want), "{name}: {e}");
        }
        let e =
            SearchSpace::new("search.bounds", &[b("schedule.u0.pitch", -1e4, 1.0)]).unwrap_err();
        assert!(e.message.contains("own bounds"), "{e}");
    }

    #[test]
    fn bad_bounds_name_the_field() {
        let e = SearchSpace::new("search.bounds", &[b("k_nope", 0.0, 1.0)]).unwrap_err();
        assert_eq!(e.field, "search.bounds.k_nope");
        let e = SearchSpace::new("search.bounds", &[b("k_tr", 5.0, 1.0)]).unwrap_err();
        assert!(e.message.contains("inverted"), "{e}");
        let e = SearchSpace::new("search.bounds", &[b("k_tr", f64::NAN, 1.0)]).unwrap_err();
        assert!(e.message.contains("NaN"), "{e}");
        let e = SearchSpace::new("search.bounds", &[b("k_tr", -1.0, 1.0)]).unwrap_err();
        assert!(e.message.contains("own bounds"), "{e}");
        assert!(SearchSpace::new("search.bounds", &[]).is_err());
    }
}
