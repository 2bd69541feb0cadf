//! The lane-batched CPU step: instances side by side in SIMD lanes (AoSoA chunks of N), each
//! chunk stepped by [`step_lanes`] over [`Lanes<N>`], one chunk per rayon thread.
//!
//! - **One reference.** The chunk runs the same generic stages as the scalar path (which is that
//!   code at `f32`), so every instance's result is bitwise the one [`crate::step_batch`] gives,
//!   whatever the width, the other lanes, or the number of threads (tests
//!   `lanes_match_scalar_bit_for_bit`, `lanes_are_thread_count_invariant`).
//! - **No lane is wasted on a finished instance.** A chunk works through a queue of instances:
//!   when one of its lanes falls, diverges, stops, or has taken its steps, the lane's instance is
//!   written back and the next waiting instance is loaded into that lane, so a batch in which half
//!   the robots fall early still runs at full lane occupancy until its queue runs dry. The queue
//!   is the whole batch's, shared by one chunk per thread; once it is dry, a chunk down to
//!   [`SCALAR_TAIL_LANES`] live lanes finishes them one at a time on the scalar path.
//! - **Runtime dispatch.** A chunk is [`CHUNK_LANES`] = 16 instances. The chunk's code is
//!   compiled three times, for AVX-512, AVX2 and the SSE2 baseline that every x86-64 has, so one
//!   binary runs everywhere with the vector units its CPU has; by default the one this machine
//!   runs fastest, by timing ([`LaneWidth::auto`], [`crate::simd_pick`]).
//!
//! Moving an instance into a lane is a transposition of words: each per-instance struct
//! (`StateOf<f32>`, …) and its chunk form (`StateOf<Lanes<N>>`, …) have the same fields in the
//! same `#[repr(C)]` order, every word widened to N lanes in the chunk (see [`crate::state`]).

use crate::batch::Batch;
use crate::contact::{ContactHints, TerrainLanes};
use crate::real::{Lanes, U32Lanes};
use crate::state::{STATUS_FROZEN, STATUS_STOPPED, is_shank_slot};
use crate::step::{DataOf, StepReportOf, step_lanes};
use crate::{ModelConsts, State};
use bytemuck::Pod;
use rayon::prelude::*;
use std::marker::PhantomData;
use std::sync::atomic::{AtomicUsize, Ordering};
use terrains::TerrainSet;

/// Live lanes at or below which a chunk whose queue is dry finishes its instances on the scalar
/// path: a chunk step costs about what 7 scalar steps do (here: 16 lanes at 3.5 M instance-steps/s
/// a thread, the scalar path at 1.5), so a chunk with 6 or fewer live lanes is the slower.
/// Campaign batches end this way: a few long episodes outlast the ones that fell early.
pub const SCALAR_TAIL_LANES: usize = 6;

/// Instances per chunk of the lane-batched path. 16 on every instruction set: measured on
/// this machine (1 thread, flat, `bench --compare`), 16 lanes beat the register width on AVX2
/// (5.5–6.0 against 3.7–4.6 M instance-steps/s with 8) and on SSE2 (3.6 against 3.2–3.3 with 4),
/// as the per-chunk work of the terrain walks and the lane bookkeeping is shared by more instances.
pub const CHUNK_LANES: usize = 16;

/// Which path the CPU backend steps with: the scalar reference, or chunks of [`CHUNK_LANES`]
/// instances compiled for one instruction set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LaneWidth {
    /// One instance at a time: the scalar reference path ([`crate::step_batch`]).
    Scalar,
    /// 16 lanes on SSE2 (four 128-bit registers per lane vector; every x86-64 has it). On other
    /// targets: the same portable code on the target's baseline vector unit.
    Sse2,
    /// 16 lanes on AVX2 (two 256-bit registers).
    Avx2,
    /// 16 lanes on AVX-512 (one 512-bit register, mask registers for the selects).
    Avx512,
}

