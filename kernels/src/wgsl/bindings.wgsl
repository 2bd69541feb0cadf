// The kernel's bindings and per-invocation globals. The struct declarations above are generated
// from the Rust structs (kernels/src/layout.rs).
//
// `terrain_points` holds every terrain's polyline vertices followed by every terrain's convex
// corners (one buffer for both, so one search function serves both): on the GPU a header's
// `corner_offset` counts from the start of this buffer (the host adds the number of vertices).

/// The model's constants, the same for every instance: named `c` as in the engine's stages.
@group(0) @binding(0) var<uniform> c: ModelConsts;
/// This dispatch: instance count and steps.
@group(0) @binding(1) var<uniform> run: RunParams;
@group(0) @binding(2) var<storage, read> params: array<InstanceParams>;
@group(0) @binding(3) var<storage, read> gains: array<Gains>;
@group(0) @binding(4) var<storage, read_write> states: array<State>;
@group(0) @binding(5) var<storage, read_write> neurals: array<NeuralState>;
@group(0) @binding(6) var<storage, read_write> metrics: array<Metrics>;
@group(0) @binding(7) var<storage, read> terrain_headers: array<TerrainHeader>;
@group(0) @binding(8) var<storage, read> terrain_points: array<Vertex>;
@group(0) @binding(9) var<storage, read> disturbances: array<Disturbance>;

/// This invocation's gain table as the file gave it (the engine's `gains`).
var<private> g_table: Gains;
/// Whether `g_table` has a schedule (`schedule_is_active()`, once per dispatch).
var<private> g_scheduled: bool;
/// Whether `g_table` has a blend (`blend_is_active()`, once per dispatch).
var<private> g_blended: bool;
/// This invocation's index: its blend is read from `gains[g_idx]`, not copied.
var<private> g_idx: u32;
/// The gains the controller runs on this step: `g_table`, scheduled by the sensed signals
/// (`schedule_gains`; the engine's `g: &GainLanes`).
var<private> g: Gains;
/// This invocation's disturbances: friction, payload, push (the engine's `disturbance`).
var<private> d: Disturbance;
/// This invocation's terrain (the engine's `TerrainView`).
var<private> terrain: TerrainHeader;

/// Set when a data-dependent loop ended before its condition said so. Mesa's llvmpipe
/// (lavapipe) ends every loop of an invocation once it has run 65535 iterations in all, and says
/// nothing; the host keeps each dispatch's steps under that (see `runner.rs`), and this flag is
/// the check that it did. The step in which it happened is not written back.
var<private> loop_cut: bool;

// Kernel-only `State::status` bit STATUS_LOOP_CUT (generated from `layout.rs`): this instance's
// dispatch was cut short by the device (see `loop_cut`); the host reports it as an error.
