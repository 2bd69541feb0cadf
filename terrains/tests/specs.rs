//! Claims about SPEC parsing errors and the random terrains.

use terrains::{
    Profile, RandomFamily, RandomFeature, TerrainError, bump_height_for, random_family,
    random_profile, slope_deg_for, step_height_for,
};

#[test]
fn bad_specs_give_one_line_errors_not_panics() {
    let cases: &[(&str, &str)] = &[
        (
            "slope:abc",
            "DEG must be a number of degrees, e.g. slope:12",
        ),
        ("step:0.5", "obstacle height 0.5 m is outside (0, 0.15] m"),
        ("step:0", "obstacle height 0 m is outside (0, 0.15] m"),
        ("bumps:0.2", "bump height 0.2 m is outside (0, 0.1] m"),
        ("slope:31", "slope 31 deg is outside [-30, 30] deg"),
        ("slope:NaN", "DEG must be a number"),
        ("step:inf", "H must be an obstacle height"),
        ("slope", "slope needs a parameter, e.g. slope:12"),
        ("slope:1:2", "takes exactly one parameter"),
        ("flat:3", "flat takes no parameter"),
        (
            "hill:3",
            "unknown terrain kind \"hill\"; expected one of flat, slope:DEG, step:H, drop:H, bumps:H, rough:SEED:A, course, random:SEED[:DIFFICULTY]",
        ),
        ("", "empty"),
        ("random:-1", "SEED \"-1\" must be a non-negative integer"),
        ("random:1:2", "difficulty 2 is outside [0, 1]"),
        ("random:1:x", "DIFFICULTY must be a number in [0, 1]"),
        ("slope:12+", "piece 2 \"\": empty terrain"),
        ("slope:12+step:9", "piece 2 \"step:9\": obstacle height 9 m"),
        ("drop:-0.02", "drop height -0.02 m is outside (0, 0.15] m"),
        ("drop:0", "drop height 0 m is outside (0, 0.15] m"),
        ("drop", "drop needs a parameter, e.g. drop:0.05"),
        (
            "rough:7",
            "rough takes SEED and AMPLITUDE, e.g. rough:7:0.02",
        ),
        (
            "rough:-7:0.02",
            "SEED \"-7\" must be a non-negative integer",
        ),
        (
            "rough:7:-0.01",
            "rough amplitude -0.01 m is outside (0, 0.1] m",
        ),
        ("rough:7:x", "AMPLITUDE must be a height in m"),
    ];
    for (s, want) in cases {
        let e = Profile::from_spec(s).expect_err(s);
        assert!(matches!(e, TerrainError::Spec { .. }));
        let msg = e.to_string();
        assert!(msg.starts_with(&format!("terrain spec {s:?}: ")), "{msg}");
        assert!(msg.contains(want), "{s}: {msg}");
        assert!(!msg.contains('\n'), "{msg}");
    }
    let long_x = "x".repeat(10_000);
    let many_plus = "+".repeat(100);
    let garbage = [
        "\n",
        "+",
        "++",
        ":",
        "::::",
        "slope:",
        "slope:-",
        "slope:1e40",
        "step:-0.01",
        "bumps:-inf",
        "random:",
        "random:18446744073709551616",
        "random::",
        "random:1:",
        "random:1:nan",
        "course:1",
        "🦀",
        "slope:12\n+step:9\r",
        "\0",
        "step:0x10",
        "slope:+12",
        "a+b+c",
        "random:1:0.5:3",
        "  ",
        "STEP:0.03x",
        &long_x,
        &many_plus,
        "\"slope:1\"",
    ];
    for g in garbage {
        let msg = match Profile::from_spec(g) {
            Ok(p) => panic!("{g:?} parsed as {}", p.name),
            Err(e) => e.to_string(),
        };
        assert!(!msg.contains('\n') && !msg.contains('\r'), "{msg}");
        assert!(msg.len() < 20_500, "{}", msg.len());
    }
    // Every byte string of length <= 2 over a small alphabet: no panic.
    let alphabet = [b'a', b':', b'+', b'1', b'.', b'-', b'e', b' '];
    for &a in &alphabet {
        for &b in &alphabet {
            let _ = Profile::from_spec(std::str::from_utf8(&[a, b]).unwrap());
        }
    }
}

