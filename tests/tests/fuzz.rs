//! The fuzzer's quick runs (issue 38, item 3): every input parser, fed a few thousand mutated and
//! random inputs from the repo's own files, gives Ok with finite values or a one-line error, and
//! never panics or hangs; the runner itself is shown to catch each kind of finding; and each
//! finding of the longer run is held here as a regression case.

use quadcpg_tests::fuzz::{self, Budget, FindingKind, Report, Target, Verdict};

/// Fuzzes the target `name` with seed 1 for `n` inputs and asserts a clean run that reached both
/// sides of the parser.
fn clean(name: &str, n: u64) -> Report {
    let t = fuzz::target(name).unwrap_or_else(|| panic!("no fuzz target {name}"));
    assert!(!t.corpus.is_empty(), "{name}: an empty seed corpus");
    let r = fuzz::run(&t, 1, Budget::Inputs(n));
    let shown: Vec<String> = r
        .findings
        .iter()
        .take(3)
        .map(|f| {
            format!(
                "{} on {:?}",
                f.kind,
                f.input.chars().take(400).collect::<String>()
            )
        })
        .collect();
    assert_eq!(r.finding_count, 0, "{name}: {shown:#?}");
    assert_eq!(r.inputs, n);
    assert!(r.accepted > 0, "{name}: no input was accepted: {r:?}");
    assert!(r.rejected > 0, "{name}: no input was refused: {r:?}");
    r
}

#[test]
fn every_mutated_model_toml_is_accepted_finite_or_refused_in_one_line() {
    clean("model-toml", 8000);
}

#[test]
fn every_mutated_model_json_is_accepted_finite_or_refused_in_one_line() {
    clean("model-json", 12000);
}

#[test]
fn every_mutated_gain_table_is_accepted_finite_or_refused_in_one_line() {
    clean("gains-toml", 12000);
}

#[test]
fn every_mutated_json_gain_table_is_accepted_finite_or_refused_in_one_line() {
    clean("gains-json", 12000);
}

#[test]
fn every_mutated_campaign_is_accepted_finite_through_its_first_batch_or_refused_in_one_line() {
    clean("campaign", 6000);
}

#[test]
fn every_mutated_terrain_spec_is_accepted_finite_or_refused_in_one_line() {
    clean("terrain-spec", 12000);
}

#[test]
fn every_mutated_terrain_json_is_accepted_finite_or_refused_in_one_line() {
    clean("terrain-json", 12000);
}

#[test]
fn every_mutated_checkpoint_is_accepted_finite_or_refused_in_one_line() {
    clean("checkpoint", 6000);
}

#[test]
fn every_mutated_checkpoint_with_a_matching_checksum_is_accepted_finite_or_refused_in_one_line() {
    clean("checkpoint-state", 6000);
}

#[test]
fn every_mutated_work_batch_is_accepted_finite_or_refused_in_one_line() {
    clean("work-batch", 12000);
}

#[test]
fn every_mutated_push_is_accepted_finite_or_refused_in_one_line() {
    clean("push", 12000);
}

#[test]
fn every_mutated_reflex_list_is_accepted_or_refused_in_one_line() {
    clean("reflexes", 12000);
}

/// A parser with one flaw per kind of finding, each behind a word of the input.
fn flawed(text: &str) -> Verdict {
    match text {
        "boom" => panic!("flawed parser panics"),
        "nan" => Verdict::Accepted { finite: false },
        "two" => Verdict::Rejected {
            message: "line one\nline two".into(),
        },
        "cr" => Verdict::Rejected {
            message: "over\rwritten".into(),
        },
        "silent" => Verdict::Rejected {
            message: "  ".into(),
        },
        "slow" => {
            std::thread::sleep(fuzz::HANG_LIMIT + std::time::Duration::from_millis(100));
            Verdict::Accepted { finite: true }
        }
        "fine" => Verdict::Accepted { finite: true },
        _ => Verdict::rejected("bad input: expected a word"),
    }
}

