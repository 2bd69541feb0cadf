//! SVG plots of one instance (hand-written SVG, no fonts needed), each with the CSV of its data
//! series beside it:
//! - `ntr_force.svg`/`.csv`: per leg, N_Tr and the force sensor's vertical force over time with
//!   the supporting phases shaded (the paper's Figs. 10–11);
//! - `gait.svg`/`.csv`: the gait diagram, a bar per leg while its foot is on the ground;
//! - `terrain.svg` and `path.csv`: the terrain with the trunk's path;
//! - `signals.svg`/`.csv`: the sensed signals over time, and each gain the table's schedule
//!   moves as the controller ran it (`engine::senses`, `engine::schedule`).
//!
//! Every data polyline carries `data-series` and its axis mapping (`data-x0`, `data-xs`, `data-y0`,
//! `data-ys`: screen = offset + scale·value), so a test can map its points back to the CSV.

use std::fmt::Write as _;

use engine::NLEGS;
use engine::model::COORDINATE_NAMES;
use engine::model::LEG_NAMES;
use engine::state::foot_slot;
use engine::terrains::Profile;

use engine::senses::SignalId;
use engine::{Gains, NeuralState, State, StepReport};

use super::chart::{Axis, polyline, range, text};
use super::csv_text::Csv;

/// One recorded step: the state after it and what it measured.
#[derive(Clone, Copy, Debug)]
pub struct Sample {
    /// Mechanical state after the step.
    pub state: State,
    /// Neural state after the step.
    pub neural: NeuralState,
    /// The step's forces, torques and feeds.
    pub report: StepReport,
}

/// Whether leg `i` is in its supporting phase in the paper's sense (Fig. 10: f_z < 0 in the
/// paper's sign, i.e. the ground carries the leg).
pub fn supporting(s: &Sample, leg: usize) -> bool {
    s.report.contact.leg_force(leg).y > engine::controller::SUPPORT_FORCE
}

/// At most this many points per plotted series.
pub const MAX_POINTS: usize = 2000;

/// A plot file: name and contents.
pub struct PlotFile {
    /// File name inside the plot directory.
    pub name: &'static str,
    /// Its contents.
    pub contents: String,
}

/// Every sample index to plot (evenly decimated to at most [`MAX_POINTS`]).
fn decimated(n: usize) -> Vec<usize> {
    let k = n.div_ceil(MAX_POINTS).max(1);
    (0..n).step_by(k).collect()
}

