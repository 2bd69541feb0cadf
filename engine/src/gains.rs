//! The gain table: every parameter of the controller, named as in the paper, each with bounds.
//!
//! Defaults are the paper's Table 1 for the CPG and reflexes, eq. (4) for the knee, and §4.4 for
//! the stumble threshold (1.5 kgf) and the flexor response's duration (0.12 s). The table is what
//! users load with `--gains FILE` (TOML or JSON), what the optimiser searches and what `export`
//! writes. It is also the per-instance `#[repr(C)]` block the GPU kernels read.

use crate::model::{ModelError, one_line, printable};
use crate::real::Real;
use crate::senses::SignalId;
use crate::state::NSIGNALS;
use serde::{Deserialize, Serialize};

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

// ---------------------------------------------------------------------------------------------
// The gain schedule's Δ, part of the table (the stage that applies them: [`crate::schedule`]).

/// A table's schedule: Δ per gain (in table order) per signal (in [`SignalId`] order). (A
/// struct, not an alias of the array: rustc 1.95 ICEs on `..base` updates of a struct with a
/// field typed by such an alias.)
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScheduleOf<R>(pub [[R; NSIGNALS]; NGAINS]);

/// One instance's schedule.
pub type Schedule = ScheduleOf<f32>;

impl<R: Real> Default for ScheduleOf<R> {
    fn default() -> Self {
        Self([[R::splat(0.0); NSIGNALS]; NGAINS])
    }
}

// SAFETY: `repr(C)` over an array of `f32` or `Lanes<N>` (`[f32; N]`): no padding, any bits.
unsafe impl bytemuck::Zeroable for ScheduleOf<f32> {}
unsafe impl bytemuck::Pod for ScheduleOf<f32> {}
unsafe impl<const N: usize> bytemuck::Zeroable for ScheduleOf<crate::real::Lanes<N>> {}
unsafe impl<const N: usize> bytemuck::Pod for ScheduleOf<crate::real::Lanes<N>> {}

impl Schedule {
    /// Δ of `gain` on `signal`.
    pub fn get(&self, gain: GainId, signal: SignalId) -> f32 {
        self.0[gain as usize][signal as usize]
    }
    /// Sets Δ of `gain` on `signal`.
    pub fn set(&mut self, gain: GainId, signal: SignalId, d: f32) {
        self.0[gain as usize][signal as usize] = d;
    }
    /// The Δ that are not zero (−0 is zero; NaN is not), as (gain, signal, Δ) in table and
    /// signal order: the one scan that every "has it a schedule?" reads.
    pub fn deltas(&self) -> impl Iterator<Item = (GainId, SignalId, f32)> + '_ {
        GainId::ALL
            .iter()
            .flat_map(move |&g| SignalId::ALL.map(|s| (g, s, self.get(g, s))))
            .filter(|&(_, _, d)| d != 0.0)
    }
    /// The gains some Δ moves, once each, in table order.
    pub fn moved_gains(&self) -> Vec<GainId> {
        let mut out: Vec<GainId> = Vec::new();
        for (g, _, _) in self.deltas() {
            if out.last() != Some(&g) {
                out.push(g);
            }
        }
        out
    }
}

/// The gains that cannot be scheduled: switches between two readings of the paper.
pub const UNSCHEDULABLE: [GainId; 2] = [GainId::stumble_literal, GainId::knee_touchdown];

/// The empty schedule: the fixed table.
pub const ZERO: Schedule = ScheduleOf([[0.0; NSIGNALS]; NGAINS]);

/// True when no Δ is non-zero (−0 counts as zero).
pub fn is_zero(s: &Schedule) -> bool {
    s.deltas().next().is_none()
}

/// The largest |Δ| of gain `gain` on signal `signal`: the gain's range at the signal's scale.
pub fn delta_limit(gain: GainId, signal: SignalId) -> f32 {
    let (lo, hi) = gain.bounds();
    (hi - lo) / signal.signal().scale
}

