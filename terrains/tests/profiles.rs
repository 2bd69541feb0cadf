//! Claims about the built-in terrains, each checked against a number.

use terrains::{
    FEATURE_START_X, Piece, Profile, ProfileBuilder, ROUGH_SPACING, RUN_IN_START_X, RUN_OUT_END_X,
    Vertex,
};

fn spec(s: &str) -> Profile {
    Profile::from_spec(s).unwrap_or_else(|e| panic!("{e}"))
}

fn assert_close(a: f32, b: f32, tol: f32) {
    assert!((a - b).abs() <= tol, "{a} != {b} (tol {tol})");
}

/// Every built profile: run-in at z = 0 from -2 to >= 1, last vertex at x = 1000, valid.
fn assert_frame(p: &Profile) {
    p.validate().unwrap();
    assert_eq!(
        p.vertices[0],
        Vertex::new(RUN_IN_START_X, 0.0),
        "{}",
        p.name
    );
    for v in p.vertices.iter().take_while(|v| v.x < FEATURE_START_X) {
        assert_eq!(v.z, 0.0, "{}: run-in not flat at x = {}", p.name, v.x);
    }
    assert!(
        p.vertices.contains(&Vertex::new(FEATURE_START_X, 0.0)),
        "{}",
        p.name
    );
    let last = p.vertices.last().unwrap();
    assert_eq!(last.x, RUN_OUT_END_X, "{}", p.name);
    assert!(p.goal_x > FEATURE_START_X && p.goal_x < 100.0, "{}", p.name);
}

#[test]
fn flat_is_level_with_goal_at_two_metres() {
    let p = spec("flat");
    assert_frame(&p);
    assert_eq!(p.name, "flat");
    assert_eq!(p.goal_x, 2.0);
    assert_eq!(p, Profile::flat());
    for x in [-5.0, -2.0, 0.0, 1.0, 2.0, 500.0, 2000.0] {
        assert_eq!(p.height_at(x), 0.0);
    }
    assert!(p.convex_corners().is_empty());
}

#[test]
fn slope_height_rises_by_tan_deg_times_run() {
    for deg in [12.0f32, -12.0, 30.0, -30.0, 5.5, 0.0] {
        let p = spec(&format!("slope:{deg}"));
        assert_frame(&p);
        let rise = (deg as f64).to_radians().tan() as f32 * 1.5;
        assert_close(p.height_at(2.5), rise, 1e-6);
        assert_close(p.height_at(1.75), rise / 2.0, 1e-6);
        assert_close(p.end_height(), rise, 1e-6);
        assert_close(p.height_at(100.0), rise, 1e-6);
        assert_eq!(p.goal_x, 3.0);
    }
    // tan 12° · 1.5 = 0.31883 m
    assert_close(spec("slope:12").height_at(2.5), 0.318_83, 1e-5);
}

#[test]
fn slope_up_has_one_convex_corner_at_the_crest_and_down_at_the_brink() {
    let up = spec("slope:12");
    let c = up.convex_corners();
    assert_eq!(c.len(), 1);
    assert_close(c[0].x, 2.5, 1e-6);
    let down = spec("slope:-12");
    let c = down.convex_corners();
    assert_eq!(c.len(), 1);
    assert_eq!(c[0], Vertex::new(1.0, 0.0));
}

#[test]
fn step_has_vertical_faces_and_two_convex_corners() {
    let p = spec("step:0.03");
    assert_frame(&p);
    let v = &p.vertices;
    let faces: Vec<_> = v.windows(2).filter(|w| w[0].x == w[1].x).collect();
    assert_eq!(faces.len(), 2);
    assert_eq!(faces[0][0], Vertex::new(1.0, 0.0));
    assert_eq!(faces[0][1], Vertex::new(1.0, 0.03));
    assert_close(faces[1][0].x, 1.3, 1e-6);
    assert_eq!(faces[1][1].z, 0.0);
    let c = p.convex_corners();
    assert_eq!(c.len(), 2);
    assert_eq!(c[0], Vertex::new(1.0, 0.03));
    assert_close(c[1].x, 1.3, 1e-6);
    assert_eq!(c[1].z, 0.03);
    // At a vertical face the higher side counts.
    assert_eq!(p.height_at(1.0), 0.03);
    assert_eq!(p.height_at(faces[1][0].x), 0.03);
    assert_eq!(p.height_at(0.999), 0.0);
    assert_eq!(p.height_at(1.15), 0.03);
    assert_eq!(p.height_at(1.301), 0.0);
    assert_close(p.goal_x, 1.8, 1e-6);
}

