//! The search space: a subset of the gain table's fields, each with bounds inside the table's
//! own [`GAIN_BOUNDS`], and any numeric field of the model as `model.<path>` (for example
//! `model.hip_motor.damping`): co-design of the gains with the model they need. The optimisers
//! work in the unit box `[0, 1]^n`; [`SearchSpace::gains`] maps a point of it to a full gain
//! table and [`SearchSpace::model`] to a full model.
//!
//! A model value is set through `engine::unstated` when it is one of the unstated values (a leg
//! mass then moves the trunk's by the opposite amount, keeping the paper's 5.2 kg), otherwise by
//! its path in the model's TOML form; the model must validate at both bounds. `model.sim.*`
//! (integration settings) cannot be searched.

use engine::{GAIN_BOUNDS, Gains, Model};
use serde::{Deserialize, Serialize};

use crate::error::FieldError;

/// The prefix of a searched model value.
pub const MODEL_PREFIX: &str = "model.";

/// Sets model value `path` (a dotted field path of the model's TOML, without `model.`) to `v`,
/// and validates the result.
pub fn set_model_value(base: &Model, path: &str, v: f32) -> Result<Model, String> {
    let m = assign_model_value(base, path, v)?;
    m.validate().map_err(|e| format!("at {v}: {e}"))?;
    Ok(m)
}

/// Sets model value `path` to `v` without validating the result: for setting several values at
/// once, where a state between two of them may not validate although the final one does. `Err`
/// only for a path that names no number of the model.
pub fn assign_model_value(base: &Model, path: &str, v: f32) -> Result<Model, String> {
    let mut m = base.clone();
    if let Some(u) = engine::unstated::unstated(path) {
        let mut g = Gains::default();
        (u.set)(&mut m, &mut g, v);
    } else {
        let mut val = toml::Value::try_from(&m).map_err(|e| e.to_string())?;
        let mut at = &mut val;
        for seg in path.split('.') {
            at = at
                .get_mut(seg)
                .ok_or_else(|| format!("the model has no field {path:?}"))?;
        }
        if !at.is_float() {
            return Err(format!("model field {path:?} is not a number"));
        }
        *at = toml::Value::Float(f64::from(v));
        m = val.try_into().map_err(|e: toml::de::Error| e.to_string())?;
    }
    Ok(m)
}

/// One searched gain or model value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Param {
    /// The gain's name in the table, or `model.<path>` for a model value.
    pub name: String,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

/// The searched gains, in gain-table order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SearchSpace {
    /// Parameters.
    pub params: Vec<Param>,
}

/// The table's bounds of gain `name`, if it exists.
pub fn table_bounds(name: &str) -> Option<(f32, f32)> {
    GAIN_BOUNDS
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|&(_, lo, hi)| (lo, hi))
}

/// Every gain name, comma-separated (for error messages).
pub fn gain_names() -> String {
    GAIN_BOUNDS
        .iter()
        .map(|(n, _, _)| *n)
        .collect::<Vec<_>>()
        .join(", ")
}