/// Checks every Δ: finite, within [`delta_limit`], and not on an [`UNSCHEDULABLE`] gain. The
/// field is named `schedule.<gain>.<signal>`.
pub fn validate(s: &Schedule) -> Result<(), ModelError> {
    for (gain, signal, d) in s.deltas() {
        let field = format!("schedule.{gain}.{signal}");
        if !d.is_finite() {
            return Err(ModelError {
                field,
                message: format!("{d} must be a finite number"),
            });
        }
        if UNSCHEDULABLE.contains(&gain) {
            return Err(ModelError {
                field,
                message: format!(
                    "{gain} is a switch between two rules, not a gain that can follow a \
                     signal; schedulable: every gain but {}",
                    UNSCHEDULABLE.map(|g| g.name()).join(" and ")
                ),
            });
        }
        let limit = delta_limit(gain, signal);
        if d.abs() > limit {
            return Err(ModelError {
                field,
                message: format!(
                    "{d} is outside [-{limit}, {limit}] (the gain's whole range at \
                     {signal} = {} {})",
                    signal.signal().scale,
                    signal.signal().unit
                ),
            });
        }
    }
    Ok(())
}

/// Per gain, which of its words are non-zero in some lane of a table: bit `s` its Δ on signal
/// `s`, bit [`BLEND_TERM`] some gate's shift of it. The schedule stage adds only those: a word
/// that is ±0 in every lane adds ±0, which leaves the sum as it is (see [`linear`]).
pub type ScheduleTerms = [u32; NGAINS];

/// The bit of [`ScheduleTerms`] that says a gain has a blend shift.
pub const BLEND_TERM: u32 = 1 << NSIGNALS;

/// One gain scheduled: `clamp(base + Σ_s Δ_s · signal_s, lo, hi)` (the products summed in
/// signal order; `terms` names the non-zero ones, [`ScheduleTerms`]).
#[inline(always)]
pub fn scheduled<R: Real>(
    base: R,
    delta: &[R; NSIGNALS],
    sensed: &[R; NSIGNALS],
    terms: u32,
    lo: f32,
    hi: f32,
) -> R {
    linear(base, delta, sensed, terms).clamp(R::splat(lo), R::splat(hi))
}

/// `base + 0 + Σ_s Δ_s · signal_s`, the products summed in signal order, the terms `terms` does
/// not name left out. The `+ 0` makes a −0 base +0, so that no partial sum is −0 (in round to
/// nearest, `x + y` is −0 only when both are): a left-out product (±0, the signals being finite)
/// would have changed nothing, so a lane's gains do not depend on its chunk's other lanes.
#[inline(always)]
fn linear<R: Real>(base: R, delta: &[R; NSIGNALS], sensed: &[R; NSIGNALS], terms: u32) -> R {
    let mut v = base + R::splat(0.0);
    for s in 0..NSIGNALS {
        if terms >> s & 1 != 0 {
            v += delta[s] * sensed[s];
        }
    }
    v
}

// ---------------------------------------------------------------------------------------------
// The blend: other tables weighed in by gates on the signals (the stage: [`crate::schedule`]).

/// How many tables a blend can weigh in beside the table's own: one gate each.
pub const NGATES: usize = 3;

/// A gate's inputs: its bias, then one weight per signal (in [`SignalId`] order).
pub const GATE_INPUTS: usize = NSIGNALS + 1;

/// The largest |bias| of a gate, and |weight| × the signal's scale: a gate may cross from shut
/// to open ten times over across a signal's scale, no faster.
pub const GATE_LIMIT: f32 = 10.0;

/// A table's blend: per gate, its inputs' weights and each gain's shift at the gate's full weight
/// (the other table's gain less this table's; in table order).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlendOf<R> {
    /// Per gate: `x = bias + Σ_s weight_s · signal_s` (bias first).
    pub gate: [[R; GATE_INPUTS]; NGATES],
    /// Per gate: each gain's shift at the gate's full weight.
    pub shift: [[R; NGAINS]; NGATES],
}

/// One instance's blend.
pub type Blend = BlendOf<f32>;

impl<R: Real> Default for BlendOf<R> {
    fn default() -> Self {
        Self {
            gate: [[R::splat(0.0); GATE_INPUTS]; NGATES],
            shift: [[R::splat(0.0); NGAINS]; NGATES],
        }
    }
}

// SAFETY: `repr(C)` over arrays of `f32` or `Lanes<N>` (`[f32; N]`): no padding, any bits.
unsafe impl bytemuck::Zeroable for BlendOf<f32> {}
unsafe impl bytemuck::Pod for BlendOf<f32> {}
unsafe impl<const N: usize> bytemuck::Zeroable for BlendOf<crate::real::Lanes<N>> {}
unsafe impl<const N: usize> bytemuck::Pod for BlendOf<crate::real::Lanes<N>> {}