#[test]
fn bumps_are_five_raised_cosine_humps_of_height_h() {
    let h = 0.03;
    let p = spec("bumps:0.03");
    assert_frame(&p);
    let period = 0.2 + 0.15;
    for k in 0..5 {
        let start = 1.0 + period * k as f32;
        assert_close(p.height_at(start + 0.1), h, 1e-6); // crest
        assert_close(p.height_at(start), 0.0, 1e-6);
        assert_close(p.height_at(start + 0.2), 0.0, 1e-6);
        assert_close(p.height_at(start + 0.275), 0.0, 1e-6); // flat between
        // quarter point of a raised cosine: H/2, exactly a vertex (8 segments)
        assert_close(p.height_at(start + 0.05), h / 2.0, 1e-6);
    }
    assert_close(p.goal_x, 2.6 + 0.5, 1e-6);
    // 8 segments per hump: 7 interior vertices each, 5 humps.
    let raised = p.vertices.iter().filter(|v| v.z > 0.0).count();
    assert_eq!(raised, 35);
    let max = p.vertices.iter().map(|v| v.z).fold(0.0, f32::max);
    assert_close(max, h, 1e-7);
    // Convex vertices: the top 3 of each hump (s = 3/8, 1/2, 5/8).
    assert_eq!(p.convex_corners().len(), 15);
}

#[test]
fn course_contains_slope_obstacle_and_bumps() {
    let p = spec("course");
    assert_frame(&p);
    assert_eq!(p.name, "course");
    let top = (12f64.to_radians().tan()) as f32;
    assert_close(p.height_at(2.0), top, 1e-6); // up 12° over 1 m
    assert_close(p.height_at(2.25), top, 1e-6); // plateau
    assert_close(p.height_at(3.0), top / 2.0, 1e-6); // halfway down
    assert_close(p.height_at(3.75), 0.0, 1e-6);
    assert_close(p.height_at(4.15), 0.03, 1e-6); // block 4.0..4.3
    assert_close(p.height_at(4.5), 0.0, 1e-6);
    assert_close(p.height_at(4.9), 0.03, 1e-6); // first bump crest 4.8..5.0
    assert_close(p.height_at(6.3), 0.03, 1e-6); // last bump crest 6.2..6.4
    assert_close(p.goal_x, 6.9, 1e-6);
    // corners: slope crest (2.0), plateau brink (2.5), block's two top edges, 5 × 3 hump tops
    assert_eq!(p.convex_corners().len(), 2 + 2 + 15);
}

#[test]
fn composition_places_pieces_half_a_metre_apart_at_end_height() {
    let p = spec(" Slope:12.0 + step:3e-2 ");
    assert_frame(&p);
    assert_eq!(p.name, "slope:12+step:0.03");
    let top = spec("slope:12").height_at(2.5);
    // slope 1.0..2.5, flat 2.5..3.0, block 3.0..3.3 on top of the slope height
    assert_close(p.height_at(2.75), top, 1e-6);
    assert_close(p.height_at(3.15), top + 0.03, 1e-6);
    assert_close(p.height_at(3.5), top, 1e-6);
    assert_close(p.goal_x, 3.3 + 0.5, 1e-6);
    // up then down returns to z = 0 exactly
    let updown = spec("slope:12+slope:-12");
    assert_eq!(updown.end_height(), 0.0);
    assert_close(updown.goal_x, 1.0 + 1.5 + 0.5 + 1.5 + 0.5, 1e-6);
}

#[test]
fn course_matches_its_composition_except_lengths() {
    let course = spec("course");
    let comp = spec("slope:12+slope:-12+step:0.03+bumps:0.03");
    assert_eq!(comp.convex_corners().len(), course.convex_corners().len());
    assert_eq!(comp.vertices.len(), course.vertices.len());
    // the composition's slopes are 1.5 m long, the course's 1.0 m: 1.0 m longer in all
    assert_close(comp.goal_x - course.goal_x, 1.0, 1e-5);
}

#[test]
fn builder_pieces_append_at_end_height() {
    let mut b = ProfileBuilder::new();
    b.push(&Piece::Slope {
        deg: 45.0,
        run: 0.2,
    })
    .push(&Piece::Step {
        height: 0.1,
        length: 0.4,
    })
    .push(&Piece::Flat { length: 1.0 });
    assert_close(b.end_x(), 2.6, 1e-6);
    assert_close(b.end_z(), 0.2, 1e-6);
    let p = b.finish("custom", 0.25);
    p.validate().unwrap();
    assert_close(p.height_at(1.4), 0.3, 1e-6);
    assert_close(p.goal_x, 2.85, 1e-6);
    assert_eq!(p.vertices.last().unwrap().x, 1000.0);
}

#[test]
fn json_round_trips_and_invalid_json_profiles_are_rejected() {
    let p = spec("course");
    let back = Profile::from_json(&p.to_json()).unwrap();
    assert_eq!(back, p);
    let bad_order = r#"{"name":"x","vertices":[{"x":1,"z":0},{"x":0,"z":0}],"goal_x":1}"#;
    let e = Profile::from_json(bad_order).unwrap_err().to_string();
    assert!(e.contains("non-decreasing"), "{e}");
    let one = r#"{"name":"x","vertices":[{"x":1,"z":0}],"goal_x":1}"#;
    assert!(
        Profile::from_json(one)
            .unwrap_err()
            .to_string()
            .contains("at least 2")
    );
    let e = Profile::from_json("{not json").unwrap_err().to_string();
    assert!(e.starts_with("terrain JSON: ") && !e.contains('\n'), "{e}");
}

