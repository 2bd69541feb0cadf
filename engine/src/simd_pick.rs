//! `--simd auto`: the lane path this machine runs fastest, picked by timing each one.
//!
//! Which instruction set is fastest is not a property of the feature flags: on some cloud
//! machines AVX-512 runs the step 1.4–1.65× slower than AVX2 (frequency licences, a split 512-bit
//! unit), on others it is as fast or faster. So on its first use in a process, [`LaneWidth::auto`]
//! steps one small batch on every lane path this CPU supports, interleaved over a few rounds, on
//! the calling thread, and keeps the fastest. Every path gives bitwise the same results, so the
//! pick changes speed only. `QUADCPG_SIMD` (a [`LaneWidth::from_name`] name) skips the timing.

use std::sync::OnceLock;
use std::time::Instant;

use crate::episode::standing_setups;
use crate::lanes::{LaneWidth, step_batch_lanes_here};
use crate::state::InstanceParams;
use crate::{Batch, ControllerKind, Gains, Model, ModelConsts};

/// The environment variable that names the path `auto` takes, without timing.
pub const SIMD_ENV: &str = "QUADCPG_SIMD";

/// Instances in the timing batch: four chunks of lanes.
pub const PICK_BATCH: usize = 64;
/// Steps each path is timed for, per round.
pub const PICK_STEPS: u32 = 150;
/// Rounds; each path keeps its fastest.
pub const PICK_ROUNDS: usize = 5;
/// Steps run before the timing, so that the robots are walking rather than settling.
pub const PICK_WARMUP_STEPS: u32 = 300;

/// How `auto` chose its path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PickedBy {
    /// By timing every supported path ([`Calibration::timings`]).
    Measurement,
    /// By `QUADCPG_SIMD`.
    Environment,
}

impl PickedBy {
    /// In words: `measurement` or `QUADCPG_SIMD`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Measurement => "measurement",
            Self::Environment => SIMD_ENV,
        }
    }
}

/// One path's timing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathTiming {
    /// The path.
    pub simd: LaneWidth,
    /// s, its fastest round.
    pub best_s: f64,
    /// Instance-steps per second in that round (one thread).
    pub instance_steps_per_s: f64,
}

/// What `auto` picked, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    /// The path `auto` runs.
    pub picked: LaneWidth,
    /// How it was picked.
    pub by: PickedBy,
    /// Every supported lane path's timing, in [`LANE_PATHS`] order (empty when picked by the
    /// environment).
    pub timings: Vec<PathTiming>,
    /// s, the whole calibration's wall time.
    pub wall_s: f64,
}

/// The lane paths `auto` chooses among (the scalar path is the reference, never the fastest).
pub const LANE_PATHS: [LaneWidth; 3] = [LaneWidth::Sse2, LaneWidth::Avx2, LaneWidth::Avx512];

/// `QUADCPG_SIMD`'s path: `Ok(None)` when it is unset or empty, an error line when it names no
/// path or one this CPU cannot run.
pub fn simd_from_env() -> Result<Option<LaneWidth>, String> {
    let Ok(text) = std::env::var(SIMD_ENV) else {
        return Ok(None);
    };
    let t = text.trim();
    if t.is_empty() || t == "auto" {
        return Ok(None);
    }
    let w = LaneWidth::from_name(t)
        .ok_or_else(|| format!("{SIMD_ENV}={t}: expected auto, none, sse2, avx2 or avx512"))?;
    if !w.supported() {
        return Err(format!(
            "{SIMD_ENV}={t}: this CPU does not have it (the best it has is {})",
            LaneWidth::detect().name()
        ));
    }
    Ok(Some(w))
}

/// The timing batch: the default robot with Table 1 walking on flat ground, after
/// [`PICK_WARMUP_STEPS`].
fn pick_batch(c: &ModelConsts, set: &terrains::TerrainSet) -> Batch {
    let params = InstanceParams {
        terrain: 0,
        controller: ControllerKind::Cpg as u32,
        flags: 0,
        reflexes: crate::controller::REFLEX_ALL,
    };
    let starts = crate::starts::instance_starts(0, PICK_BATCH);
    let setups = standing_setups(c, set, params, Gains::default(), &starts, |_| 0);
    let mut batch = Batch::from_setups(&setups);
    step_batch_lanes_here(c, set, &mut batch, PICK_WARMUP_STEPS, LaneWidth::Sse2);
    batch
}

/// Times every supported lane path on the same batch, now, on this thread; picks the fastest.
pub fn measure() -> Calibration {
    let t0 = Instant::now();
    let c = ModelConsts::from_model(&Model::default());
    let set = terrains::TerrainSet::pack(&[terrains::Profile::flat()]);
    let start = pick_batch(&c, &set);
    let paths: Vec<LaneWidth> = LANE_PATHS.into_iter().filter(|w| w.supported()).collect();
    let mut best = vec![f64::INFINITY; paths.len()];
    for _ in 0..PICK_ROUNDS {
        for (k, &w) in paths.iter().enumerate() {
            let mut b = start.clone();
            let t = Instant::now();
            step_batch_lanes_here(&c, &set, &mut b, PICK_STEPS, w);
            best[k] = best[k].min(t.elapsed().as_secs_f64());
            std::hint::black_box(&b);
        }
    }
    let work = (PICK_BATCH as f64) * f64::from(PICK_STEPS);
    let timings: Vec<PathTiming> = paths
        .iter()
        .zip(&best)
        .map(|(&simd, &best_s)| PathTiming {
            simd,
            best_s,
            instance_steps_per_s: work / best_s.max(1e-12),
        })
        .collect();
    let picked = timings
        .iter()
        .min_by(|a, b| a.best_s.total_cmp(&b.best_s))
        .map_or(LaneWidth::Sse2, |t| t.simd);
    Calibration {
        picked,
        by: PickedBy::Measurement,
        timings,
        wall_s: t0.elapsed().as_secs_f64(),
    }
}

/// This process's calibration: made on first use (`QUADCPG_SIMD` if it names a path this CPU
/// runs, else [`measure`]), then kept.
pub fn calibration() -> &'static Calibration {
    static CALIBRATION: OnceLock<Calibration> = OnceLock::new();
    CALIBRATION.get_or_init(|| match simd_from_env() {
        Ok(Some(w)) => Calibration {
            picked: w,
            by: PickedBy::Environment,
            timings: Vec::new(),
            wall_s: 0.0,
        },
        _ => measure(),
    })
}

impl LaneWidth {
    /// The path `--simd auto` runs: [`calibration`]'s pick.
    pub fn auto() -> Self {
        calibration().picked
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measurement_times_every_supported_path_and_picks_the_fastest() {
        let cal = measure();
        let supported = LANE_PATHS.iter().filter(|w| w.supported()).count();
        assert_eq!(cal.timings.len(), supported);
        assert!(
            cal.timings
                .iter()
                .all(|t| t.best_s > 0.0 && t.simd.supported())
        );
        let fastest = cal
            .timings
            .iter()
            .min_by(|a, b| a.best_s.total_cmp(&b.best_s))
            .unwrap();
        assert_eq!(cal.picked, fastest.simd);
        assert_eq!(cal.by, PickedBy::Measurement);
        // The batch really walks: a timing of a batch of frozen robots would measure nothing.
        let c = ModelConsts::from_model(&Model::default());
        let set = terrains::TerrainSet::pack(&[terrains::Profile::flat()]);
        let b = pick_batch(&c, &set);
        assert!(
            b.states.iter().all(
                |s| s.status & crate::state::STATUS_FROZEN == 0 && s.steps == PICK_WARMUP_STEPS
            )
        );
    }
}