/// The empty blend: no other table.
pub const NO_BLEND: Blend = BlendOf {
    gate: [[0.0; GATE_INPUTS]; NGATES],
    shift: [[0.0; NGAINS]; NGATES],
};

/// One of a gate's inputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum GateInput {
    /// The constant term.
    Bias,
    /// The weight on a signal.
    Signal(SignalId),
}

impl GateInput {
    /// Its index in a gate's row.
    pub const fn index(self) -> usize {
        match self {
            Self::Bias => 0,
            Self::Signal(s) => 1 + s as usize,
        }
    }
    /// Its name in a file (`bias` or the signal's).
    pub const fn name(self) -> &'static str {
        match self {
            Self::Bias => "bias",
            Self::Signal(s) => s.name(),
        }
    }
    /// The input of this name.
    pub fn parse(name: &str) -> Option<Self> {
        if name == "bias" {
            return Some(Self::Bias);
        }
        SignalId::parse(name).map(Self::Signal)
    }
    /// Every input, in row order.
    pub fn all() -> impl Iterator<Item = Self> {
        std::iter::once(Self::Bias).chain(SignalId::ALL.map(Self::Signal))
    }
    /// Its largest |value| ([`GATE_LIMIT`], over the signal's scale for a weight).
    pub fn limit(self) -> f32 {
        match self {
            Self::Bias => GATE_LIMIT,
            Self::Signal(s) => GATE_LIMIT / s.signal().scale,
        }
    }
}

impl std::fmt::Display for GateInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Blend {
    /// Gate `k`'s `input`.
    pub fn gate(&self, k: usize, input: GateInput) -> f32 {
        self.gate[k][input.index()]
    }
    /// Sets gate `k`'s `input`.
    pub fn set_gate(&mut self, k: usize, input: GateInput, v: f32) {
        self.gate[k][input.index()] = v;
    }
    /// Gate `k`'s shift of `gain`.
    pub fn shift(&self, k: usize, gain: GainId) -> f32 {
        self.shift[k][gain as usize]
    }
    /// Sets gate `k`'s shift of `gain`.
    pub fn set_shift(&mut self, k: usize, gain: GainId, v: f32) {
        self.shift[k][gain as usize] = v;
    }
    /// Whether some shift is not zero (−0 is zero): without one the blend moves nothing.
    pub fn is_active(&self) -> bool {
        self.shift.iter().flatten().any(|&d| d != 0.0)
    }
}

/// True when every word of the blend is zero (−0 counts as zero): there is nothing to write.
pub fn blend_is_zero(b: &Blend) -> bool {
    b.gate
        .iter()
        .flatten()
        .chain(b.shift.iter().flatten())
        .all(|&d| d == 0.0)
}

/// Checks every gate input (finite, within [`GateInput::limit`]) and shift (finite, within the
/// gain's range, none on an [`UNSCHEDULABLE`] gain). The field is `blend.<k>.gate.<input>` or
/// `blend.<k>.shift.<gain>`.
pub fn validate_blend(b: &Blend) -> Result<(), ModelError> {
    for k in 0..NGATES {
        for input in GateInput::all() {
            let v = b.gate(k, input);
            let field = format!("blend.{k}.gate.{input}");
            if !v.is_finite() {
                return Err(ModelError {
                    field,
                    message: format!("{v} must be a finite number"),
                });
            }
            let limit = input.limit();
            if v.abs() > limit {
                return Err(ModelError {
                    field,
                    message: format!("{v} is outside [-{limit}, {limit}]"),
                });
            }
        }
        for &gain in GainId::ALL {
            let v = b.shift(k, gain);
            let field = format!("blend.{k}.shift.{gain}");
            if !v.is_finite() {
                return Err(ModelError {
                    field,
                    message: format!("{v} must be a finite number"),
                });
            }
            if v != 0.0 && UNSCHEDULABLE.contains(&gain) {
                return Err(ModelError {
                    field,
                    message: format!(
                        "{gain} is a switch between two rules, not a gain that can be blended; \
                         blendable: every gain but {}",
                        UNSCHEDULABLE.map(|g| g.name()).join(" and ")
                    ),
                });
            }
            let (lo, hi) = gain.bounds();
            if v.abs() > hi - lo {
                return Err(ModelError {
                    field,
                    message: format!(
                        "{v} is outside [-{w}, {w}] (the gain's whole range)",
                        w = hi - lo
                    ),
                });
            }
        }
    }
    Ok(())
}