impl LaneWidth {
    /// The best this CPU runs: AVX-512F, else AVX2, else SSE2 (and SSE2's portable code on
    /// other targets).
    pub fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return Self::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return Self::Avx2;
            }
        }
        Self::Sse2
    }

    /// Instances per chunk: 1 or [`CHUNK_LANES`].
    pub fn lanes(self) -> usize {
        match self {
            Self::Scalar => 1,
            _ => CHUNK_LANES,
        }
    }

    /// By name: `none` (the scalar path), `sse2`, `avx2`, `avx512`.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "none" => Some(Self::Scalar),
            "sse2" => Some(Self::Sse2),
            "avx2" => Some(Self::Avx2),
            "avx512" => Some(Self::Avx512),
            _ => None,
        }
    }

    /// The name [`LaneWidth::from_name`] takes.
    pub fn name(self) -> &'static str {
        match self {
            Self::Scalar => "none",
            Self::Sse2 => "sse2",
            Self::Avx2 => "avx2",
            Self::Avx512 => "avx512",
        }
    }

    /// What the path runs on, in words (`scalar`, `16 lanes (AVX2)`, …).
    pub fn describe(self) -> &'static str {
        match self {
            Self::Scalar => "scalar",
            #[cfg(target_arch = "x86_64")]
            Self::Sse2 => "16 lanes (SSE2)",
            // Elsewhere the baseline path is the portable lane loops, vectorised for the target's
            // own baseline (NEON on aarch64).
            #[cfg(not(target_arch = "x86_64"))]
            Self::Sse2 => "16 lanes (baseline vector unit)",
            Self::Avx2 => "16 lanes (AVX2)",
            Self::Avx512 => "16 lanes (AVX-512)",
        }
    }

    /// Whether this CPU can run the path.
    pub fn supported(self) -> bool {
        match self {
            Self::Scalar | Self::Sse2 => true,
            #[cfg(target_arch = "x86_64")]
            Self::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Self::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }
}

/// Writes instance `src` into lane `lane` of the chunk struct `dst` (N lanes): word `w` of the
/// instance goes to word `w·N + lane` of the chunk.
#[inline]
fn put_lane<T: Pod, C: Pod>(dst: &mut C, lanes: usize, lane: usize, src: &T) {
    let words = size_of::<T>() / 4;
    debug_assert_eq!(size_of::<C>(), words * lanes * 4);
    let s: &[u32] = bytemuck::cast_slice(std::slice::from_ref(src));
    let d: &mut [u32] = bytemuck::cast_slice_mut(std::slice::from_mut(dst));
    for (w, &x) in s.iter().enumerate() {
        d[w * lanes + lane] = x;
    }
}

/// Reads lane `lane` of the chunk struct `src` back into instance `dst` (see [`put_lane`]).
#[inline]
fn take_lane<T: Pod, C: Pod>(src: &C, lanes: usize, lane: usize, dst: &mut T) {
    let s: &[u32] = bytemuck::cast_slice(std::slice::from_ref(src));
    let d: &mut [u32] = bytemuck::cast_slice_mut(std::slice::from_mut(dst));
    for (w, x) in d.iter_mut().enumerate() {
        *x = s[w * lanes + lane];
    }
}

/// One chunk: N lanes, each holding one instance (or parked, holding none).
struct Chunk<'t, const N: usize> {
    /// The lanes' instances: their inputs and their state.
    data: DataOf<'t, Lanes<N>>,
    /// The batch index of each lane's instance; `usize::MAX` for a parked lane.
    slot: [usize; N],
    /// Steps each lane's instance has left in this run.
    left: [u32; N],
    /// The contact stage's terrain-walk hints.
    hints: ContactHints<Lanes<N>>,
    /// The step's report (not kept: the chunk steps without `TRACE`).
    report: StepReportOf<Lanes<N>>,
}