/// Figs. 10–11 style: per leg, N_Tr and f_z with the supporting phases shaded.
#[allow(clippy::needless_range_loop)]
fn ntr_force(samples: &[Sample]) -> (String, String) {
    let idx = decimated(samples.len());
    let t: Vec<f64> = idx
        .iter()
        .map(|&i| f64::from(samples[i].state.time))
        .collect();
    let mut header = vec!["time".to_string()];
    for leg in LEG_NAMES {
        header.extend([
            format!("{leg}_ntr"),
            format!("{leg}_fz"),
            format!("{leg}_supporting"),
        ]);
    }
    let mut csv = Csv::new(header);
    for (k, &i) in idx.iter().enumerate() {
        let s = &samples[i];
        let mut row = vec![t[k].to_string()];
        for leg in 0..NLEGS {
            row.extend([
                s.report.feeds.ntr[leg].to_string(),
                s.report.contact.leg_force(leg).y.to_string(),
                u8::from(supporting(s, leg)).to_string(),
            ]);
        }
        csv.row(row);
    }
    let csv = csv.text();
    let (w, panel_h, gap, left) = (1000.0, 90.0, 30.0, 70.0);
    let h = 40.0 + NLEGS as f64 * 2.0 * (panel_h + gap);
    let mut svg = terrains::svg::document(w, h, "");
    text(
        &mut svg,
        left,
        20.0,
        "N_Tr (N·m) and vertical force f_z (N) per leg; grey: supporting phase",
        14,
    );
    let trange = range(&t);
    for leg in 0..NLEGS {
        let ntr: Vec<f64> = idx
            .iter()
            .map(|&i| f64::from(samples[i].report.feeds.ntr[leg]))
            .collect();
        let fz: Vec<f64> = idx
            .iter()
            .map(|&i| f64::from(samples[i].report.contact.leg_force(leg).y))
            .collect();
        for (panel, (name, values, color)) in [("ntr", &ntr, "#c0392b"), ("fz", &fz, "#2c3e50")]
            .into_iter()
            .enumerate()
        {
            let top = 40.0 + (2 * leg + panel) as f64 * (panel_h + gap);
            let axis = Axis::new(
                (left, w - 20.0),
                (top, top + panel_h),
                trange,
                range(values),
            );
            // Shade the supporting phases.
            let mut start: Option<f64> = None;
            for (k, &i) in idx.iter().enumerate() {
                let sup = supporting(&samples[i], leg);
                match (sup, start) {
                    (true, None) => start = Some(t[k]),
                    (false, Some(s0)) => {
                        let _ = writeln!(
                            svg,
                            "<rect x=\"{:.2}\" y=\"{top}\" width=\"{:.2}\" height=\"{panel_h}\" fill=\"#ddd\"/>",
                            axis.x(s0),
                            axis.x(t[k]) - axis.x(s0)
                        );
                        start = None;
                    }
                    _ => {}
                }
            }
            if let Some(s0) = start {
                let _ = writeln!(
                    svg,
                    "<rect x=\"{:.2}\" y=\"{top}\" width=\"{:.2}\" height=\"{panel_h}\" fill=\"#ddd\"/>",
                    axis.x(s0),
                    axis.x(trange.1) - axis.x(s0)
                );
            }
            let _ = writeln!(
                svg,
                "<rect x=\"{left}\" y=\"{top}\" width=\"{}\" height=\"{panel_h}\" fill=\"none\" stroke=\"#888\"/>",
                w - 20.0 - left
            );
            let zero = axis.y(0.0).clamp(top, top + panel_h);
            let _ = writeln!(
                svg,
                "<line x1=\"{left}\" y1=\"{zero:.2}\" x2=\"{}\" y2=\"{zero:.2}\" stroke=\"#aaa\" stroke-dasharray=\"3,3\"/>",
                w - 20.0
            );
            polyline(
                &mut svg,
                &format!("{}_{name}", LEG_NAMES[leg]),
                axis,
                &t,
                values,
                color,
            );
            let (lo, hi) = range(values);
            text(
                &mut svg,
                5.0,
                top + 12.0,
                &format!(
                    "{} {}",
                    LEG_NAMES[leg],
                    if panel == 0 { "N_Tr" } else { "f_z" }
                ),
                12,
            );
            text(
                &mut svg,
                5.0,
                top + panel_h,
                &format!("{lo:.2}…{hi:.2}"),
                10,
            );
        }
    }
    let bottom = h - 8.0;
    text(
        &mut svg,
        left,
        bottom,
        &format!("time {:.2}–{:.2} s", trange.0, trange.1),
        12,
    );
    svg.push_str("</svg>\n");
    (svg, csv)
}

/// The gait diagram: per leg, the intervals its foot is on the ground.
fn gait(samples: &[Sample]) -> (String, String) {
    let mut csv = Csv::new(["leg", "start_s", "end_s"]);
    let mut bars: Vec<(usize, f64, f64)> = Vec::new();
    for leg in 0..NLEGS {
        let mut start: Option<f64> = None;
        for s in samples {
            let down = s.report.contact.contacts >> foot_slot(leg) & 1 == 1;
            let t = f64::from(s.state.time);
            match (down, start) {
                (true, None) => start = Some(t),
                (false, Some(t0)) => {
                    bars.push((leg, t0, t));
                    start = None;
                }
                _ => {}
            }
        }
        if let (Some(t0), Some(last)) = (start, samples.last()) {
            bars.push((leg, t0, f64::from(last.state.time)));
        }
    }
    for (leg, a, b) in &bars {
        csv.row([LEG_NAMES[*leg].to_string(), a.to_string(), b.to_string()]);
    }
    let csv = csv.text();
    let t_end = samples.last().map_or(1.0, |s| f64::from(s.state.time));
    let (w, row, left) = (1000.0, 30.0, 50.0);
    let h = 60.0 + NLEGS as f64 * row;
    let axis = Axis::new(
        (left, w - 20.0),
        (40.0, 40.0 + NLEGS as f64 * row),
        (0.0, t_end),
        (0.0, NLEGS as f64),
    );
    let mut svg = terrains::svg::document(w, h, "");
    text(
        &mut svg,
        left,
        20.0,
        "Gait diagram: bars while the foot is on the ground",
        14,
    );
    for (leg, a, b) in &bars {
        let y = 40.0 + *leg as f64 * row + 4.0;
        let _ = writeln!(
            svg,
            "<rect data-leg=\"{}\" data-start=\"{a}\" data-end=\"{b}\" x=\"{:.2}\" y=\"{y:.1}\" width=\"{:.2}\" height=\"{:.1}\" fill=\"#34495e\"/>",
            LEG_NAMES[*leg],
            axis.x(*a),
            (axis.x(*b) - axis.x(*a)).max(0.5),
            row - 8.0
        );
    }
    for (leg, name) in LEG_NAMES.iter().enumerate() {
        text(
            &mut svg,
            10.0,
            40.0 + leg as f64 * row + row * 0.65,
            name,
            12,
        );
    }
    text(&mut svg, left, h - 8.0, &format!("time 0–{t_end:.2} s"), 12);
    svg.push_str("</svg>\n");
    (svg, csv)
}

