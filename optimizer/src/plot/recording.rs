//! The recording of one instance (`simulate --record FILE.mcap`): stepping it with every step's
//! measurements kept ([`samples_of`]), and writing them as MCAP ([`write_mcap`]: zstd chunks,
//! JSON-schema channels, Foxglove's `foxglove.SceneUpdate` for the robot and the terrain, the
//! sensed signals with the gains the schedule moves) with a provenance metadata record.

use std::collections::BTreeMap;
use std::io::Cursor;

use engine::model::{COORDINATE_NAMES, LEG_NAMES};
use engine::senses::{SIGNALS, SignalId};
use engine::state::foot_slot;
use engine::terrains::{Profile, TerrainSet};
use engine::{EpisodeResult, EpisodeSetup, Gains, ModelConsts, NLEGS, State, TerrainView, step};
use serde_json::{Value, json};

use super::{Sample, supporting};

/// The samples of one instance's observed run ([`engine::Backend::trace`] with a snapshot after
/// every step): one per step taken (a step the engine discarded as diverged, and steps after the
/// instance froze, are not kept), each with the run's own state after it. The step's forces,
/// torques and feeds are those of the CPU reference step taken from the run's state before it:
/// on the CPU backend the very step of the run, on the GPU the reference's evaluation of the
/// GPU's state (equal within the parity tests' tolerances).
pub fn samples_of(
    c: &ModelConsts,
    set: &TerrainSet,
    setup: &EpisodeSetup,
    trace: &[EpisodeResult],
) -> Vec<Sample> {
    let terrain = TerrainView::of(set, setup.params.terrain as usize);
    // The inputs in the step's form once; each sample steps from the run's state before it.
    let start = setup.data(&terrain);
    let mut before = (start.state, start.neural, start.metrics);
    let mut samples = Vec::with_capacity(trace.len());
    for r in trace {
        if r.state.steps == before.0.steps {
            continue;
        }
        let mut d = start;
        (d.state, d.neural, d.metrics) = before;
        let report = step(c, &mut d);
        samples.push(Sample {
            state: r.state,
            neural: r.neural,
            report,
        });
        before = (r.state, r.neural, r.metrics);
    }
    samples
}

fn object_schema(title: &str, properties: Value) -> Vec<u8> {
    serde_json::to_vec(&json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "type": "object",
        "properties": properties,
    }))
    .expect("a schema serialises")
}

fn per_leg_schema(title: &str, fields: &[&str]) -> Vec<u8> {
    let mut leg = serde_json::Map::new();
    leg.insert("leg".into(), json!({"type": "string"}));
    for f in fields {
        leg.insert((*f).into(), json!({"type": "number"}));
    }
    object_schema(
        title,
        json!({
            "t": {"type": "number", "description": "s"},
            "legs": {"type": "array", "items": {"type": "object", "properties": leg}},
        }),
    )
}