/// Steps the instances of `batch` (a contiguous slice of a batch) through `steps` steps each on
/// one chunk of N lanes, refilling a lane as soon as its instance is done.
#[inline(always)]
fn run_queue<'t, const N: usize>(
    c: &ModelConsts,
    terrains: &'t TerrainSet,
    batch: &SharedBatch<'_>,
    steps: u32,
) {
    if batch.len == 0 || steps == 0 {
        return;
    }
    let mut parked_state: State = batch.params_state0;
    parked_state.status = STATUS_STOPPED;
    let mut ch = Chunk::<'t, N> {
        data: DataOf {
            state: bytemuck::Zeroable::zeroed(),
            neural: bytemuck::Zeroable::zeroed(),
            metrics: bytemuck::Zeroable::zeroed(),
            params: bytemuck::Zeroable::zeroed(),
            disturbance: bytemuck::Zeroable::zeroed(),
            gains: bytemuck::Zeroable::zeroed(),
            terms: [0; crate::gains::NGAINS],
            terrain: TerrainLanes {
                vertices: &terrains.vertices,
                corners: &terrains.corners,
                vertex_first: U32Lanes([0; N]),
                vertex_end: U32Lanes([0; N]),
                corner_first: U32Lanes([0; N]),
                corner_end: U32Lanes([0; N]),
                goal_x: Lanes([0.0; N]),
            },
        },
        slot: [usize::MAX; N],
        left: [0; N],
        hints: ContactHints::none(),
        report: Default::default(),
    };
    let mut dry = false;
    let load = |ch: &mut Chunk<'t, N>, lane: usize, dry: &mut bool| {
        if let Some(i) = (!*dry).then(|| batch.claim()).flatten() {
            let (state, neural, metrics) = batch.get(i);
            put_lane(&mut ch.data.state, N, lane, &state);
            put_lane(&mut ch.data.neural, N, lane, &neural);
            put_lane(&mut ch.data.metrics, N, lane, &metrics);
            let params = crate::InstanceParams {
                flags: crate::schedule::flags_for(batch.params[i].flags, &batch.gains[i]),
                ..batch.params[i]
            };
            put_lane(&mut ch.data.params, N, lane, &params);
            put_lane(&mut ch.data.disturbance, N, lane, &batch.disturbances[i]);
            put_lane(&mut ch.data.gains, N, lane, &batch.gains[i].lanes());
            ch.data.terms = crate::schedule::schedule_terms(&ch.data.gains);
            let h = &terrains.headers[batch.params[i].terrain as usize];
            ch.data.terrain.vertex_first.0[lane] = h.vertex_offset;
            ch.data.terrain.vertex_end.0[lane] = h.vertex_offset + h.vertex_count;
            ch.data.terrain.corner_first.0[lane] = h.corner_offset;
            ch.data.terrain.corner_end.0[lane] = h.corner_offset + h.corner_count;
            ch.data.terrain.goal_x.0[lane] = h.goal_x;
            ch.slot[lane] = i;
            ch.left[lane] = steps;
            for slot in ch.hints.start.iter_mut() {
                slot.0[lane] = u32::MAX;
            }
        } else {
            *dry = true;
            // A parked lane: a stopped copy of an instance, on an empty terrain.
            put_lane(&mut ch.data.state, N, lane, &parked_state);
            ch.data.terrain.vertex_end.0[lane] = ch.data.terrain.vertex_first.0[lane];
            ch.data.terrain.corner_end.0[lane] = ch.data.terrain.corner_first.0[lane];
            ch.slot[lane] = usize::MAX;
            // Its walks start at its empty lists' ends, a start no step leaves, so the hints of
            // the other lanes still serve.
            for (s, slot) in ch.hints.start.iter_mut().enumerate() {
                slot.0[lane] = if is_shank_slot(s) {
                    ch.data.terrain.corner_first.0[lane]
                } else {
                    ch.data.terrain.vertex_first.0[lane]
                };
            }
        }
    };
    for lane in 0..N {
        load(&mut ch, lane, &mut dry);
    }
    loop {
        step_lanes::<Lanes<N>, false>(c, &mut ch.data, Some(&mut ch.hints), &mut ch.report);
        let mut live = 0;
        for lane in 0..N {
            let i = ch.slot[lane];
            if i == usize::MAX {
                continue;
            }
            ch.left[lane] -= 1;
            if ch.left[lane] == 0 || ch.data.state.status.0[lane] & STATUS_FROZEN != 0 {
                batch.put(i, take_all(&ch, lane));
                load(&mut ch, lane, &mut dry);
            }
            live += usize::from(ch.slot[lane] != usize::MAX);
        }
        if live == 0 {
            break;
        }
        if dry && live <= SCALAR_TAIL_LANES.min(N - 1) {
            // The queue is dry and most lanes are parked: a chunk step costs what a full one does,
            // so the last few instances finish faster one at a time (bitwise the same).
            for lane in 0..N {
                let i = ch.slot[lane];
                if i == usize::MAX {
                    continue;
                }
                let mut one = take_all(&ch, lane);
                finish_scalar(c, terrains, batch, i, &mut one, ch.left[lane]);
                batch.put(i, one);
            }
            break;
        }
    }
}

