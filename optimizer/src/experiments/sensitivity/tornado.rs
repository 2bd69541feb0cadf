//! The basin's tornado chart (`experiment sensitivity`'s `sensitivity.svg`).

use std::fmt::Write as _;

use super::{COURSE_HOLDS, FLAT_HOLDS, SIDE_POINTS, ValueSweep};

/// The tornado chart: one row per value, sorted with the narrowest basin on top; per row a bar
/// for the range of factors over which flat walking holds and one for the course, on an axis of
/// ±span around the default, with the ±20% target marked.
pub fn tornado_svg(sweeps: &[ValueSweep], span: f32) -> String {
    let width = |r: Option<[f32; 2]>| r.map_or(-1.0, |[lo, hi]| (1.0 - lo).min(hi - 1.0));
    let mut order: Vec<&ValueSweep> = sweeps.iter().collect();
    order.sort_by(|a, b| {
        let wa = width(a.flat_range).min(width(a.course_range));
        let wb = width(b.flat_range).min(width(b.course_range));
        wa.total_cmp(&wb).then(a.name.cmp(b.name))
    });
    let (left, right, top, row) = (230.0f32, 30.0f32, 60.0f32, 26.0f32);
    let w = 820.0f32;
    let h = top + row * order.len() as f32 + 50.0;
    let x = |f: f32| left + (f - (1.0 - span)) / (2.0 * span) * (w - left - right);
    let mut s = terrains::svg::document(w, h, " font-family=\"sans-serif\"");
    let _ = writeln!(
        s,
        "<text x=\"10\" y=\"22\" font-size=\"15\">Basin of walking: factor on each unstated value over which it still holds</text>"
    );
    let _ = writeln!(
        s,
        "<rect x=\"{}\" y=\"32\" width=\"14\" height=\"8\" fill=\"#2c7fb8\"/><text x=\"{}\" y=\"40\" font-size=\"11\">flat ≥ {:.0}% crossed</text><rect x=\"{}\" y=\"32\" width=\"14\" height=\"8\" fill=\"#d95f02\"/><text x=\"{}\" y=\"40\" font-size=\"11\">course ≥ {:.0}% crossed</text>",
        left,
        left + 18.0,
        100.0 * FLAT_HOLDS,
        left + 170.0,
        left + 188.0,
        100.0 * COURSE_HOLDS
    );
    let bottom = top + row * order.len() as f32;
    for f in [0.8f32, 1.2] {
        if (f - 1.0).abs() <= span {
            let _ = writeln!(
                s,
                "<line x1=\"{0:.1}\" y1=\"{top}\" x2=\"{0:.1}\" y2=\"{bottom}\" stroke=\"#999\" stroke-dasharray=\"4 3\"/>",
                x(f)
            );
        }
    }
    let _ = writeln!(
        s,
        "<line x1=\"{0:.1}\" y1=\"{top}\" x2=\"{0:.1}\" y2=\"{bottom}\" stroke=\"#333\"/>",
        x(1.0)
    );
    for k in -SIDE_POINTS..=SIDE_POINTS {
        let f = 1.0 + span * k as f32 / SIDE_POINTS as f32;
        let _ = writeln!(
            s,
            "<text x=\"{:.1}\" y=\"{}\" font-size=\"11\" text-anchor=\"middle\">{:+.0}%</text>",
            x(f),
            bottom + 16.0,
            100.0 * (f - 1.0)
        );
    }
    let _ = writeln!(
        s,
        "<text x=\"{:.1}\" y=\"{}\" font-size=\"12\" text-anchor=\"middle\">change from the default (dashed: the ±20% target)</text>",
        x(1.0),
        bottom + 36.0
    );
    for (i, v) in order.iter().enumerate() {
        let y = top + row * i as f32;
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{:.1}\" font-size=\"12\" text-anchor=\"end\">{}</text>",
            left - 8.0,
            y + 16.0,
            v.name
        );
        for (k, (r, color)) in [(v.flat_range, "#2c7fb8"), (v.course_range, "#d95f02")]
            .into_iter()
            .enumerate()
        {
            let yb = y + 5.0 + 8.0 * k as f32;
            match r {
                Some([lo, hi]) => {
                    let (x0, x1) = (x(lo), x(hi));
                    let _ = writeln!(
                        s,
                        "<rect data-value=\"{}\" data-range=\"{lo} {hi}\" x=\"{:.1}\" y=\"{yb:.1}\" width=\"{:.1}\" height=\"7\" fill=\"{color}\"/>",
                        v.name,
                        x0 - 2.0,
                        (x1 - x0 + 4.0).max(4.0)
                    );
                }
                None => {
                    let _ = writeln!(
                        s,
                        "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"9\" fill=\"{color}\">fails at the default</text>",
                        x(1.0) + 4.0,
                        yb + 7.0
                    );
                }
            }
        }
    }
    s.push_str("</svg>\n");
    s
}
