//! `simulate --animate FILE.svg`: a self-contained animated SVG of instance 0 walking over its
//! terrain, for any browser (SMIL `<animate>`, no script). The trunk and each leg are one
//! polygon or polyline whose `points` are animated through keyframes taken every
//! [`FRAME_S`] of the trace; the view follows the trunk. Every keyframe is a state of the trace:
//! the root carries `data-frame-times` (s) and `data-frame-steps` (the trace row of each
//! keyframe), so that a reader or a test can map a frame back to its row.
//!
//! Beside the robot, in the view's top-left corner, a bar per sensed signal (its value over its
//! scale, from a centre line) and per gain the table's schedule or blend moves (its value within
//! its bounds, the table's own value ticked): each bar carries its name and scale so that its
//! keyframes map back to the trace's `sensed_*` and `gain_*` columns.

use std::fmt::Write as _;

use engine::kinematics::{kinematics, trunk_corner};
use engine::model::NLEGS;
use engine::senses::SIGNALS;
use engine::terrains::Profile;
use engine::{Gains, ModelConsts};

use super::{Sample, escape};

/// s between keyframes (25 frames per second of simulated time, played in real time).
pub const FRAME_S: f32 = 0.04;
/// m: the width of the view that follows the trunk.
const VIEW_W: f32 = 1.6;
/// m: the height of the view.
const VIEW_H: f32 = 0.8;

/// m (in the view's units): a full bar's length (a signal at its scale, a gain at its upper bound).
pub const BAR_W: f32 = 0.3;
/// m: where the bars start, right of their labels (a signal's centre line is half a bar on).
pub const BAR_X: f32 = 0.19;
/// m: the rows of the bars, top to bottom.
const BAR_ROW: f32 = 0.03;

/// Leg names in leg order, with their stroke colours (fore legs blue, hind legs red; the far
/// side lighter).
const LEGS: [(&str, &str); NLEGS] = [
    ("LF", "#1f5fbf"),
    ("RF", "#8fb3ea"),
    ("LH", "#bf3f1f"),
    ("RH", "#eaa08f"),
];

/// The keyframes' trace rows: every `stride`-th step, `stride` = FRAME_S / dt.
pub fn frame_rows(samples: usize, dt: f32) -> Vec<usize> {
    let stride = ((FRAME_S / dt).round() as usize).max(1);
    (0..samples).step_by(stride).collect()
}

fn pt(s: &mut String, x: f32, z: f32) {
    // SVG's y axis points down: y = -z.
    let _ = write!(s, "{:.4},{:.4} ", x, -z);
}

