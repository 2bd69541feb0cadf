//! One drawn scenario and what it builds: the model variant, the world's disturbances, the
//! ground's pieces and profile, and the hash of a scenario set.

use engine::ModelValueId;
use engine::terrains::{
    GOAL_MARGIN, Piece, Profile, ProfileBuilder, bump_height_for, slope_deg_for, step_height_for,
};
use serde::{Deserialize, Serialize};

use super::family::{Family, FamilyKind, PAIR_FEATURES, drop_height_for, rough_amplitude_for};

impl Family {
    /// This family's ground at the top of its difficulty range: every feature a pair may draw,
    /// rough ground on a few seeds (what a check against the leg reads).
    pub fn hardest_grounds(&self) -> Vec<Profile> {
        let kinds = match self.kind {
            FamilyKind::Pair => PAIR_FEATURES.to_vec(),
            k => vec![k],
        };
        let mut grounds = Vec::new();
        for kind in kinds {
            for seed in 0..4 {
                let s = Scenario {
                    family: 0,
                    kind,
                    difficulty: self.difficulty[1],
                    position_m: self.position_m[0],
                    slope_run_m: self.slope_run_m,
                    bump_gap_m: self.bump_gap_m[0],
                    bump_count: self.bump_count,
                    phase: 0.0,
                    start_x_m: 0.0,
                    pair: None,
                    model_scale: Vec::new(),
                    friction: None,
                    payload: None,
                    push: None,
                    rough_seed: Some(seed),
                };
                grounds.push(s.profile());
            }
        }
        grounds
    }
}

/// One drawn scenario: everything an episode needs besides the gains.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    /// Index of its family in the distribution.
    pub family: usize,
    /// The family's kind.
    pub kind: FamilyKind,
    /// Difficulty in [0, [`MAX_DIFFICULTY`](super::MAX_DIFFICULTY)].
    pub difficulty: f64,
    /// m of flat between x = 1.0 and the feature.
    pub position_m: f64,
    /// m, run of a slope.
    pub slope_run_m: f64,
    /// m, flat between bumps.
    pub bump_gap_m: f64,
    /// Number of bumps.
    pub bump_count: u32,
    /// Initial CPG phase.
    pub phase: f64,
    /// m, trunk start x.
    pub start_x_m: f64,
    /// The two features of a [`FamilyKind::Pair`] scenario, in order.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pair: Option<[FamilyKind; 2]>,
    /// Domain randomisation: each randomised model value's scale factor in this scenario.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub model_scale: Vec<(ModelValueId, f64)>,
    /// The ground's μ (absent: the model's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction: Option<f64>,
    /// The payload as a fraction of the trunk's mass (absent: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub payload: Option<f64>,
    /// The push of a [`FamilyKind::Push`] scenario.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub push: Option<engine::Push>,
    /// The ground's seed of a [`FamilyKind::Rough`] scenario.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rough_seed: Option<u64>,
}

impl Scenario {
    /// `model` with this scenario's randomised values scaled, not validated: a variant may be
    /// unstable at the model's time step (the runner scores its episodes as failures).
    pub fn model_of(&self, model: &engine::Model) -> engine::Model {
        let mut m = model.clone();
        for &(id, k) in &self.model_scale {
            let v = id.get(&m);
            id.set(&mut m, v * k as f32);
        }
        m
    }
}

impl Scenario {
    /// The world's disturbances of this scenario (friction, payload, push) on the model `c`.
    pub fn disturbance(&self, c: &engine::ModelConsts) -> engine::Disturbance {
        let mut d = engine::Disturbance::NONE;
        if let Some(mu) = self.friction {
            d = d.with_friction(mu as f32);
        }
        if let Some(p) = self.payload {
            d = d.with_payload(p as f32 * c.trunk_mass);
        }
        if let Some(push) = self.push {
            d = d.with_push(c.dt, push);
        }
        d
    }

    /// The feature's pieces (after the positioning flat).
    fn pieces(&self) -> Vec<Piece> {
        self.pieces_of(self.kind)
    }

