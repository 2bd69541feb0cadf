//! `--simd auto`: the lane path this machine runs fastest, picked by timing each one.
//!
//! Which instruction set is fastest is not a property of the feature flags: on some cloud
//! machines AVX-512 runs the step 1.4–1.65× slower than AVX2 (frequency licences, a split 512-bit
//! unit), on others it is as fast or faster. So on its first use in a process, [`LaneWidth::auto`]
//! steps one small batch on every lane path this CPU supports, interleaved over a few rounds, on
//! the calling thread (timed by the thread's CPU time, so a loaded machine does not skew it),
//! and keeps the widest unless another is clearly faster ([`pick`]). Every path gives bitwise
//! the same results, so the pick changes speed only. `QUADCPG_SIMD` (a [`LaneWidth::from_name`] name) skips the timing.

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
/// How much faster (in its fastest round) a narrower path must be to be picked over the widest
/// this CPU has: its time under 0.75 of the widest's. On a shared 2-core machine the paths'
/// timings wander by 10–20% between processes, and processes that resume each other's campaigns
/// should name the same path; where AVX-512 loses (the cloud Xeon of issue 26: AVX2 1.4–1.65×
/// faster) the margin is passed.
pub const PICK_MARGIN: f64 = 0.75;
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

/// A named path (`none`, `sse2`, `avx2`, `avx512`) this CPU runs; `None` for `auto`. An error
/// line, led by `what` (the flag or variable that gave it), otherwise.
pub fn parse_simd(what: &str, text: &str) -> Result<Option<LaneWidth>, String> {
    let t = text.trim();
    if t == "auto" {
        return Ok(None);
    }
    let w = LaneWidth::from_name(t)
        .ok_or_else(|| format!("{what}{t}: expected auto, none, sse2, avx2 or avx512"))?;
    if !w.supported() {
        return Err(format!(
            "{what}{t}: this CPU does not have it (the best it has is {})",
            LaneWidth::detect().name()
        ));
    }
    Ok(Some(w))
}

/// `QUADCPG_SIMD`'s path: `Ok(None)` when it is unset, empty or `auto`, an error line when it
/// names no path or one this CPU cannot run.
pub fn simd_from_env() -> Result<Option<LaneWidth>, String> {
    match std::env::var(SIMD_ENV) {
        Ok(text) if !text.trim().is_empty() => parse_simd(&format!("{SIMD_ENV}="), &text),
        _ => Ok(None),
    }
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
            let t = thread_cpu_s();
            step_batch_lanes_here(&c, &set, &mut b, PICK_STEPS, w);
            best[k] = best[k].min((thread_cpu_s() - t).max(1e-9));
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
    let picked = pick(&timings);
    Calibration {
        picked,
        by: PickedBy::Measurement,
        timings,
        wall_s: t0.elapsed().as_secs_f64(),
    }
}

/// The widest supported path, unless another's fastest round beats its fastest by
/// [`PICK_MARGIN`]; then the fastest.
pub fn pick(timings: &[PathTiming]) -> LaneWidth {
    let widest = timings.iter().max_by_key(|t| t.simd as u8);
    let fastest = timings.iter().min_by(|a, b| a.best_s.total_cmp(&b.best_s));
    match (widest, fastest) {
        (Some(w), Some(f)) if f.best_s >= PICK_MARGIN * w.best_s => w.simd,
        (_, Some(f)) => f.simd,
        _ => LaneWidth::Sse2,
    }
}

/// s of CPU time the calling thread has used: a timing that a descheduled thread does not
/// inflate (wall time elsewhere).
fn thread_cpu_s() -> f64 {
    #[cfg(unix)]
    {
        let mut t = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: a valid clock id and a valid out-pointer.
        if unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) } == 0 {
            return t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9;
        }
    }
    static START: OnceLock<Instant> = OnceLock::new();
    START.get_or_init(Instant::now).elapsed().as_secs_f64()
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
    fn the_widest_path_stays_unless_another_is_clearly_faster() {
        let t = |simd, best_s| PathTiming {
            simd,
            best_s,
            instance_steps_per_s: 1.0 / best_s,
        };
        let (s, a2, a5) = (LaneWidth::Sse2, LaneWidth::Avx2, LaneWidth::Avx512);
        assert_eq!(pick(&[t(s, 3.0), t(a2, 2.0), t(a5, 1.9)]), a5);
        // 20% faster is noise; 40% faster (the cloud Xeon of issue 26) is not.
        assert_eq!(pick(&[t(s, 3.0), t(a2, 1.6), t(a5, 2.0)]), a5);
        assert_eq!(pick(&[t(s, 3.0), t(a2, 1.4), t(a5, 2.0)]), a2);
        assert_eq!(pick(&[t(s, 1.0), t(a2, 2.0)]), s);
        assert_eq!(pick(&[]), s);
    }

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
        assert_eq!(cal.picked, pick(&cal.timings));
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
