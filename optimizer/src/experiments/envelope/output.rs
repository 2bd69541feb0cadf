//! What an envelope reports: the terminal table, the CSV, the table of edges and the SVG.

use std::fmt::Write as _;

use super::{Curve, Edge, Envelope, Family};
use crate::plot::{Axis, Csv, escape, polyline, text};

impl Envelope {
    /// The curves of one family, in table order.
    pub fn family(&self, f: Family) -> impl Iterator<Item = &Curve> {
        self.curves.iter().filter(move |c| c.family == f)
    }

    /// The families, in order of first appearance.
    pub fn families(&self) -> Vec<Family> {
        let mut out: Vec<Family> = Vec::new();
        for c in &self.curves {
            if !out.contains(&c.family) {
                out.push(c.family);
            }
        }
        out
    }

    /// The 90% edges side by side, one line per family (a campaign's terminal summary).
    pub fn edges_summary(&self) -> String {
        let tables: Vec<&str> = {
            let mut t: Vec<&str> = Vec::new();
            for c in &self.curves {
                if !t.contains(&c.table.as_str()) {
                    t.push(&c.table);
                }
            }
            t
        };
        let mut s = format!("  {:<16} {:<6}", "90% edge", "unit");
        for t in &tables {
            let _ = write!(s, " {:>10}", truncate(t, 10));
        }
        s.push('\n');
        for f in self.families() {
            let mut line = String::new();
            let mut unit = "";
            for t in &tables {
                let c = self.family(f).find(|c| c.table == *t);
                if let Some(c) = c {
                    unit = &c.unit;
                }
                let _ = write!(
                    line,
                    " {:>10}",
                    c.map_or("-".into(), |c| edge_text(&c.edge90))
                );
            }
            let _ = writeln!(s, "  {:<16} {:<6}{line}", f.name(), unit);
        }
        s
    }

    /// One CSV row per table, family and point.
    pub fn csv(&self) -> String {
        let mut csv = Csv::new([
            "table",
            "family",
            "unit",
            "value",
            "terrain",
            "starts",
            "successes",
            "success_rate",
            "ci95_low",
            "ci95_high",
            "fell_rate",
            "stalled_rate",
            "mean_time_s",
        ]);
        for c in &self.curves {
            for p in &c.points {
                csv.row([
                    c.table.clone(),
                    c.family.name().to_string(),
                    c.unit.clone(),
                    p.value.to_string(),
                    p.terrain.clone(),
                    p.starts.to_string(),
                    p.successes.to_string(),
                    p.success_rate.to_string(),
                    p.ci95[0].to_string(),
                    p.ci95[1].to_string(),
                    p.fell_rate.to_string(),
                    p.stalled_rate.to_string(),
                    p.mean_time_s.map_or(String::new(), |t| t.to_string()),
                ]);
            }
        }
        csv.text()
    }