#[test]
fn the_runner_reports_a_panic_a_nan_accepted_a_multi_line_or_empty_error_and_a_slow_input() {
    let words = [
        "fine", "boom", "nan", "two", "cr", "silent", "slow", "other",
    ];
    let t = Target {
        name: "flawed",
        corpus: words.map(String::from).to_vec(),
        run: flawed,
    };
    let r = fuzz::run(&t, 7, Budget::Inputs(words.len() as u64));
    assert_eq!(r.inputs, 8);
    let on = |word: &str| -> Vec<&FindingKind> {
        r.findings
            .iter()
            .filter(|f| f.input == word)
            .map(|f| &f.kind)
            .collect()
    };
    assert!(
        matches!(on("boom")[..], [FindingKind::Panic(m)] if m.contains("flawed parser panics") && m.contains("fuzz.rs")),
        "{:?}",
        on("boom")
    );
    assert_eq!(on("nan"), [&FindingKind::NotFinite]);
    assert!(matches!(on("two")[..], [FindingKind::MultiLineError(_)]));
    assert!(matches!(on("cr")[..], [FindingKind::MultiLineError(_)]));
    assert_eq!(on("silent"), [&FindingKind::EmptyError]);
    assert!(matches!(on("slow")[..], [FindingKind::Hang(d)] if *d > fuzz::HANG_LIMIT));
    assert!(on("fine").is_empty() && on("other").is_empty());
    assert_eq!(r.finding_count, 6);
    // The panic was counted as neither side; the rest were.
    assert_eq!((r.accepted, r.rejected), (3, 4));
}

#[test]
fn a_seed_names_a_run_exactly() {
    let corpus = fuzz::target("model-toml").expect("model-toml").corpus;
    let draw = |seed| {
        let mut rng = fuzz::FuzzRng::new(seed);
        (0..200)
            .map(|_| fuzz::next_input(&mut rng, &corpus))
            .collect::<Vec<_>>()
    };
    assert_eq!(draw(3), draw(3));
    assert_ne!(draw(3), draw(4));
    assert!(draw(3).iter().all(|s| s.len() <= fuzz::MAX_INPUT));
}

// ---------------------------------------------------------------------------------------------
// Regression cases: the findings of the longer run, each with its input.

/// Asserts `verdict` is a rejection on one line containing every one of `parts`.
fn refused_in_one_line(verdict: Verdict, parts: &[&str]) {
    match verdict {
        Verdict::Rejected { message } => {
            assert!(
                !message.contains('\n') && !message.contains('\r'),
                "{message:?}"
            );
            for p in parts {
                assert!(message.contains(p), "{message:?} lacks {p:?}");
            }
        }
        v => panic!("accepted: {v:?}"),
    }
}

/// Runs the target `name` on one input.
fn verdict(name: &str, input: &str) -> Verdict {
    (fuzz::target(name).expect("a target").run)(input)
}