/// The sensed signals and the scheduled gains over time: a panel per signal, then a panel per
/// gain that `table`'s schedule moves (as the controller ran it, with the table's own value
/// dashed).
fn signals(samples: &[Sample], table: &Gains) -> (String, String) {
    let idx = decimated(samples.len());
    let t: Vec<f64> = idx
        .iter()
        .map(|&i| f64::from(samples[i].state.time))
        .collect();
    let moved = table.moved_gains();
    let table_words: &[f32] = bytemuck::cast_slice(std::slice::from_ref(table));
    let mut rows: Vec<(String, String, Vec<f64>, Option<f64>)> = Vec::new();
    for sig in SignalId::ALL {
        let v = idx
            .iter()
            .map(|&i| f64::from(samples[i].neural.sensed[sig as usize]))
            .collect();
        let label = format!("{sig} ({})", sig.signal().unit);
        rows.push((format!("sensed_{sig}"), label, v, None));
    }
    for &g in &moved {
        let v = idx
            .iter()
            .map(|&i| {
                let words: &[f32] =
                    bytemuck::cast_slice(std::slice::from_ref(&samples[i].report.gains));
                f64::from(words[g as usize])
            })
            .collect();
        let base = f64::from(table_words[g as usize]);
        rows.push((
            format!("gain_{g}"),
            format!("{g} (scheduled)"),
            v,
            Some(base),
        ));
    }
    let header = rows.iter().map(|(name, ..)| name.to_string());
    let mut csv = Csv::new(std::iter::once("time".to_string()).chain(header));
    for (k, tk) in t.iter().enumerate() {
        let values = rows.iter().map(|(_, _, v, _)| v[k].to_string());
        csv.row(std::iter::once(tk.to_string()).chain(values));
    }
    let csv = csv.text();
    let (w, panel_h, gap, left) = (1000.0, 60.0, 26.0, 70.0);
    let h = 40.0 + rows.len() as f64 * (panel_h + gap);
    let mut svg = terrains::svg::document(w, h, "");
    text(
        &mut svg,
        left,
        20.0,
        "sensed signals, then the gains the schedule moves (dashed: the table's own value)",
        14,
    );
    let trange = range(&t);
    for (r, (name, label, v, base)) in rows.iter().enumerate() {
        let top = 40.0 + r as f64 * (panel_h + gap);
        let mut yr = range(v);
        if let Some(b) = base {
            yr = (yr.0.min(*b), yr.1.max(*b));
        }
        let axis = Axis::new((left, w - 20.0), (top, top + panel_h), trange, yr);
        if let Some(b) = base {
            let _ = writeln!(
                svg,
                "<line x1=\"{left}\" x2=\"{:.1}\" y1=\"{y:.2}\" y2=\"{y:.2}\" stroke=\"#888\" stroke-dasharray=\"4 3\"/>",
                w - 20.0,
                y = axis.y(*b)
            );
        }
        let color = if base.is_some() { "#c0392b" } else { "#2c3e50" };
        polyline(&mut svg, name, axis, &t, v, color);
        text(&mut svg, left, top - 4.0, label, 11);
        text(&mut svg, 4.0, top + 10.0, &format!("{:.3}", yr.1), 10);
        text(&mut svg, 4.0, top + panel_h, &format!("{:.3}", yr.0), 10);
    }
    text(
        &mut svg,
        left,
        h - 8.0,
        &format!("time 0–{:.2} s", trange.1),
        12,
    );
    svg.push_str("</svg>\n");
    (svg, csv)
}

/// Every plot of one instance, run on the gain table `table`.
pub fn plots(profile: &Profile, samples: &[Sample], table: &Gains) -> Vec<PlotFile> {
    let (signals_svg, signals_csv) = signals(samples, table);
    let (ntr_svg, ntr_csv) = ntr_force(samples);
    let (gait_svg, gait_csv) = gait(samples);
    let idx = decimated(samples.len());
    let path: Vec<(f32, f32)> = idx
        .iter()
        .map(|&i| (samples[i].state.q[0], samples[i].state.q[1]))
        .collect();
    let mut path_csv = Csv::new(["x_m", "z_m"]);
    for (x, z) in &path {
        path_csv.row([x.to_string(), z.to_string()]);
    }
    let path_csv = path_csv.text();
    let x_hi = path.iter().map(|p| p.0).fold(profile.goal_x, f32::max) + 0.5;
    let terrain_svg = engine::terrains::profile_svg(profile, (-0.5, x_hi), Some(&path));
    vec![
        PlotFile {
            name: "ntr_force.svg",
            contents: ntr_svg,
        },
        PlotFile {
            name: "ntr_force.csv",
            contents: ntr_csv,
        },
        PlotFile {
            name: "gait.svg",
            contents: gait_svg,
        },
        PlotFile {
            name: "gait.csv",
            contents: gait_csv,
        },
        PlotFile {
            name: "terrain.svg",
            contents: terrain_svg,
        },
        PlotFile {
            name: "path.csv",
            contents: path_csv,
        },
        PlotFile {
            name: "signals.svg",
            contents: signals_svg,
        },
        PlotFile {
            name: "signals.csv",
            contents: signals_csv,
        },
    ]
}