    /// The table of edges: per family, each table's 90% and 50% edges.
    pub fn edges_table(&self) -> String {
        let mut s = String::from(
            "| family | unit | table | 90% edge | interval | 50% edge | interval |\n| --- | --- | --- | --- | --- | --- | --- |\n",
        );
        for c in &self.curves {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {:.2}–{:.2} | {} | {:.2}–{:.2} |",
                c.family.name(),
                c.unit,
                c.table,
                edge_text(&c.edge90),
                c.edge90.interval[0],
                c.edge90.interval[1],
                edge_text(&c.edge50),
                c.edge50.interval[0],
                c.edge50.interval[1],
            );
        }
        s
    }

    /// The terminal table: per family and point, each table's success rate.
    pub fn terminal(&self) -> String {
        let mut s = String::new();
        let tables: Vec<&str> = {
            let mut t: Vec<&str> = Vec::new();
            for c in &self.curves {
                if !t.contains(&c.table.as_str()) {
                    t.push(&c.table);
                }
            }
            t
        };
        let _ = writeln!(
            s,
            "robustness envelope: {} starts per point, {} s, seed {}, {} episodes",
            self.starts, self.duration_s, self.seed, self.episodes
        );
        for f in self.families() {
            let curves: Vec<&Curve> = self.family(f).collect();
            let _ = write!(s, "\n{:<14} {:>8}", f.name(), f.unit());
            for t in &tables {
                let _ = write!(s, " {:>16}", truncate(t, 16));
            }
            s.push('\n');
            for v in severities(&curves) {
                let _ = write!(s, "{:<14} {:>8}", "", format!("{v}"));
                for c in &curves {
                    let cell = c
                        .points
                        .iter()
                        .find(|p| p.value == v)
                        .map_or("-".into(), |q| {
                            format!(
                                "{:.0}% [{:.0},{:.0}]",
                                100.0 * q.success_rate,
                                100.0 * q.ci95[0],
                                100.0 * q.ci95[1]
                            )
                        });
                    let _ = write!(s, " {cell:>16}");
                }
                s.push('\n');
            }
            for (name, pick) in [("90% edge", 0), ("50% edge", 1)] {
                let _ = write!(s, "{:<14} {:>8}", "", name);
                for c in &curves {
                    let e = if pick == 0 { &c.edge90 } else { &c.edge50 };
                    let _ = write!(s, " {:>16}", edge_text(e));
                }
                s.push('\n');
            }
        }
        s
    }

    /// An SVG with one panel per family: success against severity, one curve per table with its
    /// Wilson band, the paper's figure marked where it has one. Each curve is a `data-series`
    /// polyline (`{table}/{family}`) carrying its axis mapping.
    pub fn svg(&self) -> String {
        const COLORS: [&str; 6] = [
            "#2c3e50", "#c0392b", "#27ae60", "#8e44ad", "#d35400", "#16a085",
        ];
        let families = self.families();
        let cols = 5usize.min(families.len().max(1));
        let rows = families.len().div_ceil(cols).max(1);
        let (pw, ph) = (260.0, 200.0);
        let (w, h) = (cols as f64 * pw + 40.0, rows as f64 * ph + 90.0);
        let mut svg = terrains::svg::document(w, h, "");
        text(
            &mut svg,
            20.0,
            22.0,
            &format!(
                "Robustness envelope: success (crossed, standing {} s on) against severity; {} starts per point, Wilson 95% bands; dots: 90% edges, bars: their intervals, open: holds to the grid's end",
                2, self.starts
            ),
            13,
        );
        let mut tables: Vec<&str> = Vec::new();
        for c in &self.curves {
            if !tables.contains(&c.table.as_str()) {
                tables.push(&c.table);
            }
        }
        for (k, t) in tables.iter().enumerate() {
            let x = 20.0 + 180.0 * k as f64;
            let color = COLORS[k % COLORS.len()];
            let _ = writeln!(
                svg,
                "<line x1=\"{x}\" y1=\"40\" x2=\"{}\" y2=\"40\" stroke=\"{color}\" stroke-width=\"2\"/>",
                x + 20.0
            );
            text(&mut svg, x + 25.0, 44.0, &escape(t), 11);
        }
        for (i, f) in families.iter().enumerate() {
            let (col, row) = (i % cols, i / cols);
            let (x0, y0) = (30.0 + col as f64 * pw, 60.0 + row as f64 * ph);
            let (left, top, right, bottom) = (x0 + 30.0, y0 + 20.0, x0 + pw - 15.0, y0 + ph - 35.0);
            let curves: Vec<&Curve> = self.family(*f).collect();
            let (xlo, xhi) = severities(&curves)
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                });
            let axis = Axis::new((left, right), (top, bottom), (xlo, xhi), (0.0, 1.0));
            let _ = writeln!(
                svg,
                "<rect x=\"{left}\" y=\"{top}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#888\"/>",
                right - left,
                bottom - top
            );
            text(
                &mut svg,
                left,
                top - 6.0,
                &format!("{} ({})", f.name(), escape(f.unit())),
                12,
            );
            for yv in [0.0, 0.5, 0.9, 1.0] {
                let y = axis.y(yv);
                text(&mut svg, x0, y + 4.0, &format!("{:.0}%", 100.0 * yv), 9);
                if yv == 0.5 || yv == 0.9 {
                    let _ = writeln!(
                        svg,
                        "<line x1=\"{left}\" y1=\"{y:.2}\" x2=\"{right}\" y2=\"{y:.2}\" stroke=\"#ddd\"/>"
                    );
                }
            }
            for v in [xlo, 0.5 * (xlo + xhi), xhi] {
                text(
                    &mut svg,
                    axis.x(v) - 8.0,
                    bottom + 14.0,
                    &format!("{}", (v * 100.0).round() / 100.0),
                    9,
                );
            }
            if let Some(m) = f.paper_mark() {
                let x = axis.x(m);
                let _ = writeln!(
                    svg,
                    "<line data-paper=\"{m}\" x1=\"{x:.2}\" y1=\"{top}\" x2=\"{x:.2}\" y2=\"{bottom}\" stroke=\"#999\" stroke-dasharray=\"4 3\"/>"
                );
                text(&mut svg, x + 2.0, bottom - 4.0, "paper", 9);
            }
            for (k, c) in curves.iter().enumerate() {
                let color = COLORS[k % COLORS.len()];
                let mut band = String::new();
                for p in &c.points {
                    let _ = write!(band, "{:.2},{:.2} ", axis.x(p.value), axis.y(p.ci95[1]));
                }
                for p in c.points.iter().rev() {
                    let _ = write!(band, "{:.2},{:.2} ", axis.x(p.value), axis.y(p.ci95[0]));
                }
                let _ = writeln!(
                    svg,
                    "<polygon points=\"{band}\" fill=\"{color}\" fill-opacity=\"0.15\" stroke=\"none\"/>"
                );
                let xs: Vec<f64> = c.points.iter().map(|p| p.value).collect();
                let ys: Vec<f64> = c.points.iter().map(|p| p.success_rate).collect();
                let series = escape(&format!("{}/{}", c.table, f.name()));
                polyline(&mut svg, &series, axis, &xs, &ys, color);
                edge_mark(&mut svg, &series, axis, &c.edge90, color);
            }
        }
        svg.push_str("</svg>\n");
        svg
    }
}