#[test]
fn specs_parse_case_and_space_insensitively_to_canonical_names() {
    let p: Profile = " STEP : 0.030 ".parse().unwrap();
    assert_eq!(p.name, "step:0.03");
    assert_eq!(Profile::from_spec("slope:-0").unwrap().name, "slope:0");
    assert_eq!(Profile::from_spec("random:7").unwrap().name, "random:7:0.5");
    let c = Profile::from_spec("flat+course+random:3:1").unwrap();
    assert_eq!(c.name, "flat+course+random:3:1");
    c.validate().unwrap();
}

#[test]
fn random_same_seed_same_profile_bitwise() {
    for seed in [0u64, 1, 42, u64::MAX] {
        for d in [0.0f32, 0.37, 1.0] {
            let a = random_profile(seed, d);
            let b = random_profile(seed, d);
            assert_eq!(
                bytemuck::cast_slice::<_, u8>(&a.vertices),
                bytemuck::cast_slice::<_, u8>(&b.vertices)
            );
            assert_eq!(a.goal_x.to_bits(), b.goal_x.to_bits());
            let via_spec = Profile::from_spec(&format!("random:{seed}:{d}")).unwrap();
            assert_eq!(via_spec, a);
            assert_eq!(a.name, format!("random:{seed}:{d}"));
        }
    }
    assert_eq!(
        random_profile(5, 0.5),
        Profile::from_spec("random:5").unwrap()
    );
    // Different seeds give different profiles.
    let distinct: std::collections::HashSet<Vec<u8>> = (0..20u64)
        .map(|s| bytemuck::cast_slice(&random_profile(s, 0.5).vertices).to_vec())
        .collect();
    assert!(distinct.len() >= 18, "{}", distinct.len());
}

#[test]
fn difficulty_interpolates_parameters_linearly() {
    assert_eq!(slope_deg_for(0.0), 2.0);
    assert_eq!(slope_deg_for(1.0), 15.0);
    assert_eq!(step_height_for(0.0), 0.005);
    assert_eq!(step_height_for(1.0), 0.05);
    assert_eq!(bump_height_for(0.0), 0.005);
    assert_eq!(bump_height_for(1.0), 0.04);
    for f in [slope_deg_for, step_height_for, bump_height_for] {
        let mid = f(0.5);
        assert!((mid - (f(0.0) + f(1.0)) / 2.0).abs() < 1e-6);
        assert!((f(0.25) - (0.75 * f(0.0) + 0.25 * f(1.0))).abs() < 1e-6);
    }
}

#[test]
fn random_features_start_between_one_and_one_and_a_half_metres_and_match_difficulty() {
    let mut families = std::collections::HashSet::new();
    let mut singles = std::collections::HashSet::new();
    for seed in 0..200u64 {
        let d = (seed % 11) as f32 / 10.0;
        let p = random_profile(seed, d);
        p.validate().unwrap();
        assert_eq!(p.vertices[0].x, -2.0);
        assert_eq!(p.vertices.last().unwrap().x, 1000.0);
        // the feature starts at the last z = 0 vertex before the first raised/lowered one
        let first = p.vertices.iter().position(|v| v.z != 0.0).unwrap();
        let start = p.vertices[first - 1].x;
        let family = random_family(seed);
        families.insert(std::mem::discriminant(&family));
        if let RandomFamily::Single(f) = family {
            singles.insert(f);
        }
        assert!(
            (1.0 - 1e-5..=1.5 + 1e-5).contains(&start),
            "seed {seed}: {start} {family:?}"
        );
        let zmax = p.vertices.iter().map(|v| v.z).fold(f32::MIN, f32::max);
        let zmin = p.vertices.iter().map(|v| v.z).fold(f32::MAX, f32::min);
        match family {
            RandomFamily::Single(RandomFeature::Step) => {
                assert!((zmax - step_height_for(d)).abs() < 1e-6)
            }
            RandomFamily::Single(RandomFeature::Bumps) => {
                assert!((zmax - bump_height_for(d)).abs() < 1e-6)
            }
            RandomFamily::Single(RandomFeature::SlopeUp) => {
                let rise = (slope_deg_for(d) as f64).to_radians().tan() as f32 * 1.5;
                assert!((zmax - rise).abs() < 1e-6)
            }
            RandomFamily::Single(RandomFeature::SlopeDown) => {
                let rise = (slope_deg_for(d) as f64).to_radians().tan() as f32 * 1.5;
                assert!((zmin + rise).abs() < 1e-6)
            }
            RandomFamily::Mixed(..) => {}
        }
    }
    assert_eq!(families.len(), 2, "both single and mixed families drawn");
    assert_eq!(singles.len(), 4, "all four features drawn");
}