#[test]
fn a_model_key_with_a_newline_is_named_escaped_on_one_line() {
    // model-json: `{"knee_motor": {"a\nb": 1}}` gave "model: knee_motor.a<newline>b: ...".
    let v = verdict("model-json", r#"{"knee_motor": {"a\nb": 1.0}}"#);
    refused_in_one_line(v, &["knee_motor.a\\nb", "unknown field"]);
    let v = verdict("model-toml", "[sim]\n\"a\\nb\" = 1\n");
    refused_in_one_line(v, &["sim.a\\nb"]);
}

#[test]
fn a_gain_key_with_a_newline_or_a_carriage_return_is_refused_on_one_line() {
    // gains-json: `{"a\nb": 1}` gave the path "a<newline>b"; `{"k_\r": 1}` an unknown field
    // `k_<CR>` that `one_line` kept (it split at "\n" only).
    refused_in_one_line(verdict("gains-json", r#"{"a\nb": 1.0}"#), &["a\\nb"]);
    refused_in_one_line(
        verdict("gains-json", r#"{"k_\r": 1.0}"#),
        &["unknown field"],
    );
    refused_in_one_line(
        verdict("gains-toml", "[schedule]\n\"u0\\n\" = 1\n"),
        &["schedule"],
    );
}

#[test]
fn a_campaign_key_with_a_newline_is_named_escaped_on_one_line() {
    // campaign: a quoted bounds key "a\nb" gave "search.bounds.a<newline>b: no gain is named";
    // a randomised model key the same in "scenarios.randomize_model.a<newline>b".
    let v = verdict("campaign", "[search.bounds]\n\"a\\nb\" = [0.0, 1.0]\n");
    refused_in_one_line(v, &["search.bounds.a\\nb", "no gain is named"]);
    let v = verdict(
        "campaign",
        "[scenarios]\nmodel_variants = 2\n[scenarios.randomize_model]\n\"a\\nb\" = 0.1\n",
    );
    refused_in_one_line(
        v,
        &["scenarios.randomize_model.a\\nb", "expected a model path"],
    );
}

#[test]
fn a_checkpoint_whose_pending_gain_is_beyond_f32_is_refused_naming_the_field() {
    // checkpoint-state: a pending batch's gain of 3.5e38 read as an infinite f32 (serde's f64 to
    // f32 cast) and was accepted: the resumed run would have stepped it.
    let text = std::fs::read_to_string(
        fuzz::repo_root().join("optimizer/tests/fixtures/codesign_pending.json"),
    )
    .expect("the fixture");
    let at = text.find("\"tau_prime\":").expect("a pending gain table") + "\"tau_prime\":".len();
    let end = at + text[at..].find([',', '}']).expect("its value ends");
    let bad = format!("{}3.5e38{}", &text[..at], &text[end..]);
    let v = verdict("checkpoint-state", &bad);
    refused_in_one_line(v, &["not finite", "tau_prime"]);
    // The fixture as it is still reads.
    assert_eq!(
        verdict("checkpoint", &text),
        Verdict::Accepted { finite: true }
    );
}

#[test]
fn a_reflex_list_with_a_newline_is_refused_on_one_line() {
    // reflexes: "tsr,a\nb" gave `unknown reflex "a<newline>b"` from parse_reflexes, unescaped.
    refused_in_one_line(
        verdict("reflexes", "tsr,a\nb"),
        &["--reflexes", "unknown reflex"],
    );
}

#[test]
fn a_work_batch_with_a_carriage_return_in_a_key_is_refused_on_one_line() {
    // work-batch: an unknown gain `tau_<CR>ime` survived `one_line`.
    let w = fuzz::target("work-batch").expect("work-batch").corpus[0].clone();
    let bad = w.replacen("\"tau_prime\"", "\"tau_\\rime\"", 1);
    assert_ne!(bad, w);
    refused_in_one_line(verdict("work-batch", &bad), &["unknown field"]);
}

#[test]
fn a_nan_radius_of_a_disabled_refinement_is_refused_not_kept_for_the_checkpoint() {
    // campaign: the paper preset with `min_radius = +nan` was accepted (refine is off, so its
    // radii went unchecked), and its checkpoint, with the NaN written as null, would not read back.
    let paper = std::fs::read_to_string(
        fuzz::repo_root().join("optimizer/src/campaign/presets/paper.toml"),
    )
    .expect("the paper preset");
    let bad = paper.replacen("min_radius = 0.01", "min_radius = +nan", 1);
    assert_ne!(bad, paper);
    refused_in_one_line(verdict("campaign", &bad), &["refine.min_radius", "finite"]);
}

#[test]
fn a_per_generation_near_the_integer_limit_is_refused_without_overflow() {
    // checkpoint-state: a per_generation of 2^63 - 1 or 2^63 overflowed `population x
    // per_generation` in the budget check (a panic in a debug build, a wrapped check in release).
    let v = verdict(
        "campaign",
        "[scenarios]\nper_generation = 9223372036854775807\n",
    );
    refused_in_one_line(v, &["budget.episodes"]);
    let text = std::fs::read_to_string(
        fuzz::repo_root().join("optimizer/tests/fixtures/codesign_pending.json"),
    )
    .expect("the fixture");
    for huge in ["9223372036854775807", "9223372036854775808"] {
        let bad = text.replacen(
            "\"per_generation\":2",
            &format!("\"per_generation\":{huge}"),
            1,
        );
        assert_ne!(bad, text);
        refused_in_one_line(verdict("checkpoint-state", &bad), &["episodes"]);
    }
}

#[test]
fn a_checksum_with_a_newline_is_shown_escaped_on_one_line() {
    // checkpoint: a checksum of "\n" was echoed raw in "checksum mismatch (file says ...".
    let text = std::fs::read_to_string(
        fuzz::repo_root().join("optimizer/tests/fixtures/codesign_pending.json"),
    )
    .expect("the fixture");
    let at = text.find("\"checksum\":\"").expect("a checksum") + "\"checksum\":\"".len();
    let bad = format!("{}\\n{}", &text[..at], &text[at + 16..]);
    refused_in_one_line(
        verdict("checkpoint", &bad),
        &["checksum mismatch", "file says \\n"],
    );
}
