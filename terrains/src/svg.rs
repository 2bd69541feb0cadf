//! A standalone SVG picture of a profile: filled ground, dashed goal line, optional trunk path,
//! metre ticks on both axes. Hand-written, no dependency.

use std::fmt::Write;

use crate::profile::Profile;
use crate::profile::{first_vertex_at_or_after, height_on};

const WIDTH: f64 = 1000.0;
const LEFT: f64 = 60.0;
const RIGHT: f64 = 20.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 40.0;
/// Plot heights (px) the vertical scale aims within.
const MIN_PLOT_H: f64 = 160.0;
const MAX_PLOT_H: f64 = 500.0;

/// A view from 0.5 m behind the start to 0.5 m past the goal line.
pub fn default_x_range(profile: &Profile) -> (f32, f32) {
    let goal = if profile.goal_x.is_finite() {
        profile.goal_x.max(0.5)
    } else {
        2.0
    };
    (-0.5, goal + 0.5)
}

/// The opening of a `w` × `h` SVG document on a white background (`attrs`: more attributes of
/// the `<svg>` element, e.g. ` font-family="sans-serif"`, or empty). The caller closes it.
pub fn document(w: impl std::fmt::Display, h: impl std::fmt::Display, attrs: &str) -> String {
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\"{attrs}>\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    )
}

/// `s` as XML text or an attribute value: the five markup characters as entities, control
/// characters as spaces. The one escape of every SVG quadcpg writes.
pub fn escape(s: &str) -> String {
    s.chars()
        .map(|c| match c {
            '&' => "&amp;".to_string(),
            '<' => "&lt;".to_string(),
            '>' => "&gt;".to_string(),
            '"' => "&quot;".to_string(),
            '\'' => "&apos;".to_string(),
            c if (c as u32) < 0x20 => " ".to_string(),
            c => c.to_string(),
        })
        .collect()
}

/// Smallest "nice" step (1, 2, 5 × 10^k) at least `span / n`.
fn nice_step(span: f64, n: f64) -> f64 {
    let raw = (span / n).max(1e-6);
    let mag = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw * (1.0 - 1e-9))
        .unwrap_or(10.0 * mag)
}

/// The axis ticks of every chart: the multiples of a "nice" step (1, 2 or 5 × 10^k, about `n`
/// of them) within `[lo, hi]`, and the decimals that print that step exactly.
pub fn ticks(lo: f64, hi: f64, n: f64) -> (Vec<f64>, usize) {
    let step = nice_step(hi - lo, n);
    // 0.5 needs one decimal, 0.005 three: the ceiling, not the floor, of -log10(step).
    let decimals = (-step.log10() - 1e-9).ceil().clamp(0.0, 6.0) as usize;
    let mut out = Vec::new();
    let mut k = (lo / step).ceil();
    while k * step <= hi + 1e-9 * step.max(1.0) {
        out.push(k * step + 0.0);
        k += 1.0;
    }
    (out, decimals)
}