/// The animated SVG of `samples` (one per step of instance 0) over `profile`, run with `table`.
pub fn animation_svg(
    c: &ModelConsts,
    profile: &Profile,
    table: &Gains,
    samples: &[Sample],
    title: &str,
) -> String {
    let rows = frame_rows(samples.len(), c.dt);
    let n = rows.len().max(1);
    let dur = n as f32 * FRAME_S;
    let mut trunk = Vec::with_capacity(n);
    let mut legs: Vec<Vec<String>> = (0..NLEGS).map(|_| Vec::with_capacity(n)).collect();
    let mut views = Vec::with_capacity(n);
    // The view's top-left corner per keyframe (the bars follow it).
    let mut corners = Vec::with_capacity(n);
    // The push, while it acts: a red line from the trunk's centre along it (2 mm per newton).
    let mut push = Vec::with_capacity(n);
    let mut pushed_frames = Vec::new();
    for (k, &r) in rows.iter().enumerate() {
        let st = &samples[r].state;
        let kin = kinematics(c, &st.q, &st.qd);
        let f = samples[r].report.push_force;
        let mut p = String::new();
        pt(&mut p, kin.base.x, kin.base.y);
        pt(&mut p, kin.base.x + 0.002 * f, kin.base.y);
        push.push(p.trim_end().to_string());
        if f != 0.0 {
            pushed_frames.push(k.to_string());
        }
        let mut p = String::new();
        for j in [0, 2, 3, 1] {
            let v = trunk_corner(c, &kin, j);
            pt(&mut p, v.x, v.y);
        }
        trunk.push(p.trim_end().to_string());
        for (i, leg) in kin.legs.iter().enumerate() {
            let mut p = String::new();
            for v in [leg.hip, leg.knee, leg.foot] {
                pt(&mut p, v.x, v.y);
            }
            legs[i].push(p.trim_end().to_string());
        }
        let (x, z) = (st.q[0], profile.height_at(st.q[0]));
        let corner = (x - 0.5 * VIEW_W, -(z + 0.6 * VIEW_H));
        views.push(format!("{:.4} {:.4} {VIEW_W} {VIEW_H}", corner.0, corner.1));
        corners.push(corner);
    }
    let times: Vec<String> = rows
        .iter()
        .map(|&r| format!("{:.4}", samples[r].state.time))
        .collect();
    let steps: Vec<String> = rows.iter().map(|r| r.to_string()).collect();
    let mut s = String::new();
    let first_view = views
        .first()
        .cloned()
        .unwrap_or_else(|| format!("-0.8 -0.6 {VIEW_W} {VIEW_H}"));
    let _ = writeln!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"960\" height=\"480\" viewBox=\"{first_view}\" \
         data-frame-s=\"{FRAME_S}\" data-frame-times=\"{}\" data-frame-steps=\"{}\">",
        times.join(" "),
        steps.join(" ")
    );
    let _ = writeln!(s, "<title>{}</title>", escape(title));
    let anim = |attr: &str, values: &[String]| {
        format!(
            "<animate attributeName=\"{attr}\" dur=\"{dur:.3}s\" repeatCount=\"indefinite\" values=\"{}\"/>",
            values.join(";")
        )
    };
    if views.len() > 1 {
        let _ = writeln!(s, "{}", anim("viewBox", &views));
    }
    // The sky and the ground: the profile closed below its lowest point.
    let lo = profile.vertices.iter().map(|v| v.z).fold(0.0f32, f32::min) - 1.0;
    let (x0, x1) = (
        profile.vertices.first().map_or(-1.0, |v| v.x).min(-2.0),
        profile
            .vertices
            .last()
            .map_or(1.0, |v| v.x)
            .max(profile.goal_x + 3.0),
    );
    let _ = writeln!(
        s,
        "<rect x=\"{x0}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"#f4f8fc\"/>",
        -(lo + 4.0),
        x1 - x0,
        4.0 - lo
    );
    let mut ground = String::new();
    pt(&mut ground, x0, profile.height_at(x0));
    for v in &profile.vertices {
        pt(&mut ground, v.x, v.z);
    }
    pt(&mut ground, x1, profile.height_at(x1));
    pt(&mut ground, x1, lo);
    pt(&mut ground, x0, lo);
    let _ = writeln!(
        s,
        "<polygon id=\"ground\" points=\"{}\" fill=\"#b9a88f\" stroke=\"#6b5b45\" stroke-width=\"0.004\"/>",
        ground.trim_end()
    );
    let gz = profile.height_at(profile.goal_x);
    let _ = writeln!(
        s,
        "<line id=\"goal\" x1=\"{g}\" y1=\"{:.4}\" x2=\"{g}\" y2=\"{:.4}\" stroke=\"#2a9d3f\" stroke-width=\"0.006\" stroke-dasharray=\"0.02 0.015\"/>",
        -gz,
        -(gz + 0.5),
        g = profile.goal_x
    );
    // Far-side legs first, so that the near side is drawn over the trunk.
    for i in [1, 3] {
        leg_line(&mut s, i, &legs[i], &anim);
    }
    let _ = writeln!(
        s,
        "<polygon id=\"trunk\" points=\"{}\" fill=\"#d8dee6\" stroke=\"#333\" stroke-width=\"0.005\">{}</polygon>",
        trunk.first().cloned().unwrap_or_default(),
        anim("points", &trunk)
    );
    for i in [0, 2] {
        leg_line(&mut s, i, &legs[i], &anim);
    }
    bars(&mut s, samples, &rows, &corners, table, &anim);
    if !pushed_frames.is_empty() {
        let _ = writeln!(
            s,
            "<polyline id=\"push\" data-push-frames=\"{}\" points=\"{}\" fill=\"none\" stroke=\"#d62828\" stroke-width=\"0.01\" stroke-linecap=\"round\">{}</polyline>",
            pushed_frames.join(" "),
            push.first().cloned().unwrap_or_default(),
            anim("points", &push)
        );
    }
    s.push_str("</svg>\n");
    s
}

fn leg_line(s: &mut String, i: usize, frames: &[String], anim: &dyn Fn(&str, &[String]) -> String) {
    let (name, colour) = LEGS[i];
    let _ = writeln!(
        s,
        "<polyline id=\"leg-{name}\" points=\"{}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"0.012\" stroke-linecap=\"round\" stroke-linejoin=\"round\">{}</polyline>",
        frames.first().cloned().unwrap_or_default(),
        anim("points", frames)
    );
}