/// The JSON schema of Foxglove's `foxglove.SceneUpdate` (the members this file uses: cubes and
/// lines), as Foxglove's schema registry defines them.
fn scene_update_schema() -> Vec<u8> {
    let vec3 = json!({"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}});
    let quat = json!({"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}, "w": {"type": "number"}}});
    let color = json!({"type": "object", "properties": {"r": {"type": "number"}, "g": {"type": "number"}, "b": {"type": "number"}, "a": {"type": "number"}}});
    let pose = json!({"type": "object", "properties": {"position": vec3, "orientation": quat}});
    let time = json!({"type": "object", "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}});
    let cube =
        json!({"type": "object", "properties": {"pose": pose, "size": vec3, "color": color}});
    let line = json!({"type": "object", "properties": {
        "type": {"type": "integer", "description": "0 LINE_STRIP, 1 LINE_LOOP, 2 LINE_LIST"},
        "pose": pose, "thickness": {"type": "number"}, "scale_invariant": {"type": "boolean"},
        "points": {"type": "array", "items": vec3}, "color": color,
        "colors": {"type": "array", "items": color}, "indices": {"type": "array", "items": {"type": "integer"}}}});
    let entity = json!({"type": "object", "properties": {
        "timestamp": time, "frame_id": {"type": "string"}, "id": {"type": "string"},
        "lifetime": time, "frame_locked": {"type": "boolean"},
        "metadata": {"type": "array", "items": {"type": "object", "properties": {"key": {"type": "string"}, "value": {"type": "string"}}}},
        "arrows": {"type": "array"}, "cubes": {"type": "array", "items": cube}, "spheres": {"type": "array"},
        "cylinders": {"type": "array"}, "lines": {"type": "array", "items": line}, "triangles": {"type": "array"},
        "texts": {"type": "array"}, "models": {"type": "array"}}});
    serde_json::to_vec(&json!({
        "title": "foxglove.SceneUpdate",
        "description": "An update to the entities displayed in a 3D scene",
        "$comment": "Generated from Foxglove's schema for foxglove.SceneUpdate",
        "type": "object",
        "properties": {
            "deletions": {"type": "array", "items": {"type": "object", "properties": {"timestamp": time, "type": {"type": "integer"}, "id": {"type": "string"}}}},
            "entities": {"type": "array", "items": entity},
        },
    }))
    .expect("a schema serialises")
}

fn stamp(t_ns: u64) -> Value {
    json!({"sec": t_ns / 1_000_000_000, "nsec": t_ns % 1_000_000_000})
}

fn p3(x: f32, y: f32, z: f32) -> Value {
    json!({"x": x, "y": y, "z": z})
}

fn entity(id: &str, t_ns: u64, cubes: Vec<Value>, lines: Vec<Value>) -> Value {
    json!({
        "timestamp": stamp(t_ns), "frame_id": "world", "id": id, "lifetime": stamp(0),
        "frame_locked": false, "metadata": [], "arrows": [], "cubes": cubes, "spheres": [],
        "cylinders": [], "lines": lines, "triangles": [], "texts": [], "models": [],
    })
}

fn line(points: Vec<Value>, color: [f32; 4], thickness: f32) -> Value {
    json!({
        "type": 0,
        "pose": {"position": p3(0.0, 0.0, 0.0), "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}},
        "thickness": thickness, "scale_invariant": false, "points": points,
        "color": {"r": color[0], "g": color[1], "b": color[2], "a": color[3]},
        "colors": [], "indices": [],
    })
}

/// The robot drawn in 3-D (the plane is x–z; left legs at y = +0.12, right at −0.12), and while a
/// push acts, a red line from the trunk's centre along it (1 cm per newton).
fn robot_scene(c: &ModelConsts, s: &State, push_force: f32, t_ns: u64) -> Value {
    let kin = engine::kinematics::kinematics(c, &s.q, &s.qd);
    let pitch = kin.pitch;
    // Counter-clockwise in x–z (nose up) is a rotation about −y.
    let orientation =
        json!({"x": 0.0, "y": -(0.5 * pitch).sin(), "z": 0.0, "w": (0.5 * pitch).cos()});
    let trunk = json!({
        "pose": {"position": p3(kin.base.x, 0.0, kin.base.y), "orientation": orientation},
        "size": p3(2.0 * c.trunk_half_length, 0.24, 2.0 * c.trunk_half_height),
        "color": {"r": 0.3, "g": 0.45, "b": 0.7, "a": 0.9},
    });
    let legs = (0..NLEGS)
        .map(|i| {
            let l = &kin.legs[i];
            let y = if i % 2 == 0 { 0.12 } else { -0.12 };
            let color = if i % 2 == 0 {
                [0.9, 0.4, 0.1, 1.0]
            } else {
                [0.1, 0.6, 0.3, 1.0]
            };
            line(
                vec![
                    p3(l.hip.x, y, l.hip.y),
                    p3(l.knee.x, y, l.knee.y),
                    p3(l.foot.x, y, l.foot.y),
                ],
                color,
                0.015,
            )
        })
        .collect::<Vec<_>>();
    let mut lines = legs;
    if push_force != 0.0 {
        let (x, z) = (kin.base.x, kin.base.y);
        lines.push(line(
            vec![p3(x, 0.0, z), p3(x + 0.01 * push_force, 0.0, z)],
            [0.9, 0.1, 0.1, 1.0],
            0.02,
        ));
    }
    json!({"deletions": [], "entities": [entity("robot", t_ns, vec![trunk], lines)]})
}

/// The terrain's profile as a line, from 1 m behind the start to 1 m past the goal.
fn terrain_scene(profile: &Profile, t_ns: u64) -> Value {
    let (lo, hi) = (-1.0, profile.goal_x + 1.0);
    let mut points: Vec<Value> = Vec::new();
    for v in &profile.vertices {
        let x = v.x.clamp(lo, hi);
        points.push(p3(x, 0.0, v.z));
    }
    json!({"deletions": [], "entities": [entity("terrain", t_ns, vec![], vec![line(points, [0.5, 0.5, 0.5, 1.0], 0.01)])]})
}

/// The `/signals` message of one sample: every sensed signal after the step, and each gain that
/// `table`'s schedule or blend moves as the controller ran it, beside the table's own value.
pub fn signals_message(sample: &Sample, table: &Gains) -> Value {
    let sensed: serde_json::Map<String, Value> = SignalId::ALL
        .iter()
        .map(|&s| (s.to_string(), json!(sample.neural.sensed[s as usize])))
        .collect();
    let ran: &[f32] = bytemuck::cast_slice(std::slice::from_ref(&sample.report.gains));
    let own: &[f32] = bytemuck::cast_slice(std::slice::from_ref(table));
    let (mut scheduled, mut base) = (serde_json::Map::new(), serde_json::Map::new());
    for g in table.moved_gains() {
        scheduled.insert(g.to_string(), json!(ran[g as usize]));
        base.insert(g.to_string(), json!(own[g as usize]));
    }
    json!({"t": sample.state.time, "sensed": sensed, "scheduled": scheduled, "table": base})
}

/// The `/signals` channel's schema: each signal with its unit and filter named.
fn signals_schema() -> Vec<u8> {
    let sensed: serde_json::Map<String, Value> = SIGNALS
        .iter()
        .map(|s| {
            let what = format!("{}, time constant {} s", s.unit, s.tau);
            (
                s.name.to_string(),
                json!({"type": "number", "description": what}),
            )
        })
        .collect();
    let gains = json!({"type": "object", "additionalProperties": {"type": "number"}});
    object_schema(
        "quadcpg.Signals",
        json!({
            "t": {"type": "number", "description": "s"},
            "sensed": {"type": "object", "properties": sensed},
            "scheduled": gains.clone(),
            "table": gains,
        }),
    )
}

/// Writes the samples of instance 0 (every `stride`-th step, and the last metrics) as MCAP;
/// `table` is the gain table it ran (its `/signals` channel names the gains it moves).
pub fn write_mcap(
    c: &ModelConsts,
    profile: &Profile,
    table: &Gains,
    samples: &[Sample],
    stride: usize,
    provenance: &BTreeMap<String, String>,
    metrics_json: &Value,
) -> Result<Vec<u8>, mcap::McapError> {
    use mcap::records::{MessageHeader, Metadata};
    let mut buf = Cursor::new(Vec::new());
    let opts = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .profile("")
        .library(format!("quadcpg {}", env!("CARGO_PKG_VERSION")));
    let mut w = opts.create(&mut buf)?;
    let no_meta = BTreeMap::new();
    let channel = |w: &mut mcap::Writer<&mut Cursor<Vec<u8>>>,
                   topic: &str,
                   name: &str,
                   schema: Vec<u8>|
     -> Result<u16, mcap::McapError> {
        let sid = w.add_schema(name, "jsonschema", &schema)?;
        w.add_channel(sid, topic, "json", &no_meta)
    };
    let body = channel(
        &mut w,
        "/body",
        "quadcpg.Body",
        object_schema(
            "quadcpg.Body",
            json!({
        "t": {"type": "number"}, "x": {"type": "number"}, "z": {"type": "number"}, "pitch": {"type": "number"},
        "vx": {"type": "number"}, "vz": {"type": "number"}, "pitch_rate": {"type": "number"}}),
        ),
    )?;
    let joints = channel(
        &mut w,
        "/joints",
        "quadcpg.Joints",
        object_schema(
            "quadcpg.Joints",
            json!({
        "t": {"type": "number"}, "angle": {"type": "object"}, "velocity": {"type": "object"}}),
        ),
    )?;
    let cpg = channel(
        &mut w,
        "/cpg",
        "quadcpg.Cpg",
        per_leg_schema(
            "quadcpg.Cpg",
            &["u_e", "u_f", "v_e", "v_f", "y_e", "y_f", "ntr"],
        ),
    )?;
    let reflexes = channel(
        &mut w,
        "/reflexes",
        "quadcpg.Reflexes",
        per_leg_schema(
            "quadcpg.Reflexes",
            &[
                "feed_e",
                "feed_f",
                "tendon",
                "extensor_response",
                "flexor_response",
            ],
        ),
    )?;
    let contacts = channel(
        &mut w,
        "/contacts",
        "quadcpg.Contacts",
        per_leg_schema(
            "quadcpg.Contacts",
            &[
                "fx",
                "fz",
                "foot_contact",
                "supporting",
                "hip_torque",
                "knee_torque",
            ],
        ),
    )?;
    let push = channel(
        &mut w,
        "/push",
        "quadcpg.Push",
        object_schema(
            "quadcpg.Push",
            json!({
                "t": {"type": "number"},
                "force_n": {"type": "number", "description": "the push's horizontal force on the trunk, N (0 outside its window)"},
                "active": {"type": "boolean"},
            }),
        ),
    )?;
    let signals = channel(&mut w, "/signals", "quadcpg.Signals", signals_schema())?;
    let scene = channel(
        &mut w,
        "/scene",
        "foxglove.SceneUpdate",
        scene_update_schema(),
    )?;
    let metrics = channel(
        &mut w,
        "/metrics",
        "quadcpg.Metrics",
        object_schema("quadcpg.Metrics", json!({})),
    )?;
    let mut seq = 0u32;
    let mut write = |w: &mut mcap::Writer<&mut Cursor<Vec<u8>>>,
                     ch: u16,
                     t_ns: u64,
                     v: &Value|
     -> Result<(), mcap::McapError> {
        seq += 1;
        let header = MessageHeader {
            channel_id: ch,
            sequence: seq,
            log_time: t_ns,
            publish_time: t_ns,
        };
        // A `Value` always serialises (non-finite numbers are already `null` in it).
        let bytes = serde_json::to_vec(v).expect("a JSON value serialises");
        w.write_to_known_channel(&header, &bytes)?;
        Ok(())
    };
    write(&mut w, scene, 0, &terrain_scene(profile, 0))?;
    for (n, s) in samples.iter().enumerate() {
        if n % stride != 0 {
            continue;
        }
        let t = s.state.time;
        let t_ns = (f64::from(t) * 1e9).round() as u64;
        let q = &s.state.q;
        let qd = &s.state.qd;
        write(
            &mut w,
            body,
            t_ns,
            &json!({"t": t, "x": q[0], "z": q[1], "pitch": q[2], "vx": qd[0], "vz": qd[1], "pitch_rate": qd[2]}),
        )?;
        let angle: serde_json::Map<String, Value> = COORDINATE_NAMES[3..]
            .iter()
            .zip(&q[3..])
            .map(|(k, v)| ((*k).to_string(), json!(v)))
            .collect();
        let velocity: serde_json::Map<String, Value> = COORDINATE_NAMES[3..]
            .iter()
            .zip(&qd[3..])
            .map(|(k, v)| ((*k).to_string(), json!(v)))
            .collect();
        write(
            &mut w,
            joints,
            t_ns,
            &json!({"t": t, "angle": angle, "velocity": velocity}),
        )?;
        let n_ = &s.neural;
        let f = &s.report.feeds;
        let legs_cpg: Vec<Value> = (0..NLEGS).map(|i| json!({
            "leg": LEG_NAMES[i], "u_e": n_.u_e[i], "u_f": n_.u_f[i], "v_e": n_.v_e[i], "v_f": n_.v_f[i],
            "y_e": n_.u_e[i].max(0.0), "y_f": n_.u_f[i].max(0.0), "ntr": f.ntr[i]})).collect();
        write(&mut w, cpg, t_ns, &json!({"t": t, "legs": legs_cpg}))?;
        let legs_refl: Vec<Value> = (0..NLEGS).map(|i| json!({
            "leg": LEG_NAMES[i], "feed_e": f.extensor[i], "feed_f": f.flexor[i], "tendon": f.tendon[i],
            "extensor_response": f.extensor_response[i], "flexor_response": f.flexor_response[i]})).collect();
        write(&mut w, reflexes, t_ns, &json!({"t": t, "legs": legs_refl}))?;
        let legs_contact: Vec<Value> = (0..NLEGS)
            .map(|i| {
                let force = s.report.contact.leg_force(i);
                json!({"leg": LEG_NAMES[i], "fx": force.x, "fz": force.y,
                "foot_contact": (s.report.contact.contacts >> foot_slot(i) & 1) as f32,
                "supporting": supporting(s, i) as u8 as f32,
                "hip_torque": s.report.torque[i][0], "knee_torque": s.report.torque[i][1]})
            })
            .collect();
        write(
            &mut w,
            contacts,
            t_ns,
            &json!({"t": t, "legs": legs_contact}),
        )?;
        let force = s.report.push_force;
        write(
            &mut w,
            push,
            t_ns,
            &json!({"t": t, "force_n": force, "active": force != 0.0}),
        )?;
        write(&mut w, signals, t_ns, &signals_message(s, table))?;
        write(&mut w, scene, t_ns, &robot_scene(c, &s.state, force, t_ns))?;
    }
    let t_end = samples
        .last()
        .map_or(0, |s| (f64::from(s.state.time) * 1e9).round() as u64);
    write(&mut w, metrics, t_end, metrics_json)?;
    w.write_metadata(&Metadata {
        name: "provenance".into(),
        metadata: provenance.clone(),
    })?;
    w.finish()?;
    drop(w);
    Ok(buf.into_inner())
}