/// An SVG of `profile` over `x_range` (m; an empty or non-finite range falls back to
/// [`default_x_range`]), with the trunk `path` of (x, z) points drawn when given. Vertical
/// scale equals horizontal when the relief is tall enough to read; otherwise it is exaggerated
/// and the factor is printed.
pub fn profile_svg(profile: &Profile, x_range: (f32, f32), path: Option<&[(f32, f32)]>) -> String {
    let (mut x0, mut x1) = (x_range.0 as f64, x_range.1 as f64);
    if !(x0.is_finite() && x1.is_finite() && x1 > x0) {
        let d = default_x_range(profile);
        (x0, x1) = (d.0 as f64, d.1 as f64);
    }
    let verts = &profile.vertices;
    let h = |x: f64| height_on(verts, x as f32) as f64;

    // Ground outline inside the view.
    let mut ground: Vec<(f64, f64)> = vec![(x0, h(x0))];
    let first = first_vertex_at_or_after(verts, x0 as f32);
    for v in verts.iter().skip(first) {
        let (vx, vz) = (v.x as f64, v.z as f64);
        if vx >= x1 {
            break;
        }
        if vx > x0 && vz.is_finite() {
            ground.push((vx, vz));
        }
    }
    ground.push((x1, h(x1)));
    let trunk: Vec<(f64, f64)> = path
        .unwrap_or(&[])
        .iter()
        .map(|&(x, z)| (x as f64, z as f64))
        .filter(|(x, z)| x.is_finite() && z.is_finite())
        .collect();

    let zs = ground
        .iter()
        .chain(&trunk)
        .map(|p| p.1)
        .filter(|z| z.is_finite());
    let (mut zmin, mut zmax) = zs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), z| {
        (a.min(z), b.max(z))
    });
    if !(zmin.is_finite() && zmax.is_finite()) {
        (zmin, zmax) = (0.0, 0.0);
    }
    let relief = (zmax - zmin).max(0.02);
    let (zlo, zhi) = (zmin - 0.15 * relief - 0.02, zmax + 0.3 * relief + 0.05);

    let plot_w = WIDTH - LEFT - RIGHT;
    let sx = plot_w / (x1 - x0);
    let plot_h = ((zhi - zlo) * sx).clamp(MIN_PLOT_H, MAX_PLOT_H);
    let sz = plot_h / (zhi - zlo);
    let height = TOP + plot_h + BOTTOM;
    let px = |x: f64| LEFT + (x - x0) * sx;
    let pz = |z: f64| TOP + (zhi - z) * sz;

    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{height:.0}" viewBox="0 0 {WIDTH} {height:.0}" font-family="sans-serif" font-size="12">"#
    );
    let title = escape(&profile.name);
    let _ = writeln!(s, "<title>{title}</title>");
    let _ = writeln!(
        s,
        r#"<defs><clipPath id="plot"><rect x="{LEFT}" y="{TOP}" width="{plot_w}" height="{plot_h:.2}"/></clipPath></defs>"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let ratio = sz / sx;
    let scale_note = if (ratio - 1.0).abs() < 0.01 {
        String::new()
    } else {
        format!(" (vertical scale \u{d7}{ratio:.1})")
    };
    let _ = writeln!(
        s,
        r#"<text x="{LEFT}" y="24" font-size="16">{title}{scale_note}</text>"#
    );

    // Ground.
    let mut pts = String::new();
    for &(x, z) in &ground {
        let _ = write!(pts, "{:.2},{:.2} ", px(x), pz(z));
    }
    let _ = write!(
        pts,
        "{:.2},{:.2} {:.2},{:.2}",
        px(x1),
        pz(zlo),
        px(x0),
        pz(zlo)
    );
    let _ = writeln!(
        s,
        r##"<polygon clip-path="url(#plot)" points="{pts}" fill="#c8b89a" stroke="#5a4a32" stroke-width="1.5"/>"##
    );

    // Axes and ticks.
    let _ = writeln!(
        s,
        r##"<rect x="{LEFT}" y="{TOP}" width="{plot_w}" height="{plot_h:.2}" fill="none" stroke="#333"/>"##
    );
    let (xt, xd) = ticks(x0, x1, 12.0);
    for t in xt {
        let x = px(t);
        let y = TOP + plot_h;
        let _ = writeln!(
            s,
            r##"<line x1="{x:.2}" y1="{y:.2}" x2="{x:.2}" y2="{:.2}" stroke="#333"/><text x="{x:.2}" y="{:.2}" text-anchor="middle">{t:.xd$}</text>"##,
            y + 5.0,
            y + 18.0,
        );
    }
    let (zt, zd) = ticks(zlo, zhi, 6.0);
    for t in zt {
        let y = pz(t);
        let _ = writeln!(
            s,
            r##"<line x1="{:.2}" y1="{y:.2}" x2="{LEFT}" y2="{y:.2}" stroke="#333"/><text x="{:.2}" y="{:.2}" text-anchor="end">{t:.zd$}</text>"##,
            LEFT - 5.0,
            LEFT - 8.0,
            y + 4.0,
        );
    }
    let _ = writeln!(
        s,
        r#"<text x="{:.2}" y="{:.2}" text-anchor="end">x (m)</text><text x="12" y="{:.2}" transform="rotate(-90 12 {:.2})" text-anchor="middle">z (m)</text>"#,
        WIDTH - RIGHT,
        height - 6.0,
        TOP + plot_h / 2.0,
        TOP + plot_h / 2.0
    );

    // Goal line.
    let g = profile.goal_x as f64;
    if g.is_finite() && g >= x0 && g <= x1 {
        let x = px(g);
        // Label on the side with room.
        let (lx, anchor) = if x > WIDTH - RIGHT - 100.0 {
            (x - 4.0, "end")
        } else {
            (x + 4.0, "start")
        };
        let _ = writeln!(
            s,
            r##"<line x1="{x:.2}" y1="{TOP}" x2="{x:.2}" y2="{:.2}" stroke="#c00" stroke-width="1.5" stroke-dasharray="6 4"/><text x="{lx:.2}" y="{:.2}" fill="#c00" text-anchor="{anchor}">goal {g:.2} m</text>"##,
            TOP + plot_h,
            TOP + 14.0
        );
    }

    // Trunk path.
    if trunk.len() >= 2 {
        let mut pts = String::new();
        for &(x, z) in &trunk {
            let _ = write!(pts, "{:.2},{:.2} ", px(x), pz(z));
        }
        let _ = writeln!(
            s,
            r##"<polyline clip-path="url(#plot)" points="{}" fill="none" stroke="#06c" stroke-width="1.5"/>"##,
            pts.trim_end()
        );
    }
    s.push_str("</svg>\n");
    s
}