/// Lane `lane`'s instance: its state, neural state and metrics.
#[inline(always)]
fn take_all<const N: usize>(ch: &Chunk<'_, N>, lane: usize) -> Instance {
    let mut one: Instance = bytemuck::Zeroable::zeroed();
    take_lane(&ch.data.state, N, lane, &mut one.0);
    take_lane(&ch.data.neural, N, lane, &mut one.1);
    take_lane(&ch.data.metrics, N, lane, &mut one.2);
    one
}

/// What a chunk moves in and out of a lane.
type Instance = (State, crate::NeuralState, crate::Metrics);

/// Runs instance `i` of `batch` (its data in `one`) for up to `steps` more steps on the scalar
/// path (what [`crate::step_batch`] does for each instance: bitwise what its lane would give).
fn finish_scalar(
    c: &ModelConsts,
    terrains: &TerrainSet,
    batch: &SharedBatch<'_>,
    i: usize,
    one: &mut Instance,
    steps: u32,
) {
    crate::batch::step_one(
        c,
        terrains,
        &batch.params[i],
        &batch.disturbances[i],
        &batch.gains[i],
        &mut one.0,
        &mut one.1,
        &mut one.2,
        steps,
    );
}

/// A batch as a queue that the chunks of several threads take instances from: each instance is
/// claimed once (an atomic cursor), loaded into a lane, and written back when done. So the
/// threads' chunks stay full until the whole batch's queue runs dry, rather than each running
/// dry on its own share.
struct SharedBatch<'a> {
    params: &'a [crate::InstanceParams],
    disturbances: &'a [crate::state::Disturbance],
    gains: &'a [crate::Gains],
    states: *mut State,
    neural: *mut crate::NeuralState,
    metrics: *mut crate::Metrics,
    len: usize,
    /// Instance 0's state, the template of a parked lane.
    params_state0: State,
    next: AtomicUsize,
    _batch: PhantomData<&'a mut Batch>,
}

// SAFETY: the raw pointers are into the `&'a mut Batch`'s vectors, borrowed for `'a`, and each
// index is reached by one thread only: the one whose `claim` returned it.
unsafe impl Sync for SharedBatch<'_> {}

impl<'a> SharedBatch<'a> {
    fn new(batch: &'a mut Batch) -> Self {
        let len = batch.len();
        assert!(
            batch.params.len() == len
                && batch.disturbances.len() == len
                && batch.gains.len() == len
                && batch.neural.len() == len
                && batch.metrics.len() == len,
            "a batch's arrays have one entry per instance"
        );
        Self {
            params_state0: batch.states.first().copied().unwrap_or_default(),
            params: &batch.params,
            disturbances: &batch.disturbances,
            gains: &batch.gains,
            states: batch.states.as_mut_ptr(),
            neural: batch.neural.as_mut_ptr(),
            metrics: batch.metrics.as_mut_ptr(),
            len,
            next: AtomicUsize::new(0),
            _batch: PhantomData,
        }
    }

    /// The next unclaimed instance, if any; each index is returned once.
    fn claim(&self) -> Option<usize> {
        let i = self.next.fetch_add(1, Ordering::Relaxed);
        (i < self.len).then_some(i)
    }

    /// Instance `i`'s data. `i` must be one this thread claimed.
    fn get(&self, i: usize) -> Instance {
        assert!(i < self.len);
        // SAFETY: in bounds; only the claiming thread touches index i.
        unsafe {
            (
                *self.states.add(i),
                *self.neural.add(i),
                *self.metrics.add(i),
            )
        }
    }

