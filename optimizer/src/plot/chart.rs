//! Hand-written SVG charts (no fonts needed) shared by the command line's plots and the
//! campaign's convergence plot. Every data polyline carries `data-series` and its axis mapping
//! (`data-x0`, `data-xs`, `data-y0`, `data-ys`: screen = offset + scale·value), so a test can map
//! its points back to the CSV beside it.

use std::fmt::Write as _;

use engine::terrains::svg::ticks;

use super::csv_text::Csv;

/// One series of a line chart: `(x, y)` points, a missing y breaking the line.
pub type Series = Vec<(f64, Option<f64>)>;

/// An axis mapping for one panel: value → screen.
#[derive(Clone, Copy)]
pub struct Axis {
    /// Screen x of value 0.
    pub x0: f64,
    /// Screen px per unit of x.
    pub xs: f64,
    /// Screen y of value 0.
    pub y0: f64,
    /// Screen px per unit of y (negative: screen y grows downward).
    pub ys: f64,
}

impl Axis {
    /// The mapping of the value ranges `xr`, `yr` onto the screen ranges `px`, `py`.
    pub fn new(px: (f64, f64), py: (f64, f64), xr: (f64, f64), yr: (f64, f64)) -> Self {
        let (xlo, xhi) = if xr.1 > xr.0 { xr } else { (xr.0, xr.0 + 1.0) };
        let (ylo, yhi) = if yr.1 > yr.0 {
            yr
        } else {
            (yr.0 - 1.0, yr.0 + 1.0)
        };
        let xs = (px.1 - px.0) / (xhi - xlo);
        let ys = -(py.1 - py.0) / (yhi - ylo); // screen y grows downward
        Self {
            x0: px.0 - xs * xlo,
            xs,
            y0: py.1 - ys * ylo,
            ys,
        }
    }
    /// Screen x of `v`.
    pub fn x(&self, v: f64) -> f64 {
        self.x0 + self.xs * v
    }
    /// Screen y of `v`.
    pub fn y(&self, v: f64) -> f64 {
        self.y0 + self.ys * v
    }
}

/// A `data-series` polyline carrying its axis mapping.
pub fn polyline(svg: &mut String, series: &str, axis: Axis, xs: &[f64], ys: &[f64], color: &str) {
    let _ = write!(
        svg,
        "<polyline data-series=\"{series}\" data-x0=\"{}\" data-xs=\"{}\" data-y0=\"{}\" data-ys=\"{}\" fill=\"none\" stroke=\"{color}\" stroke-width=\"1.2\" points=\"",
        axis.x0, axis.xs, axis.y0, axis.ys
    );
    for (x, y) in xs.iter().zip(ys) {
        let _ = write!(svg, "{:.3},{:.3} ", axis.x(*x), axis.y(*y));
    }
    svg.push_str("\"/>\n");
}

/// A text label.
pub fn text(svg: &mut String, x: f64, y: f64, s: &str, size: u32) {
    let _ = writeln!(
        svg,
        "<text x=\"{x:.1}\" y=\"{y:.1}\" font-family=\"sans-serif\" font-size=\"{size}\">{s}</text>"
    );
}

/// The range of `v` (0..1 when it has no finite value).
pub fn range(v: &[f64]) -> (f64, f64) {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) }
}

/// A line chart of several series over one x axis (points with a missing y break the line), with
/// a legend; each series is a `data-series` polyline like the other plots'.
pub fn line_chart(title: &str, x_label: &str, y_label: &str, series: &[(&str, Series)]) -> String {
    const COLORS: [&str; 6] = [
        "#c0392b", "#2c3e50", "#27ae60", "#8e44ad", "#d35400", "#16a085",
    ];
    // The legend sits in its own column right of the plot, where it cannot cover the data.
    let (w, h, left, top, right, bottom) = (960.0, 480.0, 80.0, 50.0, 200.0, 60.0);
    let xs: Vec<f64> = series
        .iter()
        .flat_map(|(_, p)| p.iter().map(|q| q.0))
        .collect();
    let ys: Vec<f64> = series
        .iter()
        .flat_map(|(_, p)| p.iter().filter_map(|q| q.1))
        .collect();
    let (ylo, yhi) = range(&ys);
    let pad = 0.05 * (yhi - ylo).max(1e-6);
    let axis = Axis::new(
        (left, w - right),
        (top, h - bottom),
        range(&xs),
        (ylo - pad, yhi + pad),
    );
    let mut svg = terrains::svg::document(w, h, "");
    text(&mut svg, left, 25.0, title, 15);
    let _ = writeln!(
        svg,
        "<rect x=\"{left}\" y=\"{top}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#888\"/>",
        w - right - left,
        h - bottom - top
    );
    let (xlo, xhi) = range(&xs);
    // Whole-number x values (generations, batches) get whole-number ticks.
    let integral = !xs.is_empty() && xs.iter().all(|x| x.fract() == 0.0);
    let (xt, xd) = ticks(xlo, xhi, 8.0);
    for xv in xt.into_iter().filter(|v| !integral || v.fract() == 0.0) {
        let label = format!("{xv:.xd$}");
        text(&mut svg, axis.x(xv) - 12.0, h - bottom + 16.0, &label, 11);
    }
    let (yt, yd) = ticks(ylo, yhi, 5.0);
    for yv in yt {
        text(&mut svg, 8.0, axis.y(yv) + 4.0, &format!("{yv:.yd$}"), 11);
    }
    text(&mut svg, left + 0.4 * (w - left), h - 12.0, x_label, 12);
    text(&mut svg, 8.0, top - 8.0, y_label, 12);
    for (k, (name, points)) in series.iter().enumerate() {
        let color = COLORS[k % COLORS.len()];
        let (px, py): (Vec<f64>, Vec<f64>) = points
            .iter()
            .filter_map(|(x, y)| y.map(|y| (*x, y)))
            .unzip();
        polyline(&mut svg, name, axis, &px, &py, color);
        for (x, y) in px.iter().zip(&py) {
            let _ = writeln!(
                svg,
                "<circle cx=\"{:.2}\" cy=\"{:.2}\" r=\"2.5\" fill=\"{color}\"/>",
                axis.x(*x),
                axis.y(*y)
            );
        }
        let ly = top + 16.0 + 16.0 * k as f64;
        let _ = writeln!(
            svg,
            "<line x1=\"{}\" y1=\"{ly}\" x2=\"{}\" y2=\"{ly}\" stroke=\"{color}\" stroke-width=\"2\"/>",
            w - right + 12.0,
            w - right + 37.0
        );
        text(&mut svg, w - right + 42.0, ly + 4.0, name, 11);
    }
    svg.push_str("</svg>\n");
    svg
}