/// A gate's weight: `t²(3 − 2t)` with `t = clamp(bias + Σ_s weight_s · signal_s, 0, 1)`, a
/// smooth step that is exactly 0 shut and 1 open (the products summed in signal order).
#[inline(always)]
pub fn gate_weights<R: Real>(b: &BlendOf<R>, sensed: &[R; NSIGNALS]) -> [R; NGATES] {
    std::array::from_fn(|k| {
        let row = &b.gate[k];
        let mut x = row[0];
        for s in 0..NSIGNALS {
            x += row[1 + s] * sensed[s];
        }
        let t = x.clamp(R::splat(0.0), R::splat(1.0));
        t * t * (R::splat(3.0) - t - t)
    })
}

/// One gain scheduled and blended: [`scheduled`]'s sum, plus `Σ_k weight_k · shift_k` in the
/// lanes of `blended` (the gates in order; left out where `terms` has no [`BLEND_TERM`]), then
/// clamped to `[lo, hi]`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn blended<R: Real>(
    base: R,
    delta: &[R; NSIGNALS],
    sensed: &[R; NSIGNALS],
    terms: u32,
    weights: &[R; NGATES],
    b: &BlendOf<R>,
    gain: usize,
    blended: R::Mask,
    lo: f32,
    hi: f32,
) -> R {
    let v = linear(base, delta, sensed, terms);
    if terms & BLEND_TERM == 0 {
        return v.clamp(R::splat(lo), R::splat(hi));
    }
    let mut shift = weights[0] * b.shift[0][gain];
    for (w, row) in weights.iter().zip(&b.shift).skip(1) {
        shift += *w * row[gain];
    }
    R::select(blended, v + shift, v).clamp(R::splat(lo), R::splat(hi))
}

/// Serde for a [`Blend`] as a table of gates by index (`[blend.0]`), each with a `gate` table
/// of its inputs and a `shift` table of gains, listing the non-zero words only.
pub mod blend_table {
    use super::*;
    use serde::{Deserializer, Serializer};
    use std::collections::BTreeMap;

    #[derive(Serialize, Deserialize, Default)]
    #[serde(deny_unknown_fields)]
    struct Entry {
        #[serde(default)]
        gate: BTreeMap<String, f64>,
        #[serde(default)]
        shift: BTreeMap<String, f64>,
    }

    /// Writes each gate with a non-zero word, its non-zero inputs and shifts (in row order).
    pub fn serialize<S: Serializer>(b: &Blend, ser: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut gates = Vec::new();
        for k in 0..NGATES {
            let gate: Vec<(&str, f32)> = GateInput::all()
                .map(|i| (i.name(), b.gate(k, i)))
                .filter(|(_, v)| *v != 0.0)
                .collect();
            let shift: Vec<(&str, f32)> = GainId::ALL
                .iter()
                .map(|&g| (g.name(), b.shift(k, g)))
                .filter(|(_, v)| *v != 0.0)
                .collect();
            if !gate.is_empty() || !shift.is_empty() {
                gates.push((k.to_string(), Gate { gate, shift }));
            }
        }
        let mut map = ser.serialize_map(Some(gates.len()))?;
        for (k, g) in &gates {
            map.serialize_entry(k, g)?;
        }
        map.end()
    }