    fn pieces_of(&self, kind: FamilyKind) -> Vec<Piece> {
        let d = self.difficulty as f32;
        let deg = slope_deg_for(d);
        let run = self.slope_run_m as f32;
        let bumps = Piece::Bumps {
            height: bump_height_for(d),
            count: self.bump_count,
            width: 0.2,
            gap: self.bump_gap_m as f32,
        };
        match kind {
            FamilyKind::Flat | FamilyKind::Push => vec![Piece::Flat { length: 0.5 }],
            FamilyKind::Drop => vec![Piece::drop(drop_height_for(d))],
            FamilyKind::Rough => vec![Piece::rough(
                self.rough_seed.unwrap_or(0),
                rough_amplitude_for(d),
            )],
            FamilyKind::Pair => {
                let [a, b] = self.pair.unwrap_or([FamilyKind::Step, FamilyKind::Bumps]);
                let mut v = self.pieces_of(a);
                v.push(Piece::Flat { length: 0.5 });
                v.extend(self.pieces_of(b));
                v
            }
            FamilyKind::SlopeUp => vec![Piece::Slope { deg, run }],
            FamilyKind::SlopeDown => vec![Piece::Slope { deg: -deg, run }],
            FamilyKind::Step => vec![Piece::step(step_height_for(d))],
            FamilyKind::Bumps => vec![bumps],
            FamilyKind::Course => vec![
                Piece::Slope { deg, run },
                Piece::Flat { length: 0.5 },
                Piece::Slope { deg: -deg, run },
                Piece::Flat { length: 0.5 },
                Piece::step(step_height_for(d)),
                Piece::Flat { length: 0.5 },
                bumps,
            ],
        }
    }

    /// A short description: family, feature size and position.
    pub fn describe(&self) -> String {
        let d = self.difficulty as f32;
        let what = match self.kind {
            FamilyKind::Flat => "flat".to_string(),
            FamilyKind::SlopeUp => format!("slope up {:.1} deg", slope_deg_for(d)),
            FamilyKind::SlopeDown => format!("slope down {:.1} deg", slope_deg_for(d)),
            FamilyKind::Step => format!("step {:.1} cm", 100.0 * step_height_for(d)),
            FamilyKind::Bumps => format!(
                "{} bumps {:.1} cm, {:.2} m apart",
                self.bump_count,
                100.0 * bump_height_for(d),
                self.bump_gap_m
            ),
            FamilyKind::Course => format!("course at difficulty {d:.2}"),
            FamilyKind::Drop => format!("drop {:.1} cm", 100.0 * drop_height_for(d)),
            FamilyKind::Rough => format!("rough ground {:.1} cm", 100.0 * rough_amplitude_for(d)),
            FamilyKind::Push => match self.push {
                Some(p) => format!("a push of {:+.2} m/s at {:.2} s on flat", p.dv, p.start),
                None => "flat".to_string(),
            },
            FamilyKind::Pair => {
                let [a, b] = self.pair.unwrap_or([FamilyKind::Step, FamilyKind::Bumps]);
                format!("{} then {} at difficulty {d:.2}", a.name(), b.name())
            }
        };
        format!("{what} at x = {:.2} m", 1.0 + self.position_m)
    }

    /// The terrain profile.
    pub fn profile(&self) -> Profile {
        let mut b = ProfileBuilder::new();
        b.push(&Piece::Flat {
            length: self.position_m as f32,
        });
        b.extend(&self.pieces());
        b.finish(self.describe(), GOAL_MARGIN)
    }
}

/// FNV-1a, 64 bits, as 16 hex digits: the scenario-set hash of provenance.
pub fn fnv1a_hex(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The hash of a list of scenarios (their JSON).
pub fn scenarios_hash(s: &[Scenario]) -> String {
    fnv1a_hex(
        serde_json::to_string(s)
            .expect("scenarios always serialise")
            .as_bytes(),
    )
}
