//! The search space: a subset of the gain table's fields, each with bounds inside the table's
//! own [`GAIN_BOUNDS`]. The optimisers work in the unit box `[0, 1]^n`; [`SearchSpace::gains`]
//! maps a point of it to a full gain table.

use engine::{GAIN_BOUNDS, Gains};
use serde::{Deserialize, Serialize};

use crate::error::FieldError;

/// One searched gain.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Param {
    /// The gain's name in the table.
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
        let order = |n: &str| GAIN_BOUNDS.iter().position(|(g, _, _)| *g == n);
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

    /// The gain table `base` with the searched gains set from unit-box point `u` (clamped to
    /// `[0, 1]`, then to the bounds at 32-bit precision).
    pub fn gains(&self, base: &Gains, u: &[f64]) -> Gains {
        let mut g = *base;
        for (p, &u) in self.params.iter().zip(u) {
            let u = if u.is_finite() {
                u.clamp(0.0, 1.0)
            } else {
                0.5
            };
            let v = (p.lo + u * (p.hi - p.lo)) as f32;
            let v = v.clamp(p.lo as f32, p.hi as f32);
            g.set(&p.name, v);
        }
        g
    }

    /// The values of the searched gains at unit point `u` (as [`Self::gains`] sets them).
    pub fn values(&self, u: &[f64]) -> Vec<f64> {
        let g = self.gains(&Gains::default(), u);
        self.params
            .iter()
            .map(|p| f64::from(g.get(&p.name).unwrap_or(f32::NAN)))
            .collect()
    }

    /// The unit-box point of `gains`' searched values (clamped into the box).
    pub fn unit_of(&self, gains: &Gains) -> Vec<f64> {
        self.params
            .iter()
            .map(|p| {
                let v = f64::from(gains.get(&p.name).unwrap_or(0.0));
                ((v - p.lo) / (p.hi - p.lo)).clamp(0.0, 1.0)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let u = s.unit_of(&g);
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