/// The 90% edge of the curve `series` marked on it: a dot at the edge on the 90% line and a bar
/// over its interval; past the grid, an open dot at its end (a triangle pointing past it).
fn edge_mark(svg: &mut String, series: &str, axis: Axis, e: &Edge, color: &str) {
    let (x, y) = (axis.x(e.value), axis.y(e.threshold));
    let [a, b] = e.interval.map(|v| axis.x(v));
    let pct = 100.0 * e.threshold;
    match e.beyond.as_deref() {
        None => {
            let _ = writeln!(
                svg,
                "<g data-edge=\"{series}\" data-threshold=\"{pct}\" data-value=\"{}\" data-interval=\"{} {}\"><line x1=\"{a:.2}\" y1=\"{y:.2}\" x2=\"{b:.2}\" y2=\"{y:.2}\" stroke=\"{color}\" stroke-width=\"3\" stroke-opacity=\"0.6\"/><circle cx=\"{x:.2}\" cy=\"{y:.2}\" r=\"3.5\" fill=\"{color}\"/></g>",
                e.value, e.interval[0], e.interval[1]
            );
        }
        Some(beyond) => {
            let _ = writeln!(
                svg,
                "<g data-edge=\"{series}\" data-threshold=\"{pct}\" data-value=\"{}\" data-beyond=\"{beyond}\"><circle cx=\"{x:.2}\" cy=\"{y:.2}\" r=\"3.5\" fill=\"white\" stroke=\"{color}\" stroke-width=\"1.5\"/></g>",
                e.value
            );
        }
    }
}

/// The severities of a family's curves, mild to severe: the longest curve's (a widened grid
/// only appends to the family's grid, so every curve's points are a prefix of it).
fn severities(curves: &[&Curve]) -> Vec<f64> {
    curves
        .iter()
        .max_by_key(|c| c.points.len())
        .map(|c| c.points.iter().map(|p| p.value).collect())
        .unwrap_or_default()
}

fn edge_text(e: &Edge) -> String {
    match e.beyond.as_deref() {
        Some("limit") => format!("≥ {} (limit)", e.value),
        Some("most-severe") => format!("≥ {}", e.value),
        Some(_) => format!("< {}", e.value),
        None => format!("{:.2}", e.value),
    }
}

fn truncate(s: &str, n: usize) -> String {
    s.chars().take(n).collect()
}