/// The signals' and the moved gains' bars, in a group that follows the view's corner.
fn bars(
    s: &mut String,
    samples: &[Sample],
    rows: &[usize],
    corners: &[(f32, f32)],
    table: &Gains,
    anim: &dyn Fn(&str, &[String]) -> String,
) {
    let corner: Vec<String> = corners
        .iter()
        .map(|(x, y)| format!("{:.4},{:.4}", x + 0.02, y + 0.02))
        .collect();
    let moved = table.moved_gains();
    let rows_n = SIGNALS.len() + moved.len();
    let _ = writeln!(
        s,
        "<g id=\"bars\" font-family=\"sans-serif\" font-size=\"0.018\" transform=\"translate({})\">",
        corner.first().cloned().unwrap_or_else(|| "0,0".into())
    );
    if corner.len() > 1 {
        let _ = writeln!(
            s,
            "<animateTransform attributeName=\"transform\" type=\"translate\" dur=\"{:.3}s\" repeatCount=\"indefinite\" values=\"{}\"/>",
            corner.len() as f32 * FRAME_S,
            corner.join(";")
        );
    }
    let _ = writeln!(
        s,
        "<rect x=\"0\" y=\"0\" width=\"{:.3}\" height=\"{:.3}\" fill=\"#ffffff\" fill-opacity=\"0.75\"/>",
        BAR_X + BAR_W + 0.01,
        BAR_ROW * rows_n as f32 + 0.01
    );
    let label_x = 0.005;
    let bar_x = BAR_X;
    for (k, sig) in SIGNALS.iter().enumerate() {
        let y = 0.005 + BAR_ROW * k as f32;
        let centre = bar_x + 0.5 * BAR_W;
        // From the centre line: right for a positive value, left for a negative; at most half the
        // bar either way (the value clamped to its scale).
        let half: Vec<f32> = rows
            .iter()
            .map(|&r| {
                let v = samples[r].neural.sensed[sig.id as usize] / sig.scale;
                0.5 * BAR_W * v.clamp(-1.0, 1.0)
            })
            .collect();
        let xs: Vec<String> = half
            .iter()
            .map(|h| format!("{:.5}", centre + h.min(0.0)))
            .collect();
        let ws: Vec<String> = half.iter().map(|h| format!("{:.5}", h.abs())).collect();
        let _ = writeln!(
            s,
            "<text x=\"{label_x}\" y=\"{:.4}\">{}</text>",
            y + 0.016,
            escape(sig.name)
        );
        let _ = writeln!(
            s,
            "<line x1=\"{centre:.4}\" y1=\"{y:.4}\" x2=\"{centre:.4}\" y2=\"{:.4}\" stroke=\"#888\" stroke-width=\"0.002\"/>",
            y + 0.02
        );
        let _ = writeln!(
            s,
            "<rect id=\"bar-signal-{}\" data-signal=\"{}\" data-scale=\"{}\" x=\"{}\" y=\"{y:.4}\" width=\"{}\" height=\"0.02\" fill=\"#4a7bb7\">{}{}</rect>",
            sig.name,
            sig.name,
            sig.scale,
            xs.first().cloned().unwrap_or_default(),
            ws.first().cloned().unwrap_or_default(),
            anim("x", &xs),
            anim("width", &ws)
        );
    }
    let own: &[f32] = bytemuck::cast_slice(std::slice::from_ref(table));
    for (k, g) in moved.iter().enumerate() {
        let y = 0.005 + BAR_ROW * (SIGNALS.len() + k) as f32;
        let (lo, hi) = g.bounds();
        let frac = |v: f32| ((v - lo) / (hi - lo)).clamp(0.0, 1.0);
        let ws: Vec<String> = rows
            .iter()
            .map(|&r| {
                let ran: &[f32] =
                    bytemuck::cast_slice(std::slice::from_ref(&samples[r].report.gains));
                format!("{:.5}", BAR_W * frac(ran[*g as usize]))
            })
            .collect();
        let tick = bar_x + BAR_W * frac(own[*g as usize]);
        let _ = writeln!(
            s,
            "<text x=\"{label_x}\" y=\"{:.4}\">{}</text>",
            y + 0.016,
            escape(g.name())
        );
        let _ = writeln!(
            s,
            "<rect id=\"bar-gain-{g}\" data-gain=\"{g}\" data-bounds=\"{lo} {hi}\" x=\"{bar_x}\" y=\"{y:.4}\" width=\"{}\" height=\"0.02\" fill=\"#c0703a\">{}</rect>",
            ws.first().cloned().unwrap_or_default(),
            anim("width", &ws)
        );
        let _ = writeln!(
            s,
            "<line data-table=\"{g}\" x1=\"{tick:.4}\" y1=\"{:.4}\" x2=\"{tick:.4}\" y2=\"{:.4}\" stroke=\"#222\" stroke-width=\"0.003\"/>",
            y - 0.002,
            y + 0.022
        );
    }
    s.push_str("</g>\n");
}