impl SearchSpace {
    /// A space from `(name, [lo, hi])` pairs (any order; kept in table order). `field` prefixes
    /// the field names in errors (e.g. `search.bounds`).
    pub fn new(field: &str, bounds: &[(String, [f64; 2])]) -> Result<Self, FieldError> {
        if bounds.is_empty() {
            return Err(FieldError::new(
                field,
                format!(
                    "no gain to search; name at least one, e.g. k_tsr = [2.0, 20.0] (gains: {})",
                    gain_names()
                ),
            ));
        }
        let mut params = Vec::new();
        for (name, [lo, hi]) in bounds {
            let f = format!("{field}.{name}");
            if let Some(path) = name.strip_prefix(MODEL_PREFIX) {
                if path.starts_with("sim.") || path == "sim" {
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
                    set_model_value(&Model::default(), path, v)
                        .map_err(|e| FieldError::new(&f, e))?;
                }
                params.push(Param {
                    name: name.clone(),
                    lo: f64::from(l32),
                    hi: f64::from(h32),
                });
                continue;
            }
            let Some((tlo, thi)) = table_bounds(name) else {
                return Err(FieldError::new(
                    &f,
                    format!(
                        "no gain is named {name:?}; expected one of {}",
                        gain_names()
                    ),
                ));
            };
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
                name: name.clone(),
                lo: f64::from(l32),
                hi: f64::from(h32),
            });
        }
        // Gains in table order, then model values by name.
        let order = |n: &str| {
            GAIN_BOUNDS
                .iter()
                .position(|(g, _, _)| *g == n)
                .map_or((1, n.to_string()), |k| (0, format!("{k:04}")))
        };
        params.sort_by_key(|p| order(&p.name));
        if let Some(w) = params.windows(2).find(|w| w[0].name == w[1].name) {
            return Err(FieldError::new(
                &format!("{field}.{}", w[0].name),
                "named twice".to_string(),
            ));
        }
        Ok(Self { params })
    }

    /// Dimension.
    pub fn dim(&self) -> usize {
        self.params.len()
    }

    /// Names in order.
    pub fn names(&self) -> Vec<&str> {
        self.params.iter().map(|p| p.name.as_str()).collect()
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
            if !p.name.starts_with(MODEL_PREFIX) {
                g.set(&p.name, Self::value(p, u));
            }
        }
        g
    }

    /// True when some searched value is a model value.
    pub fn has_model(&self) -> bool {
        self.params.iter().any(|p| p.name.starts_with(MODEL_PREFIX))
    }

    /// The searched model values at unit point `u`: `(model.path, value)`.
    pub fn model_values(&self, u: &[f64]) -> Vec<(String, f64)> {
        self.params
            .iter()
            .zip(u)
            .filter(|(p, _)| p.name.starts_with(MODEL_PREFIX))
            .map(|(p, &u)| (p.name.clone(), f64::from(Self::value(p, u))))
            .collect()
    }

    /// The values of every searched parameter at unit point `u` (as [`Self::gains`] and
    /// [`Self::model`] set them).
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
                let v = match p.name.strip_prefix(MODEL_PREFIX) {
                    Some(path) => model_value(model, path).unwrap_or(p.lo as f32),
                    None => gains.get(&p.name).unwrap_or(0.0),
                };
                ((f64::from(v) - p.lo) / (p.hi - p.lo)).clamp(0.0, 1.0)
            })
            .collect()
    }
}

/// Applies searched model values (`model.path`, value) to `base`, and validates the result
/// (once, after all of them are set).
pub fn apply_model_values(base: &Model, values: &[(String, f64)]) -> Result<Model, String> {
    let m = assign_model_values(base, values)?;
    m.validate().map_err(|e| {
        let names: Vec<String> = values.iter().map(|(n, v)| format!("{n} = {v}")).collect();
        format!("{}: {e}", names.join(", "))
    })?;
    Ok(m)
}

/// Applies searched model values to `base` without validating the result: a candidate's model,
/// which the runner checks (a combination of values that is unstable counts as failed episodes,
/// not as an error; see `Runner::outcomes_of_pairs`). `Err` only for a path that names no number.
pub fn assign_model_values(base: &Model, values: &[(String, f64)]) -> Result<Model, String> {
    let mut m = base.clone();
    for (name, v) in values {
        let path = name.strip_prefix(MODEL_PREFIX).unwrap_or(name);
        m = assign_model_value(&m, path, *v as f32).map_err(|e| format!("{name}: {e}"))?;
    }
    Ok(m)
}

/// Model value `path` of `m`, if it is a number.
pub fn model_value(m: &Model, path: &str) -> Option<f32> {
    if let Some(u) = engine::unstated::unstated(path) {
        return Some((u.get)(m, &Gains::default()));
    }
    let val = toml::Value::try_from(m).ok()?;
    let mut at = &val;
    for seg in path.split('.') {
        at = at.get(seg)?;
    }
    at.as_float().map(|f| f as f32)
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
        assert_eq!(mv[0].0, "model.hip_motor.damping");
        assert_eq!(mv[0].1, f64::from(0.2f32));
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