    struct Gate<'a> {
        gate: Vec<(&'a str, f32)>,
        shift: Vec<(&'a str, f32)>,
    }
    impl Serialize for Gate<'_> {
        fn serialize<S: Serializer>(&self, ser: S) -> Result<S::Ok, S::Error> {
            use serde::ser::SerializeMap;
            let mut map = ser.serialize_map(None)?;
            if !self.gate.is_empty() {
                map.serialize_entry("gate", &Pairs(&self.gate))?;
            }
            if !self.shift.is_empty() {
                map.serialize_entry("shift", &Pairs(&self.shift))?;
            }
            map.end()
        }
    }
    struct Pairs<'a>(&'a [(&'a str, f32)]);
    impl Serialize for Pairs<'_> {
        fn serialize<S: Serializer>(&self, ser: S) -> Result<S::Ok, S::Error> {
            use serde::ser::SerializeMap;
            let mut map = ser.serialize_map(Some(self.0.len()))?;
            for (k, v) in self.0 {
                map.serialize_entry(k, v)?;
            }
            map.end()
        }
    }

    /// Reads gates by index; an index past [`NGATES`], an unknown input or gain is an error
    /// naming it.
    pub fn deserialize<'de, D: Deserializer<'de>>(de: D) -> Result<Blend, D::Error> {
        let given = BTreeMap::<String, Entry>::deserialize(de)?;
        let mut b = NO_BLEND;
        let bad = |m: String| serde::de::Error::custom(m);
        for (key, e) in given {
            let k = key
                .parse::<usize>()
                .ok()
                .filter(|&k| k < NGATES && key == k.to_string())
                .ok_or_else(|| {
                    bad(format!(
                        "blend.{key}: a gate is named by its index, 0 to {}",
                        NGATES - 1
                    ))
                })?;
            for (name, v) in e.gate {
                let i = GateInput::parse(&name).ok_or_else(|| {
                    bad(format!(
                        "blend.{k}.gate.{name}: no gate input is named {name:?}; expected bias \
                         or one of {}",
                        SignalId::names()
                    ))
                })?;
                b.set_gate(k, i, v as f32);
            }
            for (name, v) in e.shift {
                let g = GainId::parse(&name).ok_or_else(|| {
                    bad(format!(
                        "blend.{k}.shift.{name}: no gain is named {name:?}; expected one of {}",
                        GainId::names()
                    ))
                })?;
                b.set_shift(k, g, v as f32);
            }
        }
        Ok(b)
    }
}

/// Serde for a [`Schedule`] as a table of gains, each a table of signals, listing the non-zero
/// Δ only (in table and signal order).
pub mod table {
    use super::*;
    use serde::{Deserializer, Serializer};
    use std::collections::BTreeMap;

    /// Writes the non-zero Δ.
    pub fn serialize<S: Serializer>(s: &Schedule, ser: S) -> Result<S::Ok, S::Error> {
        let mut out: Vec<(&str, Vec<(&str, f32)>)> = Vec::new();
        for &gain in GainId::ALL {
            let row: Vec<(&str, f32)> = SignalId::ALL
                .iter()
                .map(|&sig| (sig.name(), s.get(gain, sig)))
                .filter(|(_, d)| *d != 0.0)
                .collect();
            if !row.is_empty() {
                out.push((gain.name(), row));
            }
        }
        use serde::ser::SerializeMap;
        let mut map = ser.serialize_map(Some(out.len()))?;
        for (gain, row) in out {
            map.serialize_entry(gain, &Row(row))?;
        }
        map.end()
    }

    struct Row<'a>(Vec<(&'a str, f32)>);
    impl Serialize for Row<'_> {
        fn serialize<S: Serializer>(&self, ser: S) -> Result<S::Ok, S::Error> {
            use serde::ser::SerializeMap;
            let mut map = ser.serialize_map(Some(self.0.len()))?;
            for (k, v) in &self.0 {
                map.serialize_entry(k, v)?;
            }
            map.end()
        }
    }

    /// Reads a table of gains of signals; an unknown gain or signal is an error naming it.
    pub fn deserialize<'de, D: Deserializer<'de>>(de: D) -> Result<Schedule, D::Error> {
        let given = BTreeMap::<String, BTreeMap<String, f64>>::deserialize(de)?;
        let mut s = ZERO;
        for (gain, row) in given {
            let Some(g) = GainId::parse(&gain) else {
                return Err(serde::de::Error::custom(format!(
                    "schedule.{gain}: no gain is named {gain:?}; expected one of {}",
                    GainId::names()
                )));
            };
            for (signal, d) in row {
                let Some(sig) = SignalId::parse(&signal) else {
                    return Err(serde::de::Error::custom(format!(
                        "schedule.{gain}.{signal}: no signal is named {signal:?}; expected one of {}",
                        SignalId::names()
                    )));
                };
                s.set(g, sig, d as f32);
            }
        }
        Ok(s)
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
