//! The gain table: every parameter of the controller, named as in the paper, each with bounds.
//!
//! Defaults are the paper's Table 1 for the CPG and reflexes, eq. (4) for the knee, and §4.4 for
//! the stumble threshold (1.5 kgf) and the flexor response's duration (0.12 s). The table is what
//! users load with `--gains FILE` (TOML or JSON), what the optimiser searches and what `export`
//! writes. It is also the per-instance `#[repr(C)]` block the GPU kernels read.

use crate::model::{ModelError, one_line, printable};
use crate::state::NSIGNALS;
use serde::{Deserialize, Serialize};

// The table's schedule Δ and its blend, each in its own file.
mod blend;
mod linear;
pub use blend::*;
pub use linear::*;

macro_rules! gain_table {
    ($( $(#[doc = $doc:literal])* $name:ident : $default:expr, [$lo:expr, $hi:expr]; )*) => {
        /// The controller's parameters for one instance (see the module doc).
        #[repr(C)]
        #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, bytemuck::Pod, bytemuck::Zeroable)]
        #[serde(deny_unknown_fields, default)]
        pub struct Gains {
            $( $(#[doc = $doc])* pub $name: f32, )*
            /// Padding to a multiple of 16 bytes (not a gain).
            #[serde(skip)]
            pub _pad: [f32; 4],
            /// The gain schedule: Δ per gain per sensed signal ([`crate::schedule`]); zero, the
            /// fixed table. A file's `[schedule]` table.
            #[serde(with = "crate::gains::table", skip_serializing_if = "crate::gains::is_zero")]
            pub schedule: crate::gains::Schedule,
            /// The blend: up to [`crate::gains::NGATES`] tables, each weighed in by a gate on the
            /// sensed signals ([`crate::schedule`]); zero, none. A file's `[[blend]]` tables.
            #[serde(
                with = "crate::gains::blend_table",
                skip_serializing_if = "crate::gains::blend_is_zero"
            )]
            pub blend: crate::gains::Blend,
        }

        impl Default for Gains {
            fn default() -> Self {
                Self {
                    $( $name: $default, )*
                    _pad: [0.0; 4],
                    schedule: crate::gains::ZERO,
                    blend: crate::gains::NO_BLEND,
                }
            }
        }

        /// The gain table of one instance (`R = f32`) or of each lane of a chunk: the same fields,
        /// in the same `#[repr(C)]` order, as [`Gains`] (one field list, this macro's), so that a
        /// chunk's table is a word-by-word transposition of its instances' tables.
        #[repr(C)]
        #[derive(Clone, Copy, Debug, Default, PartialEq)]
        pub struct GainLanes<R: crate::real::Real> {
            $( $(#[doc = $doc])* pub $name: R, )*
            /// Padding (not a gain).
            pub _pad: [R; 4],
            /// The schedule's Δ ([`Gains::schedule`]).
            pub schedule: crate::gains::ScheduleOf<R>,
            /// The blend's gates and shifts ([`Gains::blend`]).
            pub blend: crate::gains::BlendOf<R>,
        }

        impl From<&Gains> for GainLanes<f32> {
            fn from(g: &Gains) -> Self {
                Self { $( $name: g.$name, )* _pad: g._pad, schedule: g.schedule, blend: g.blend }
            }
        }

        impl<R: crate::real::Real> GainLanes<R> {
            /// Writes into `out`'s gains (not its schedule or blend) every gain scheduled by
            /// `sensed` ([`crate::gains::scheduled`], within the gain's bounds) in the lanes of
            /// `on`, and the table's own in the others; in the lanes of `blended` the blend's
            /// shifts, weighed by its gates, are added before the bounds. `terms` names the
            /// words that are non-zero in some lane ([`crate::schedule::schedule_terms`]): the
            /// others add ±0 and are skipped.
            #[inline(always)]
            pub fn scheduled_into(
                &self,
                sensed: &[R; NSIGNALS],
                terms: &crate::gains::ScheduleTerms,
                on: R::Mask,
                blended: R::Mask,
                out: &mut Self,
            ) {
                if crate::real::LaneMask::any(blended) {
                    let w = crate::gains::gate_weights(&self.blend, sensed);
                    $( out.$name = R::select(
                        on,
                        crate::gains::blended(
                            self.$name,
                            &self.schedule.0[GainId::$name as usize],
                            sensed,
                            terms[GainId::$name as usize],
                            &w,
                            &self.blend,
                            GainId::$name as usize,
                            blended,
                            $lo,
                            $hi,
                        ),
                        self.$name,
                    ); )*
                    return;
                }
                $( out.$name = R::select(
                    on,
                    crate::gains::scheduled(
                        self.$name,
                        &self.schedule.0[GainId::$name as usize],
                        sensed,
                        terms[GainId::$name as usize],
                        $lo,
                        $hi,
                    ),
                    self.$name,
                ); )*
            }
        }

        /// How many gains the table has.
        pub const NGAINS: usize = GAIN_BOUNDS.len();

        /// Every gain's name with its bounds `[low, high]`, in table order.
        pub const GAIN_BOUNDS: &[(&str, f32, f32)] = &[ $( (stringify!($name), $lo, $hi), )* ];

        /// A gain of the table, by a typed id: one variant per field of [`Gains`], in table
        /// order (the field list is this macro's, so the two cannot differ). Written as the
        /// gain's name (`k_tsr`) wherever it is serialised.
        #[allow(non_camel_case_types)]
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum GainId {
            $( $(#[doc = $doc])* $name, )*
        }

        impl GainId {
            /// Every gain, in table order.
            pub const ALL: &[GainId] = &[ $( GainId::$name, )* ];

            /// The gain's name in the table (its field name).
            pub const fn name(self) -> &'static str {
                match self { $( GainId::$name => stringify!($name), )* }
            }

            /// The gain of this name, if there is one.
            pub fn parse(name: &str) -> Option<Self> {
                match name { $( stringify!($name) => Some(GainId::$name), )* _ => None }
            }
        }

        impl Gains {
            /// Gain `id`.
            pub fn get(&self, id: GainId) -> f32 {
                match id { $( GainId::$name => self.$name, )* }
            }
            /// Sets gain `id` to `value`.
            pub fn set(&mut self, id: GainId, value: f32) {
                match id { $( GainId::$name => self.$name = value, )* }
            }
            /// `(gain, value)` for every gain, in table order.
            pub fn values(&self) -> Vec<(GainId, f32)> {
                vec![ $( (GainId::$name, self.$name), )* ]
            }
        }
    };
}

gain_table! {
    /// u0: the neurons' constant external input (Table 1: 8.5).
    u0: 8.5, [0.1, 50.0];
    /// τ, s: time constant of the inner state u (Table 1: 0.05).
    tau: 0.05, [0.005, 1.0];
    /// τ', s: time constant of the self-inhibition v (Table 1: 0.6).
    tau_prime: 0.6, [0.01, 10.0];
    /// β: strength of the self-inhibition (Table 1: 1.5).
    beta: 1.5, [0.0, 10.0];
    /// w_fe: mutual inhibition between a CPG's extensor and flexor neurons (Table 1: −2.0).
    w_fe: -2.0, [-10.0, 0.0];
    /// w_ij: the inter-leg connection weight (Table 1: ±1.0; the trot network's links are
    /// inhibitory, so −1.0).
    w_ij: -1.0, [-5.0, 5.0];
    /// p_f, N·m: flexor output gain, eq. (2) (Table 1: 0.075).
    p_f: 0.075, [0.0, 2.0];
    /// p_e, N·m: extensor output gain, eq. (2) (Table 1: 0.12).
    p_e: 0.12, [0.0, 2.0];
    /// k_tsr, 1/rad: tonic stretch reflex, eqs. (3) and (5) (Table 1: 8.0).
    k_tsr: 8.0, [0.0, 50.0];
    /// k_tr, s/rad: tendon response, eq. (6) (Table 1: 5.8).
    k_tr: 5.8, [0.0, 50.0];
    /// k_er, 1/rad: extensor response, eq. (8) (Table 1: 5.0).
    k_er: 5.0, [0.0, 50.0];
    /// k_fr: flexor response, eq. (9) (Table 1: 50.0).
    k_fr: 50.0, [0.0, 500.0];
    /// N: the force-sensor |f_x| beyond which a leg has stumbled (§4.4: 1.5 kgf).
    stumble_threshold: 14.7, [1.0, 100.0];
    /// s: how long the flexor response lasts after a stumble, eq. (9) (§4.4: 0.12 s).
    flexor_duration: 0.12, [0.01, 1.0];
    /// Which test tells a stumble (§4.4): 0 — the force sensor's f_x beyond the threshold and
    /// beyond |f_z| (this model's default: an obstacle's face pushes horizontally, a landing's
    /// braking does not); 1 — f_x beyond the threshold alone, as the paper writes it (in this
    /// model's hard landings it then fires the extensor response at most touchdowns on flat
    /// ground). Not a paper value: a switch between two readings of §4.4, so that `experiment
    /// ablation` can compare them (`docs/src/paper.md`, "More starts, and higher steps").
    stumble_literal: 0.0, [0.0, 1.0];
    /// rad: knee target in the supporting phase (§2.3: 4°).
    knee_stance: 0.069_813_17, [-0.05, 1.0];
    /// rad/(N·m): knee target slope on N_Tr in the swinging phase, eq. (4) (1.7).
    knee_swing_gain: 1.7, [0.0, 10.0];
    /// rad: knee target offset in the swinging phase, eq. (4) (0.26).
    knee_swing_offset: 0.26, [-1.0, 2.0];
    /// Which rule sets the knee's phase in eq. (4): 0 — the knee swings while N_Tr > 0 (the
    /// oscillator's flexor dominates); 1 — the swing starts at the flexor's onset and ends at the
    /// foot's touchdown, so a leg that lands while its flexor is still active supports on the
    /// stance knee angle (the paper's supporting phase, "f_z < 0" in Fig. 10). Not a paper value:
    /// a switch between two readings of §2.3, so that `experiment ablation` can compare them.
    knee_touchdown: 0.0, [0.0, 1.0];
    /// N·m/rad: knee PD stiffness. The paper does not give it. Assumption: 1.838, a compliant knee,
    /// from the refit (`docs/src/paper.md`, "Walking").
    knee_kp: 1.838, [0.0, 100.0];
    /// N·m·s/rad: knee PD damping. The paper does not give it. Assumption: 0.1036, from the refit.
    knee_kd: 0.1036, [0.0, 10.0];
    /// Joint-side torque per unit of N_Tr at the hip. The paper does not say how its driver turns
    /// eq. (2)'s N_Tr into motor torque (1.0 would take it literally as joint torque). Assumption:
    /// 4.971, from the refit (`docs/src/paper.md`, "Walking"): with the hip motor's 2 N·m limit the
    /// hip then saturates like a DC motor on a voltage amplifier.
    torque_gain: 4.971, [0.1, 10.0];
    /// N·m/rad: hip and knee stiffness of the `stand` posture controller (not a paper value).
    stand_hip_kp: 8.0, [0.0, 100.0];
    /// N·m·s/rad: hip and knee damping of the `stand` posture controller.
    stand_hip_kd: 0.2, [0.0, 10.0];
}

// SAFETY: `repr(C)`, every field an `f32` at width 1 and a `Lanes<N>` (`[f32; N]`) at width N.
unsafe impl bytemuck::Zeroable for GainLanes<f32> {}
unsafe impl bytemuck::Pod for GainLanes<f32> {}
unsafe impl<const N: usize> bytemuck::Zeroable for GainLanes<crate::real::Lanes<N>> {}
unsafe impl<const N: usize> bytemuck::Pod for GainLanes<crate::real::Lanes<N>> {}

impl GainId {
    /// The gain's bounds `[low, high]` (its row of [`GAIN_BOUNDS`]).
    pub fn bounds(self) -> (f32, f32) {
        let (_, lo, hi) = GAIN_BOUNDS[self as usize];
        (lo, hi)
    }

    /// Every gain's name, comma-separated (for error messages).
    pub fn names() -> String {
        Self::ALL
            .iter()
            .map(|g| g.name())
            .collect::<Vec<_>>()
            .join(", ")
    }
}

impl std::fmt::Display for GainId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Serialize for GainId {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for GainId {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = std::borrow::Cow::<'de, str>::deserialize(d)?;
        Self::parse(&name).ok_or_else(|| {
            serde::de::Error::custom(format!(
                "no gain is named {name:?}; expected one of {}",
                Self::names()
            ))
        })
    }
}

impl Gains {
    /// The table as the step reads it at width 1.
    pub fn lanes(&self) -> GainLanes<f32> {
        GainLanes::from(self)
    }

    /// Checks every gain is finite and inside its bounds, and the time constants positive, the
    /// schedule's Δ ([`crate::gains::validate`]) and the blend ([`crate::gains::validate_blend`]).
    pub fn validate(&self) -> Result<(), ModelError> {
        for &id in GainId::ALL {
            let (name, (lo, hi)) = (id.name(), id.bounds());
            let v = self.get(id);
            if !v.is_finite() {
                return Err(ModelError {
                    field: name.into(),
                    message: format!("{v} must be a finite number in [{lo}, {hi}]"),
                });
            }
            if v < lo || v > hi {
                return Err(ModelError {
                    field: name.into(),
                    message: format!("{v} is outside its bounds [{lo}, {hi}]"),
                });
            }
        }
        crate::gains::validate(&self.schedule)?;
        crate::gains::validate_blend(&self.blend)
    }

    /// The gains its schedule or its blend moves, once each, in table order (what the trace,
    /// the MCAP file and the plots show over time).
    pub fn moved_gains(&self) -> Vec<GainId> {
        let by_schedule = self.schedule.moved_gains();
        GainId::ALL
            .iter()
            .copied()
            .filter(|&g| {
                by_schedule.contains(&g) || (0..NGATES).any(|k| self.blend.shift(k, g) != 0.0)
            })
            .collect()
    }

    /// Parses a gain table from TOML (`.toml`) or JSON text and validates it. Missing fields keep
    /// their Table 1 defaults.
    pub fn parse(text: &str, json: bool) -> Result<Self, ModelError> {
        let g: Gains = if json {
            let mut de = serde_json::Deserializer::from_str(text);
            serde_path_to_error::deserialize(&mut de).map_err(|e| ModelError {
                field: printable(&e.path().to_string()),
                message: one_line(&e.inner().to_string()),
            })?
        } else {
            let de = toml::Deserializer::parse(text).map_err(|e| ModelError {
                field: "toml".into(),
                message: one_line(e.message()),
            })?;
            serde_path_to_error::deserialize(de).map_err(|e| ModelError {
                field: printable(&e.path().to_string()),
                message: one_line(e.inner().message()),
            })?
        };
        g.validate()?;
        Ok(g)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_gain_id_reads_and_sets_its_own_field_in_table_order() {
        // The serialised table's keys are the fields in declaration order (serde's), and the
        // ids, their names and GAIN_BOUNDS follow the same order.
        let g = Gains::default();
        let json = serde_json::to_value(g).unwrap();
        let keys: Vec<&String> = json.as_object().unwrap().keys().collect();
        let names: Vec<&str> = GainId::ALL.iter().map(|id| id.name()).collect();
        let mut sorted = names.clone();
        sorted.sort_unstable();
        assert_eq!(keys, sorted, "serde_json's map is sorted by key");
        for (k, id) in GainId::ALL.iter().enumerate() {
            assert_eq!(GAIN_BOUNDS[k].0, id.name());
            assert_eq!(GainId::parse(id.name()), Some(*id));
            assert_eq!(g.get(*id) as f64, json[id.name()].as_f64().unwrap(), "{id}");
            let mut h = g;
            h.set(*id, 123.0);
            let moved: Vec<GainId> = GainId::ALL
                .iter()
                .copied()
                .filter(|&o| h.get(o) != g.get(o))
                .collect();
            assert_eq!(moved, [*id]);
            assert_eq!(serde_json::to_value(h).unwrap()[id.name()], 123.0);
        }
        assert_eq!(GainId::parse("k_nope"), None);
        let e = serde_json::from_str::<GainId>(r#""k_nope""#).unwrap_err();
        assert!(e.to_string().contains("no gain is named"), "{e}");
    }
}