/// A campaign's convergence from its sampled candidates, each `(method, batch, success rate)`:
/// per method and batch (generation), the best and the median success rate. Returns
/// `(svg, csv)`.
pub fn campaign_plot(samples: &[(&str, u64, f64)]) -> (String, String) {
    let mut groups: std::collections::BTreeMap<(String, usize), Vec<f64>> = Default::default();
    for &(method, batch, rate) in samples {
        groups
            .entry((method.to_string(), batch as usize))
            .or_default()
            .push(rate);
    }
    if groups.is_empty() {
        return (
            line_chart(
                "campaign objective (no history)",
                "generation",
                "success rate",
                &[],
            ),
            String::new(),
        );
    }
    let mut csv = Csv::new([
        "method",
        "generation",
        "best_success_rate",
        "median_success_rate",
    ]);
    let mut series: Vec<(String, Series)> = Vec::new();
    let methods: Vec<String> = {
        let mut v: Vec<String> = groups.keys().map(|k| k.0.clone()).collect();
        v.dedup();
        v
    };
    for method in methods {
        let mut best = Vec::new();
        let mut median = Vec::new();
        for ((mm, batch), rates) in &groups {
            if *mm != method {
                continue;
            }
            let mut v = rates.clone();
            v.sort_by(|a, b| a.total_cmp(b));
            let top = *v.last().unwrap_or(&0.0);
            let mid = if v.is_empty() {
                0.0
            } else if v.len() % 2 == 1 {
                v[v.len() / 2]
            } else {
                0.5 * (v[v.len() / 2 - 1] + v[v.len() / 2])
            };
            csv.row([
                method.clone(),
                batch.to_string(),
                top.to_string(),
                mid.to_string(),
            ]);
            best.push((*batch as f64, Some(top)));
            median.push((*batch as f64, Some(mid)));
        }
        series.push((format!("{method} best"), best));
        series.push((format!("{method} median"), median));
    }
    let named: Vec<(&str, Series)> = series
        .iter()
        .map(|(n, p)| (n.as_str(), p.clone()))
        .collect();
    (
        line_chart(
            "Campaign: success rate of the sampled candidates per generation",
            "generation",
            "success rate",
            &named,
        ),
        csv.text(),
    )
}

#[cfg(test)]
mod tests {
    use super::campaign_plot;

    fn numbers(svg: &str, key: &str) -> Vec<f64> {
        svg.match_indices(key)
            .map(|(i, _)| {
                let s = &svg[i + key.len()..];
                s[..s.find('"').unwrap()].parse().unwrap()
            })
            .collect()
    }

    #[test]
    fn the_convergence_plot_has_whole_generations_and_a_legend_clear_of_the_data() {
        let mut samples = Vec::new();
        for g in 0..13u64 {
            for i in 0..4u32 {
                samples.push(("cma", g, 0.5 + 0.03 * f64::from(g as u32 + i)));
            }
        }
        let (svg, csv) = campaign_plot(&samples);
        assert_eq!(csv.lines().count(), 1 + 13);
        // The best of generation 12 is its candidate 3: 0.5 + 0.03 * 15.
        assert!(
            csv.lines().last().unwrap().starts_with("cma,12,0.95"),
            "{csv}"
        );
        // Tick labels: whole numbers only, 0 to 12 in steps of 2.
        let labels: Vec<&str> = svg
            .lines()
            .filter(|l| l.contains("font-size=\"11\"") && l.contains("y=\"436.0\""))
            .map(|l| &l[l.find('>').unwrap() + 1..l.find("</text>").unwrap()])
            .collect();
        assert_eq!(labels, ["0", "2", "4", "6", "8", "10", "12"]);
        // Every data point lies left of every legend entry.
        let max_cx = numbers(&svg, "cx=\"").into_iter().fold(0.0, f64::max);
        let legend_x = numbers(&svg, "<line x1=\"")
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        assert!(
            max_cx < legend_x,
            "data up to x = {max_cx}, legend from {legend_x}"
        );
    }
}
