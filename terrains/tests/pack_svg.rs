//! Claims about packing terrains for the engine/GPU and about the SVG picture.

use terrains::{
    Profile, TerrainHeader, TerrainSet, Vertex, first_vertex_at_or_after, height_on, profile_svg,
};

fn specs() -> Vec<Profile> {
    [
        "flat",
        "slope:12",
        "step:0.03",
        "bumps:0.05",
        "course",
        "random:9:0.8",
    ]
    .iter()
    .map(|s| Profile::from_spec(s).unwrap())
    .collect()
}

#[test]
fn pack_offsets_index_each_profile() {
    let profiles = specs();
    let set = TerrainSet::pack(&profiles);
    assert_eq!(set.len(), 6);
    assert_eq!(std::mem::size_of::<TerrainHeader>(), 32);
    assert_eq!(std::mem::size_of::<Vertex>(), 8);
    let mut vsum = 0;
    let mut csum = 0;
    for (i, p) in profiles.iter().enumerate() {
        let h = set.headers[i];
        assert_eq!(h.vertex_offset as usize, vsum);
        assert_eq!(h.corner_offset as usize, csum);
        assert_eq!(set.vertices_of(i), p.vertices.as_slice());
        assert_eq!(set.corners_of(i), p.convex_corners().as_slice());
        assert_eq!(set.goal_x(i), p.goal_x);
        assert_eq!(set.names[i], p.name);
        vsum += p.vertices.len();
        csum += h.corner_count as usize;
    }
    assert_eq!(set.vertices.len(), vsum);
    assert_eq!(set.corners.len(), csum);
    assert_eq!(set.corners_of(2).len(), 2); // step
    let bytes: &[u8] = bytemuck::cast_slice(&set.headers);
    assert_eq!(bytes.len(), 6 * 32);
    assert!(TerrainSet::pack(&[]).is_empty());
}

#[test]
fn height_on_matches_profile_height_at() {
    let profiles = specs();
    let set = TerrainSet::pack(&profiles);
    for (i, p) in profiles.iter().enumerate() {
        let mut checked = 0;
        let mut x = -3.0f32;
        while x < 8.0 {
            assert_eq!(
                height_on(set.vertices_of(i), x).to_bits(),
                p.height_at(x).to_bits()
            );
            assert_eq!(set.height_at(i, x), p.height_at(x));
            x += 0.0137;
            checked += 1;
        }
        for v in &p.vertices {
            assert_eq!(height_on(set.vertices_of(i), v.x), p.height_at(v.x));
            assert!(p.height_at(v.x) >= v.z);
        }
        assert!(checked > 800);
    }
}

#[test]
fn first_vertex_at_or_after_is_the_lower_bound() {
    let v = [
        Vertex::new(0.0, 0.0),
        Vertex::new(1.0, 0.0),
        Vertex::new(1.0, 0.1),
        Vertex::new(2.0, 0.1),
    ];
    assert_eq!(first_vertex_at_or_after(&v, -1.0), 0);
    assert_eq!(first_vertex_at_or_after(&v, 0.0), 0);
    assert_eq!(first_vertex_at_or_after(&v, 0.5), 1);
    assert_eq!(first_vertex_at_or_after(&v, 1.0), 1);
    assert_eq!(first_vertex_at_or_after(&v, 1.5), 3);
    assert_eq!(first_vertex_at_or_after(&v, 2.5), 4);
    assert_eq!(first_vertex_at_or_after(&[], 2.5), 0);
    assert_eq!(height_on(&v, 1.0), 0.1);
    assert_eq!(height_on(&v, 0.5), 0.0);
    assert_eq!(height_on(&v, 1.5), 0.1);
    assert_eq!(height_on(&v, 9.0), 0.1);
    assert_eq!(height_on(&v, -9.0), 0.0);
    assert_eq!(height_on(&[], 1.0), 0.0);
    let _ = height_on(&v, f32::NAN); // no panic
}

/// Tag-balance check: every `<name ...>` has its `</name>` in order, `<.../>` closes itself.
fn balanced(svg: &str) -> usize {
    let mut stack: Vec<&str> = Vec::new();
    let mut elements = 0;
    let mut rest = svg;
    while let Some(i) = rest.find('<') {
        let end = rest[i..].find('>').expect("unterminated tag") + i;
        let tag = &rest[i + 1..end];
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(stack.pop(), Some(name.trim()), "mismatched </{name}>");
        } else {
            elements += 1;
            let name = tag.split_whitespace().next().unwrap().trim_end_matches('/');
            if !tag.ends_with('/') {
                stack.push(name);
            }
        }
        rest = &rest[end + 1..];
    }
    assert!(stack.is_empty(), "unclosed {stack:?}");
    elements
}

#[test]
fn svg_is_well_formed() {
    let course = Profile::from_spec("course").unwrap();
    let path: Vec<(f32, f32)> = (0..100)
        .map(|i| {
            let x = i as f32 * 0.07;
            (x, course.height_at(x) + 0.25)
        })
        .collect();
    let svg = profile_svg(&course, (-0.5, 7.5), Some(&path));
    assert!(svg.starts_with("<svg"));
    assert!(svg.trim_end().ends_with("</svg>"));
    let n = balanced(&svg);
    assert!(n > 20, "{n} elements");
    assert!(svg.contains("<title>course</title>"));
    assert!(svg.contains("stroke-dasharray"));
    assert!(svg.contains("<polyline"));
    assert!(svg.contains("width=\"1000\""));
    // names are escaped; a bad range and a NaN path fall back without panicking
    let mut odd = Profile::flat();
    odd.name = "a<b>&\"c\"".into();
    let svg = profile_svg(
        &odd,
        (f32::NAN, 1.0),
        Some(&[(f32::NAN, 0.0), (1.0, f32::INFINITY)]),
    );
    balanced(&svg);
    assert!(svg.contains("a&lt;b&gt;&amp;&quot;c&quot;"));
    assert!(!svg.contains("<polyline"));
}

#[test]
fn axis_ticks_are_nice_multiples_inside_the_range_printed_exactly() {
    use terrains::svg::ticks;
    // 3 m over about 12 ticks: steps of 0.5 m (not 0.2), printed with one decimal.
    let (t, d) = ticks(-0.5, 2.5, 12.0);
    assert_eq!(t, vec![-0.5, 0.0, 0.5, 1.0, 1.5, 2.0, 2.5]);
    assert_eq!(d, 1);
    // Whole numbers for a range of generations, printed without decimals.
    let (t, d) = ticks(1.0, 37.0, 8.0);
    assert_eq!((t, d), (vec![5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0], 0));
    // A 2 cm relief gets millimetre-scale steps with the decimals to print them.
    let (t, d) = ticks(0.0, 0.03, 6.0);
    assert_eq!(d, 3);
    assert_eq!(t.len(), 7);
    assert!((t[1] - 0.005).abs() < 1e-12);
}

#[test]
fn every_chart_opens_one_svg_element_of_its_size_on_white() {
    use terrains::svg::document;
    let d = document(1000.0, 412.5, "");
    assert!(
        d.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"1000\" height=\"412.5\"")
    );
    assert!(d.contains("viewBox=\"0 0 1000 412.5\">"));
    assert!(d.ends_with("<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"));
    // Extra attributes go on the element; closed, the document balances.
    let d = document(820.0f32, 60, " font-family=\"sans-serif\"");
    assert!(d.contains("viewBox=\"0 0 820 60\" font-family=\"sans-serif\">"));
    assert_eq!(balanced(&format!("{d}</svg>\n")), 2);
}