/// The CSV header of a trace of a run of `table` (`simulate --trace`).
pub fn trace_header(table: &Gains) -> Vec<String> {
    let mut cols: Vec<String> = vec!["time".into()];
    cols.extend(COORDINATE_NAMES.iter().map(|n| format!("q_{n}")));
    cols.extend(COORDINATE_NAMES.iter().map(|n| format!("qd_{n}")));
    for leg in LEG_NAMES {
        cols.push(format!("{leg}_hip_torque"));
        cols.push(format!("{leg}_knee_torque"));
    }
    for suffix in ["ntr", "feed_e", "feed_f", "fx", "fz"] {
        cols.extend(LEG_NAMES.iter().map(|leg| format!("{leg}_{suffix}")));
    }
    cols.push("contacts".into());
    cols.extend(LEG_NAMES.iter().map(|leg| format!("{leg}_foot_contact")));
    cols.push("push_force".into());
    cols.extend(SignalId::ALL.iter().map(|s| format!("sensed_{s}")));
    cols.extend(table.moved_gains().iter().map(|g| format!("gain_{g}")));
    cols
}

/// The trace CSV of one instance (`simulate --trace`): one row per step taken: time, q, qd,
/// delivered hip and knee torques, N_Tr, Feed_e, Feed_f, the force sensor (fx, fz) per leg, the
/// contact bit mask and the feet's contact bits, the push's force on the trunk (N), the sensed
/// signals after the step (`sensed_<signal>`), and each gain the table's schedule or blend moves as the
/// controller ran it (`gain_<name>`).
pub fn trace_csv(samples: &[Sample], table: &Gains) -> String {
    let mut csv = Csv::new(trace_header(table));
    let scheduled = table.moved_gains();
    for sample in samples {
        let (state, r) = (&sample.state, &sample.report);
        let mut row: Vec<String> = Vec::with_capacity(96);
        row.push(state.time.to_string());
        row.extend(state.q.iter().chain(state.qd.iter()).map(f32::to_string));
        for t in &r.torque {
            row.extend([t[0].to_string(), t[1].to_string()]);
        }
        let feeds = r
            .feeds
            .ntr
            .iter()
            .chain(&r.feeds.extensor)
            .chain(&r.feeds.flexor);
        row.extend(feeds.map(f32::to_string));
        let forces: Vec<_> = (0..NLEGS).map(|i| r.contact.leg_force(i)).collect();
        row.extend(forces.iter().map(|f| f.x.to_string()));
        row.extend(forces.iter().map(|f| f.y.to_string()));
        row.push(r.contact.contacts.to_string());
        row.extend((0..NLEGS).map(|i| (r.contact.contacts >> foot_slot(i) & 1).to_string()));
        row.push(r.push_force.to_string());
        row.extend(r.neural.sensed.iter().map(f32::to_string));
        let words: &[f32] = bytemuck::cast_slice(std::slice::from_ref(&r.gains));
        row.extend(scheduled.iter().map(|g| words[*g as usize].to_string()));
        csv.row(row);
    }
    csv.text()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_trace_header_names_every_column_once() {
        let mut table = Gains::default();
        let cols = trace_header(&table);
        let unique: std::collections::HashSet<_> = cols.iter().collect();
        assert_eq!(unique.len(), cols.len());
        // time, q, qd, 2 torques × 4, 5 per-leg quantities × 4, contacts, 4 foot bits, push,
        // 7 sensed signals.
        assert_eq!(cols.len(), 1 + 11 + 11 + 8 + 20 + 1 + 4 + 1 + 7);
        assert_eq!(cols.last().map(String::as_str), Some("sensed_preview_face"));
        // A scheduled gain adds its column, once however many signals move it.
        table.schedule.set(engine::GainId::u0, SignalId::Pitch, 1.0);
        table
            .schedule
            .set(engine::GainId::u0, SignalId::Stumble, 1.0);
        let h = trace_header(&table).join(",");
        assert!(h.ends_with(",sensed_preview_face,gain_u0"), "{h}");
        assert_eq!(cols[1], "q_x");
        assert_eq!(cols[12], "qd_x");
    }
}