    /// Writes instance `i`'s data back. `i` must be one this thread claimed.
    fn put(&self, i: usize, (state, neural, metrics): Instance) {
        assert!(i < self.len);
        // SAFETY: as in `get`.
        unsafe {
            *self.states.add(i) = state;
            *self.neural.add(i) = neural;
            *self.metrics.add(i) = metrics;
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512dq,avx512bw,avx2,fma")]
fn run_queue_avx512(c: &ModelConsts, terrains: &TerrainSet, batch: &SharedBatch<'_>, steps: u32) {
    // FMA is enabled for the compiler's instruction choice only: Rust never contracts a·b + c,
    // so the arithmetic stays the scalar path's, operation for operation.
    run_queue::<CHUNK_LANES>(c, terrains, batch, steps);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn run_queue_avx2(c: &ModelConsts, terrains: &TerrainSet, batch: &SharedBatch<'_>, steps: u32) {
    run_queue::<CHUNK_LANES>(c, terrains, batch, steps);
}

fn run_queue_base(c: &ModelConsts, terrains: &TerrainSet, batch: &SharedBatch<'_>, steps: u32) {
    run_queue::<CHUNK_LANES>(c, terrains, batch, steps);
}

/// Runs one chunk's queue over `batch` on this thread, on the path of `width` (supported).
fn run_queue_on(
    c: &ModelConsts,
    terrains: &TerrainSet,
    batch: &SharedBatch<'_>,
    steps: u32,
    width: LaneWidth,
) {
    match width {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the caller checked `supported()`: the CPU has AVX-512F (and so AVX2 and FMA) …
        LaneWidth::Avx512 => unsafe { run_queue_avx512(c, terrains, batch, steps) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: … or AVX2.
        LaneWidth::Avx2 => unsafe { run_queue_avx2(c, terrains, batch, steps) },
        _ => run_queue_base(c, terrains, batch, steps),
    }
}

/// [`step_batch_lanes`] on the calling thread alone, as one chunk's queue (for timing a path, see
/// [`crate::simd_pick`]). `width` must be a supported lane path (else the SSE2 one runs).
pub fn step_batch_lanes_here(
    c: &ModelConsts,
    terrains: &TerrainSet,
    batch: &mut Batch,
    steps: u32,
    width: LaneWidth,
) {
    let width = if width.supported() && width != LaneWidth::Scalar {
        width
    } else {
        LaneWidth::Sse2
    };
    run_queue_on(c, terrains, &SharedBatch::new(batch), steps, width);
}

/// Chunks that take instances from one batch's queue: one per thread of the current pool, but
/// no more than keep two chunks' worth of instances each (a chunk with fewer runs half empty).
/// Sharing one queue, no thread waits on another's share of long episodes.
fn queue_workers(n: usize, lanes: usize) -> usize {
    let threads = rayon::current_num_threads().max(1);
    threads.min(n.div_ceil(2 * lanes)).max(1)
}

/// Steps every instance of `batch` by `steps` steps (frozen instances stay as they are) on the
/// lane-batched path of `width`, in parallel on the current rayon pool. Bitwise the same result
/// as [`crate::step_batch`]. `width` must be [`LaneWidth::supported`] (an unsupported one runs
/// the widest supported instead).
pub fn step_batch_lanes(
    c: &ModelConsts,
    terrains: &TerrainSet,
    batch: &mut Batch,
    steps: u32,
    width: LaneWidth,
) {
    let width = if width.supported() {
        width
    } else {
        LaneWidth::detect()
    };
    if width == LaneWidth::Scalar {
        crate::step_batch(c, terrains, batch, steps);
        return;
    }
    let workers = queue_workers(batch.len(), width.lanes());
    let shared = SharedBatch::new(batch);
    (0..workers)
        .into_par_iter()
        .for_each(|_| run_queue_on(c, terrains, &shared, steps, width));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::REFLEX_ALL;
    use crate::gains::GainLanes;
    use crate::real::Real;
    use crate::state::{MetricsOf, NeuralOf, ParamsOf, StateOf};

    #[test]
    fn lane_structs_are_their_instances_widened() {
        assert_eq!(size_of::<StateOf<Lanes<8>>>(), 8 * size_of::<State>());
        assert_eq!(
            size_of::<NeuralOf<Lanes<16>>>(),
            16 * size_of::<crate::NeuralState>()
        );
        assert_eq!(
            size_of::<MetricsOf<Lanes<4>>>(),
            4 * size_of::<crate::Metrics>()
        );
        assert_eq!(
            size_of::<ParamsOf<U32Lanes<8>>>(),
            8 * size_of::<crate::InstanceParams>()
        );
        assert_eq!(
            size_of::<GainLanes<Lanes<8>>>(),
            8 * size_of::<crate::Gains>()
        );
        assert_eq!(size_of::<GainLanes<f32>>(), size_of::<crate::Gains>());
        let n = crate::NeuralState {
            u_e: [1.0, 2.0, 3.0, 4.0],
            knee_phase: [5.0, 6.0, 7.0, 8.0],
            sensed: [9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0],
            ..Default::default()
        };
        assert_eq!(n.words().len(), 35);
        assert_eq!(n.words()[3], 4.0);
        assert_eq!(n.words()[27], 8.0);
        assert_eq!(n.words()[34], 15.0);
    }

    #[test]
    fn transposition_round_trips_and_places_fields() {
        let g = crate::Gains {
            k_tr: 3.25,
            ..Default::default()
        };
        let mut chunk: GainLanes<Lanes<8>> = bytemuck::Zeroable::zeroed();
        put_lane(&mut chunk, 8, 5, &g.lanes());
        assert_eq!(chunk.k_tr.lane(5), 3.25);
        assert_eq!(chunk.k_tr.lane(4), 0.0);
        assert_eq!(chunk.u0.lane(5), g.u0);
        let mut back: GainLanes<f32> = bytemuck::Zeroable::zeroed();
        take_lane(&chunk, 8, 5, &mut back);
        assert_eq!(back, g.lanes());
        let p = crate::InstanceParams {
            terrain: 7,
            controller: 2,
            flags: 1,
            reflexes: REFLEX_ALL,
        };
        let mut pc: ParamsOf<U32Lanes<4>> = bytemuck::Zeroable::zeroed();
        put_lane(&mut pc, 4, 3, &p);
        assert_eq!(pc.reflexes.0, [0, 0, 0, REFLEX_ALL]);
        assert_eq!(pc.terrain.0[3], 7);
    }

    #[test]
    fn a_chunk_with_few_live_lanes_finishes_them_on_the_scalar_path_bitwise() {
        let c = ModelConsts::from_model(&crate::Model::default());
        let set = TerrainSet::pack(&[
            terrains::Profile::flat(),
            terrains::Profile::from_spec("step:0.03").unwrap(),
        ]);
        let params = crate::InstanceParams {
            terrain: 0,
            controller: crate::ControllerKind::Cpg as u32,
            flags: 0,
            reflexes: REFLEX_ALL,
        };
        let n = 40;
        let starts = crate::starts::instance_starts(3, n);
        let setups = crate::episode::standing_setups(
            &c,
            &set,
            params,
            crate::Gains::default(),
            &starts,
            |i| (i % 2) as u32,
        );
        let mut lanes = Batch::from_setups(&setups);
        // All but 4 start frozen: within a few chunk steps the queue is dry with 4 live lanes.
        for (i, s) in lanes.states.iter_mut().enumerate() {
            if i % 13 != 0 {
                s.status = crate::state::STATUS_FELL;
            }
        }
        let mut scalar = lanes.clone();
        for width in [LaneWidth::Sse2, LaneWidth::detect()] {
            let mut b = lanes.clone();
            step_batch_lanes_here(&c, &set, &mut b, 3000, width);
            crate::step_batch(&c, &set, &mut scalar, 3000);
            assert_eq!(b.results(), scalar.results(), "{width:?}");
            scalar = lanes.clone();
            let moved = b.states.iter().filter(|s| s.steps == 3000).count();
            assert_eq!(moved, 4, "the live instances ran every step");
        }
    }

    #[test]
    fn the_cpu_backend_steps_lanes_by_default() {
        let b = crate::CpuBackend::new();
        assert_eq!(b.lanes(), LaneWidth::auto());
        assert_ne!(b.lanes(), LaneWidth::Scalar);
        assert_eq!(b.lanes().lanes(), CHUNK_LANES);
        let s = crate::CpuBackend::new().with_lanes(LaneWidth::Scalar);
        assert_eq!(s.lanes().lanes(), 1);
        for w in [
            LaneWidth::Scalar,
            LaneWidth::Sse2,
            LaneWidth::Avx2,
            LaneWidth::Avx512,
        ] {
            assert_eq!(LaneWidth::from_name(w.name()), Some(w));
        }
    }

    #[test]
    fn a_batch_gets_a_chunk_per_thread_while_it_fills_two_chunks_each() {
        let threads = rayon::current_num_threads();
        assert_eq!(queue_workers(1, 16), 1);
        assert_eq!(queue_workers(32, 16), 1);
        assert_eq!(queue_workers(33, 16), 2.min(threads));
        assert_eq!(queue_workers(100_000, 16), threads);
    }
}