#[test]
fn drop_is_one_vertical_face_down_with_the_ground_going_on_below() {
    let p = spec("drop:0.05");
    assert_frame(&p);
    let faces: Vec<_> = p.vertices.windows(2).filter(|w| w[0].x == w[1].x).collect();
    assert_eq!(faces.len(), 1);
    assert_eq!(faces[0][0], Vertex::new(1.0, 0.0));
    assert_eq!(faces[0][1], Vertex::new(1.0, -0.05));
    assert_eq!(p.end_height(), -0.05);
    // The brink is a convex corner (where a shank can catch), the foot of the face is not.
    assert_eq!(p.convex_corners(), vec![Vertex::new(1.0, 0.0)]);
    assert_eq!(p.height_at(0.999), 0.0);
    assert_eq!(p.height_at(1.001), -0.05);
    assert_close(p.goal_x, 1.5, 1e-6);
    // In a series the next piece starts at the lower level.
    let s = spec("drop:0.05+step:0.03");
    assert_close(s.height_at(1.75), -0.02, 1e-6);
}

#[test]
fn rough_ground_draws_heights_in_zero_to_a_every_ten_centimetres_from_its_seed() {
    let p = spec("rough:7:0.02");
    assert_frame(&p);
    assert_eq!(p.name, "rough:7:0.02");
    let inner: Vec<_> = p
        .vertices
        .iter()
        .filter(|v| v.x > FEATURE_START_X && v.x < FEATURE_START_X + 2.0)
        .collect();
    assert_eq!(inner.len(), 19, "2 m at 0.1 m spacing: 19 drawn heights");
    for (k, v) in inner.iter().enumerate() {
        assert_close(v.x, FEATURE_START_X + ROUGH_SPACING * (k + 1) as f32, 1e-5);
        assert!(
            (0.0..=0.02).contains(&v.z),
            "height {} outside [0, 0.02]",
            v.z
        );
    }
    // Uniform in [0, A]: 19 draws spread over most of the range, mean near A/2.
    let mean = inner.iter().map(|v| v.z).sum::<f32>() / inner.len() as f32;
    assert!((0.006..0.014).contains(&mean), "mean height {mean}");
    let (lo, hi) = inner
        .iter()
        .fold((1.0f32, 0.0f32), |(l, h), v| (l.min(v.z), h.max(v.z)));
    assert!(lo < 0.005 && hi > 0.015, "range [{lo}, {hi}]");
    // It ends at the ground's level, the goal half a metre on.
    assert_eq!(p.height_at(3.0), 0.0);
    assert_close(p.goal_x, 3.5, 1e-5);
    // The same seed is the same ground bit for bit; another seed is other ground; a larger
    // amplitude scales the same draws.
    assert_eq!(spec("rough:7:0.02"), p);
    assert_ne!(spec("rough:8:0.02").vertices, p.vertices);
    let tall = spec("rough:7:0.04");
    for (a, b) in tall.vertices.iter().zip(&p.vertices) {
        assert_close(a.z, 2.0 * b.z, 1e-6);
    }
}

#[test]
fn rough_piece_of_another_length_keeps_its_spacing() {
    let mut b = ProfileBuilder::new();
    b.push(&Piece::Rough {
        seed: 3,
        amplitude: 0.01,
        length: 0.5,
    });
    let p = b.finish("r", 0.5);
    let inner = p.vertices.iter().filter(|v| v.x > 1.0 && v.x < 1.5).count();
    assert_eq!(inner, 4);
    assert_close(p.goal_x, 2.0, 1e-6);
}

#[test]
fn the_largest_rise_is_a_steps_face_a_bumps_height_and_a_slopes_rise_over_the_run() {
    let run = 0.3;
    assert_eq!(spec("flat").largest_rise(run), 0.0);
    for (s, h) in [
        ("step:0.03", 0.03),
        ("drop:0.05", 0.05),
        ("bumps:0.04", 0.04),
        ("step:0.15", 0.15),
    ] {
        assert_close(spec(s).largest_rise(run), h, 1e-6);
    }
    let slope = 0.3 * 12f32.to_radians().tan();
    assert_close(spec("slope:12").largest_rise(run), slope, 1e-5);
    assert_close(spec("slope:-12").largest_rise(run), slope, 1e-5);
    assert_close(spec("course").largest_rise(run), slope, 1e-5);
    // A shorter run sees less of the slope, and the whole of the block.
    assert_close(spec("course").largest_rise(0.1), 0.03, 1e-6);
    let wall = Profile::from_json(
        r#"{"name": "wall", "vertices": [{"x": -2, "z": 0}, {"x": 1, "z": 0}, {"x": 1, "z": 2}, {"x": 9, "z": 2}], "goal_x": 5}"#,
    )
    .unwrap();
    assert_close(wall.largest_rise(run), 2.0, 1e-6);
}
