//! Campaigns end to end on the CPU backend: a tiny campaign stopped after k batches, written to
//! a checkpoint, read back and resumed ends exactly as the uninterrupted run; corrupt
//! checkpoints are refused.

use engine::{CpuBackend, Model};
use optimizer::Evaluator;
use optimizer::campaign::Campaign;
use optimizer::checkpoint::{from_text, to_text};
use optimizer::report::{best_toml, history_csv, report_md};
use optimizer::run::{CmaSearch, RunState, Stage, StoredModel};

const TINY: &str = r#"
name = "tiny"
seed = 11

[search]
population = 4
sigma0 = 0.3

[search.bounds]
k_tsr = [4.0, 12.0]
k_er = [0.0, 10.0]

[budget]
evaluations = 11

[refine]
enabled = true
evaluations = 3
batch = 3

[scenarios]
per_generation = 3
duration_s = 1.0

[[scenarios.families]]
kind = "step"
difficulty = [0.1, 0.3]

[[scenarios.families]]
kind = "slope_up"

[selection]
candidates = 2
scenarios = 3

[report]
test_episodes = 4
random_search = true
"#;

mod common;
use common::provenance;

fn fresh() -> RunState {
    let c = Campaign::from_toml(TINY).unwrap();
    let p = provenance(&c);
    RunState::new(c, None, p).unwrap()
}

/// `state` driven to its end on `backend`.
fn run_to_done(mut state: RunState, backend: &mut CpuBackend, model: &Model) -> RunState {
    let mut runner = Evaluator::new(backend, model);
    state.drive(&mut runner, |_, _| Ok(true)).unwrap();
    state
}

fn without_timestamps(text: &str) -> String {
    text.lines()
        .filter(|l| !l.contains("_at = "))
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn a_campaign_stopped_after_k_batches_and_resumed_from_its_checkpoint_ends_identically() {
    let model = Model::default();
    let mut backend = CpuBackend::with_threads(2).unwrap();
    let mut whole = fresh();
    let mut runner = Evaluator::new(&mut backend, &model);
    let mut batches = 0;
    whole
        .drive(&mut runner, |_, _| {
            batches += 1;
            Ok(true)
        })
        .unwrap();
    assert_eq!(whole.solver.stage, Stage::DONE);
    // 2 CMA-ES generations of 4, 1 refinement iteration of 3, random search 11 in batches of 4
    // (4, 4, 3), the selection and the test.
    assert_eq!(batches, 2 + 1 + 3 + 1 + 1);
    assert_eq!(whole.solver.spent(Stage::CMA).evaluations, 8);
    assert_eq!(whole.solver.spent(Stage::REFINE).evaluations, 3);
    assert_eq!(whole.solver.spent(Stage::RANDOM).evaluations, 11);
    // One account of episodes: 33 for the search, exactly as many for random search.
    assert_eq!(whole.tuned_episodes(), 33);
    assert_eq!(whole.solver.spent(Stage::RANDOM).episodes, 33);
    assert_eq!(
        whole
            .solver
            .solvers
            .get::<CmaSearch>()
            .unwrap()
            .generations
            .len(),
        2
    );
    assert_eq!(whole.archive.tested.len(), 3);

    assert_resumes_to(&whole, fresh, &[1, 3, 5], &mut backend, &model);
    assert!(report_md(&whole).contains("Held-out test"));
}

/// Stops a fresh run after each of `ks` batches, keeps only its checkpoint text ("kill"),
/// resumes from it and checks the end is `whole`'s: best.toml, history.csv and the whole state.
fn assert_resumes_to(
    whole: &RunState,
    fresh: impl Fn() -> RunState,
    ks: &[u32],
    backend: &mut CpuBackend,
    model: &Model,
) {
    for &k in ks {
        let mut part = fresh();
        let mut runner = Evaluator::new(backend, model);
        let mut done = 0;
        while done < k {
            if part.advance(&mut runner).unwrap().is_some() {
                done += 1;
            }
        }
        let text = to_text(&part);
        drop(part);
        let mut resumed = from_text(&text).unwrap();
        let mut runner = Evaluator::new(backend, model);
        resumed.drive(&mut runner, |_, _| Ok(true)).unwrap();
        assert_eq!(
            without_timestamps(&best_toml(&resumed)),
            without_timestamps(&best_toml(whole)),
            "best.toml after a stop at batch {k}"
        );
        assert_eq!(history_csv(&resumed), history_csv(whole));
        assert_eq!(&resumed, whole, "the whole state, stop at batch {k}");
    }
}

#[test]
fn a_corrupt_checkpoint_is_refused_with_a_reason() {
    let s = fresh();
    let text = to_text(&s);
    assert_eq!(from_text(&text).unwrap(), s);
    let truncated = &text[..text.len() / 2];
    let e = from_text(truncated).unwrap_err();
    assert!(e.contains("not valid JSON"), "{e}");
    // One digit changed inside the state: valid JSON, wrong checksum.
    let tampered = text.replacen("\"cma_batches\":0", "\"cma_batches\":1", 1);
    assert_ne!(tampered, text);
    let e = from_text(&tampered).unwrap_err();
    assert!(e.contains("checksum mismatch"), "{e}");
    let e = from_text("{\"format\": \"something else\"}").unwrap_err();
    assert!(e.contains("format"), "{e}");
    let other = text.replacen("\"version\":3", "\"version\":99", 1);
    let e = from_text(&other).unwrap_err();
    assert!(e.contains("version 99"), "{e}");
}

#[test]
fn model_values_are_co_designed_and_each_candidate_runs_its_own_model() {
    use engine::Gains;
    use engine::ModelValueId;
    use engine::controller::REFLEX_ALL;
    use optimizer::report::{best_csv, best_model_toml};
    use optimizer::search::space::{ModelValues, apply_model_values};

    let model = Model::default();
    let mut backend = CpuBackend::with_threads(2).unwrap();
    // The same gains on two models: a hip motor with a 0.05 N·m limit cannot walk.
    let weak = apply_model_values(
        &model,
        &ModelValues(vec![(ModelValueId::of("hip_motor.torque_limit"), 0.05)]),
    )
    .unwrap();
    let c = Campaign::from_toml(
        "[scenarios]\nper_generation = 4\n[[scenarios.families]]\nkind = \"flat\"\n",
    )
    .unwrap();
    let scenarios =
        c.scenarios
            .distribution()
            .sample(3, optimizer::search::rng::Split::Search, 0, 4);
    let mut runner = Evaluator::new(&mut backend, &model);
    let g = Gains::default();
    let o = runner
        .outcomes_with_models(
            &[g, g],
            Some(&[model.clone(), weak]),
            &scenarios,
            3.0,
            REFLEX_ALL,
        )
        .unwrap();
    let progress = |v: &[optimizer::objective::Outcome]| v.iter().map(|o| o.progress).sum::<f64>();
    assert!(
        progress(&o[0]) > progress(&o[1]) + 0.2,
        "{} vs {}",
        progress(&o[0]),
        progress(&o[1])
    );
    // Without models: the runner's own model, as before.
    let same = runner.outcomes(&[g], &scenarios, 3.0, REFLEX_ALL).unwrap();
    assert_eq!(same[0], o[0]);

    // A campaign searching a gain and a model value together.
    let text = TINY.replace(
        "k_er = [0.0, 10.0]",
        "k_er = [0.0, 10.0]\n\"model.hip_motor.damping\" = [0.2, 0.4]",
    );
    let c = Campaign::from_toml(&text).unwrap();
    let p = provenance(&c);
    let mut s = RunState::new(c, None, p).unwrap();
    let mut runner = Evaluator::new(&mut backend, &model);
    s.drive(&mut runner, |_, _| Ok(true)).unwrap();
    let tuned = &s.archive.candidates[s.archive.tuned.unwrap()];
    assert_eq!(tuned.model_values.len(), 1);
    let (id, v) = &tuned.model_values.0[0];
    assert_eq!(id.path(), "hip_motor.damping");
    assert!((0.2..=0.4).contains(v), "{v}");
    let m = s.best_model().unwrap();
    assert_eq!(m.hip_motor.damping, *v as f32);
    let toml = best_model_toml(&s).unwrap();
    let back = Model::from_toml_str(&toml).unwrap();
    assert_eq!(back.hip_motor.damping, m.hip_motor.damping);
    assert!(best_csv(&s).contains("model.hip_motor.damping,"));
    assert!(report_md(&s).contains("| model.hip_motor.damping |"));
}

/// Scenario `s`'s outcome run alone, on a one-thread backend, with its randomised variant of
/// `model` as the runner's own model (no randomisation left in the scenario).
fn alone_on_its_variant(
    s: &optimizer::scenario::Scenario,
    model: &Model,
    g: &engine::Gains,
    duration_s: f64,
) -> optimizer::objective::Outcome {
    let mut alone = s.clone();
    alone.model_scale.clear();
    let scaled = s.model_of(model);
    let mut b = CpuBackend::with_threads(1).unwrap();
    let mut r = Evaluator::new(&mut b, &scaled);
    let one = r
        .outcomes(&[*g], &[alone], duration_s, engine::controller::REFLEX_ALL)
        .unwrap();
    one[0][0]
}

#[test]
fn a_domain_randomised_scenario_runs_exactly_its_scaled_model() {
    use engine::Gains;
    use engine::controller::REFLEX_ALL;
    use optimizer::search::rng::Split;

    let c = Campaign::from_toml(
        "[scenarios]\nper_generation = 8\nmodel_variants = 3\n\
         [scenarios.randomize_model]\n\"hip_motor.damping\" = 0.5\n\"contact.friction\" = 0.2\n\
         [[scenarios.families]]\nkind = \"step\"\ndifficulty = [0.2, 0.4]\n",
    )
    .unwrap();
    let d = c.scenarios.distribution();
    let set = d.sample(7, Split::Search, 2, 8);
    // Scenario i runs variant i mod 3; each variant's factors lie in [1 - r, 1 + r].
    for (i, s) in set.iter().enumerate() {
        assert_eq!(
            s.model_scale,
            d.variant_scales(7, Split::Search, 2, (i % 3) as u32)
        );
        let k = &s.model_scale;
        assert_eq!(k[0].0.path(), "contact.friction");
        assert!(
            (0.8..=1.2).contains(&k[0].1) && (0.5..=1.5).contains(&k[1].1),
            "{k:?}"
        );
    }
    assert_ne!(set[0].model_scale, set[1].model_scale);
    assert_eq!(set[0].model_scale, set[3].model_scale);
    let model = Model::default();
    let mut backend = CpuBackend::with_threads(2).unwrap();
    let mut runner = Evaluator::new(&mut backend, &model);
    let g = [Gains::default()];
    let dr = runner
        .outcomes_with_models(&g, None, &set, 4.0, REFLEX_ALL)
        .unwrap();
    for (j, s) in set.iter().enumerate().take(3) {
        let scaled = s.model_of(&model);
        assert!(
            (scaled.hip_motor.damping / model.hip_motor.damping - s.model_scale[1].1 as f32).abs()
                < 1e-5
        );
        assert_eq!(
            alone_on_its_variant(s, &model, &g[0], 4.0),
            dr[0][j],
            "scenario {j} ran its own variant"
        );
    }
    // Bad randomisation names the field.
    let e = Campaign::from_toml("[scenarios.randomize_model]\n\"hip_motor.dampng\" = 0.2\n")
        .unwrap_err();
    assert_eq!(e.field, "scenarios.randomize_model.hip_motor.dampng");
    let e = Campaign::from_toml("[scenarios.randomize_model]\n\"contact.friction\" = 1.5\n")
        .unwrap_err();
    assert!(e.message.contains("half-range"), "{e}");
}

#[test]
fn a_randomised_variant_the_integrator_cannot_step_scores_as_failures_and_the_run_goes_on() {
    use engine::Gains;
    use engine::controller::REFLEX_ALL;
    use optimizer::objective::Outcome;
    use optimizer::search::rng::Split;

    // Each range alone is stable on the default model (the campaign is accepted), but a light
    // shank with a stiff contact damper is not: the contact is unstable at dt.
    let c = Campaign::from_toml(
        "[scenarios]\nper_generation = 16\nmodel_variants = 16\n\
         [scenarios.randomize_model]\n\"contact.damping\" = 0.4\n\"leg.shank_mass\" = 0.4\n\
         [[scenarios.families]]\nkind = \"step\"\ndifficulty = [0.2, 0.4]\n",
    )
    .unwrap();
    let set = c.scenarios.distribution().sample(3, Split::Search, 0, 16);
    let model = Model::default();
    let valid: Vec<bool> = set
        .iter()
        .map(|s| s.model_of(&model).validate().is_ok())
        .collect();
    let bad = valid.iter().position(|v| !v).expect("an unstable variant");
    let good = valid.iter().position(|v| *v).expect("a stable variant");
    let mut backend = CpuBackend::with_threads(2).unwrap();
    let mut runner = Evaluator::new(&mut backend, &model);
    let g = [Gains::default()];
    let all = runner
        .outcomes_with_models(&g, None, &set, 3.0, REFLEX_ALL)
        .unwrap();
    assert_eq!(all[0][bad], Outcome::infeasible());
    assert!(all[0][bad].infeasible && !all[0][good].infeasible);
    assert_eq!(
        runner.infeasible,
        valid.iter().filter(|v| !**v).count() as u64
    );
    // A stable variant beside it runs as it would alone.
    let one = alone_on_its_variant(&set[good], &model, &g[0], 3.0);
    assert_eq!(one, all[0][good]);
    assert!(one.progress > 0.0, "the stable variant walked");

    // A whole campaign on that distribution runs to the end, and says how many episodes could
    // not run.
    let text = format!(
        "{TINY}\n[scenarios.randomize_model]\n\"contact.damping\" = 0.1\n\"leg.shank_mass\" = 0.4\n"
    );
    let c =
        Campaign::from_toml(&text.replace("[scenarios]\n", "[scenarios]\nmodel_variants = 16\n"))
            .unwrap();
    let p = provenance(&c);
    // On a stiffer contact damper (200 N·s/m, stable alone) most light-shank variants are not.
    let toml = "[contact]\ndamping = 200.0\n";
    let damped = Model::from_toml_str(toml).unwrap();
    let mut state = RunState::new(c, Some(Model::from_toml_str(toml).unwrap()), p).unwrap();
    let mut b = CpuBackend::with_threads(2).unwrap();
    let mut runner = Evaluator::new(&mut b, &damped);
    state.drive(&mut runner, |_, _| Ok(true)).unwrap();
    assert!(state.best_gains().is_some());
    assert!(
        state
            .archive
            .events
            .iter()
            .any(|e| e.message.contains("do not validate")),
        "{:?}",
        state.archive.events
    );
}

#[test]
fn ask_and_tell_with_items_run_in_shuffled_pieces_on_other_backends_ends_as_advance() {
    use optimizer::objective::Outcome;

    let model = Model::default();
    let mut two = CpuBackend::with_threads(2).unwrap();
    let mut whole = fresh();
    let mut runner = Evaluator::new(&mut two, &model);
    whole.drive(&mut runner, |_, _| Ok(true)).unwrap();

    // The same campaign driven by ask/tell: each batch cut into pieces of 1, 2, 5 items, run
    // last piece first, on a one-thread backend and on the scalar path by turns; every batch
    // also goes through JSON (as it would to a worker) and is asked for twice.
    let mut one = CpuBackend::with_threads(1).unwrap();
    let mut scalar = CpuBackend::with_threads(2)
        .unwrap()
        .with_lanes(engine::LaneWidth::Scalar);
    let mut s = fresh();
    let mut batches = 0;
    while let Some(work) = s.ask().unwrap() {
        assert_eq!(s.ask().unwrap().as_ref(), Some(&work), "asking again");
        let shipped: optimizer::run::WorkBatch =
            serde_json::from_str(&serde_json::to_string(&work).unwrap()).unwrap();
        assert_eq!(shipped, work);
        let size = [1, 2, 5][batches % 3];
        let mut pieces: Vec<(usize, Vec<Outcome>)> = Vec::new();
        let starts: Vec<usize> = (0..work.len()).step_by(size).collect();
        for (i, &a) in starts.iter().enumerate().rev() {
            let b = (a + size).min(work.len());
            let backend: &mut dyn engine::Backend = if i % 2 == 0 { &mut one } else { &mut scalar };
            let o = shipped.run(backend, a..b).unwrap();
            let text = serde_json::to_string(&o).unwrap();
            pieces.push((a, serde_json::from_str(&text).unwrap()));
        }
        pieces.sort_by_key(|p| p.0);
        let outcomes: Vec<Outcome> = pieces.into_iter().flat_map(|p| p.1).collect();
        // A wrong count is refused and changes nothing.
        let before = s.clone();
        assert!(s.tell(outcomes[1..].to_vec()).is_err());
        assert_eq!(s, before);
        s.tell(outcomes).unwrap();
        batches += 1;
    }
    assert_eq!(batches, 8);
    assert!(s.tell(Vec::new()).is_err(), "tell without a batch");
    assert_eq!(s, whole);
    assert_eq!(history_csv(&s), history_csv(&whole));
}

#[test]
fn each_outcome_measures_progress_against_its_own_scenario() {
    use engine::Gains;
    use engine::controller::REFLEX_ALL;

    // Scenarios of different lengths, and a table that falls: every failed episode's progress
    // must be its own distance over its own goal, whatever runs beside it.
    let c = Campaign::from_toml(
        "[[scenarios.families]]\nkind = \"slope_up\"\ndifficulty = [0.9, 1.0]\n\
         [[scenarios.families]]\nkind = \"bumps\"\ndifficulty = [0.0, 0.3]\n",
    )
    .unwrap();
    let set = c
        .scenarios
        .distribution()
        .sample(5, optimizer::search::rng::Split::Search, 0, 6);
    let model = Model::default();
    let mut backend = CpuBackend::with_threads(2).unwrap();
    let mut runner = Evaluator::new(&mut backend, &model);
    let mut weak = Gains::default();
    weak.k_tsr *= 0.2;
    let g = [Gains::default(), weak];
    let together = runner.outcomes(&g, &set, 3.0, REFLEX_ALL).unwrap();
    let mut progresses = Vec::new();
    for (c, row) in together.iter().enumerate() {
        for (j, o) in row.iter().enumerate() {
            let alone = runner
                .outcomes(&g[c..=c], &set[j..=j], 3.0, REFLEX_ALL)
                .unwrap();
            assert_eq!(alone[0][0], *o, "candidate {c}, scenario {j}");
            progresses.push(o.progress);
        }
    }
    // The check has teeth: the episodes are 3 s (none crosses), and their progress differs.
    assert!(together.iter().flatten().all(|o| !o.success));
    progresses.sort_by(f64::total_cmp);
    progresses.dedup();
    assert!(progresses.len() >= 6, "{progresses:?}");
}

#[test]
fn a_checkpoint_whose_candidate_names_an_unknown_gain_is_refused() {
    let model = Model::default();
    let mut backend = CpuBackend::with_threads(2).unwrap();
    let mut s = fresh();
    let mut runner = Evaluator::new(&mut backend, &model);
    s.drive(&mut runner, |_, _| Ok(true)).unwrap();
    let text = to_text(&s);
    // Candidates keep their gains as `[[name, value], ...]` tables, typed in memory.
    assert!(text.contains("[\"k_tsr\","), "the table form");
    assert_eq!(from_text(&text).unwrap(), s);
    // The base gain table comes first (state.base_gains), then the candidates'.
    let bad = text.replacen("[\"k_tsr\",", "[\"k_tsrr\",", 1);
    let e = from_text(&bad).unwrap_err();
    assert!(
        e.contains("state.base_gains[8][0]") && e.contains("no gain is named \"k_tsrr\""),
        "{e}"
    );
    let at = text
        .rfind("\"candidates\"")
        .expect("the archive's candidates");
    let bad = format!(
        "{}{}",
        &text[..at],
        text[at..].replacen("[\"k_tsr\",", "[\"k_tsrr\",", 1)
    );
    let e = from_text(&bad).unwrap_err();
    assert!(
        e.contains("state.candidates[0].gains[8][0]")
            && e.contains("no gain is named \"k_tsrr\"; expected one of u0,"),
        "{e}"
    );
}

/// Checkpoints written by the build before candidates, work batches and scenarios carried typed
/// ids (`fixtures/codesign_*.json`, from f9c5805 running `fixtures/codesign.toml`: a gain and
/// two model values searched, two model values randomised), before the gain table had
/// `stumble_literal`, and in checkpoint version 2 (the solvers' fields flat beside the rest):
/// they load (the new gain at its default, each solver's fields in its own object), write back
/// as version 3 with the same content, and the one stopped with a batch pending resumes to
/// exactly the state the old build finished with.
#[test]
fn checkpoints_written_before_the_typed_ids_load_write_back_and_resume_the_same() {
    let fixture = |name: &str| {
        let path = format!("{}/tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
    };
    let (pending, done) = (
        fixture("codesign_pending.json"),
        fixture("codesign_done.json"),
    );
    let mid = from_text(&pending).unwrap();
    let end = from_text(&done).unwrap();
    // Version 2 wrote the solvers' fields flat; version 3 writes each solver's under its stage:
    // the same values, every field accounted for.
    let state_of = |text: &str| -> serde_json::Value {
        serde_json::from_str::<serde_json::Value>(text).unwrap()["state"].clone()
    };
    for (old, new) in [(&pending, &mid), (&done, &end)] {
        let (old, new) = (state_of(old), state_of(&to_text(new)));
        let solvers = new["solvers"].as_object().unwrap();
        let names: Vec<&str> = solvers.keys().map(String::as_str).collect();
        // The fixture's campaign runs no refinement: its state, all defaults, is dropped.
        assert_eq!(names, ["cma", "random"]);
        for field in [
            "trust",
            "refine_batches",
            "refine_evaluations",
            "refine_episodes",
        ] {
            assert!(
                old[field].is_null() || old[field] == 0,
                "{field}: {}",
                old[field]
            );
            assert!(new.get(field).is_none(), "{field}");
        }
        for (stage, fields) in solvers {
            for (field, value) in fields.as_object().unwrap() {
                assert_eq!(&old[field], value, "{stage}.{field}");
            }
        }
        for (field, value) in old.as_object().unwrap() {
            let moved = solvers.values().any(|f| f.get(field).is_some());
            if !moved && !field.starts_with("refine_") && field != "trust" {
                let value = value.to_string().replace(",[\"stumble_literal\",0.0]", "");
                let now = new[field]
                    .to_string()
                    .replace(",[\"stumble_literal\",0.0]", "");
                let now = now.replace(",\"stumble_literal\":0.0", "");
                let now = now.replace(",\"knee_is_fall\":false", "");
                assert_eq!(now, value, "{field}");
            }
        }
    }
    // What this build writes reads back to the same state.
    assert_eq!(from_text(&to_text(&mid)).unwrap(), mid);
    assert_eq!(from_text(&to_text(&end)).unwrap(), end);
    assert!(to_text(&end).contains("[\"stumble_literal\",0.0]"));
    // Written before a knee on the ground was a fall by default, the campaign resumes under the
    // rule it started with.
    assert!(!mid.config.campaign.scenarios.knee_is_fall);
    // A checkpoint edited after it was written is still refused.
    let edited = done
        .replacen("\"k_tsr\",", "\"k_tsr\", ", 1)
        .replacen("0.3", "0.4", 1);
    assert!(from_text(&edited).unwrap_err().contains("checksum"));
    // What the ids are, in memory.
    let work = mid.pending.as_ref().expect("a batch was pending");
    let values = work.model_values.as_ref().unwrap();
    assert_eq!(values.len(), work.gains.len());
    let ids: Vec<&str> = values[0].iter().map(|(id, _)| id.path()).collect();
    assert_eq!(ids, ["hip_motor.damping", "leg.thigh_mass"]);
    let scaled: Vec<&str> = work.scenarios[0]
        .model_scale
        .iter()
        .map(|(id, _)| id.path())
        .collect();
    assert_eq!(scaled, ["contact.friction", "leg.shank_mass"]);
    let tuned = &end.archive.candidates[end.archive.tuned.unwrap()];
    assert_eq!(tuned.model_values.len(), 2);
    // The pending batch, run and told by this build, and the rest of the campaign.
    let model = Model::default();
    let mut backend = CpuBackend::with_threads(2).unwrap();
    let mut runner = Evaluator::new(&mut backend, &model);
    let mut resumed = mid;
    resumed.drive(&mut runner, |_, _| Ok(true)).unwrap();
    assert_eq!(resumed, end);
    assert_eq!(to_text(&resumed), to_text(&end));
}

#[test]
fn a_campaign_on_the_built_in_model_stores_it_so_a_later_default_cannot_change_its_robot() {
    // A fresh campaign given no model writes the built-in one into its checkpoint; a checkpoint
    // that names none (a build before the passive ankle) resumes on that build's built-in
    // model, the round foot (`Model::before_ankle`), not on today's default.
    let mut s = fresh();
    assert_eq!(
        s.config.model.toml(),
        Some(Model::default().to_toml_string().as_str())
    );
    assert_eq!(*s.base_model(), Model::default());
    let back = from_text(&to_text(&s)).unwrap();
    assert_eq!(*back.base_model(), Model::default());
    s.config.model = StoredModel::unstated();
    let back = from_text(&to_text(&s)).unwrap();
    assert_eq!(
        back.config.model.toml(),
        None,
        "written back as it was read"
    );
    assert_eq!(*back.base_model(), Model::before_ankle());
    assert_ne!(Model::before_ankle(), Model::default());
    let batch = s.ask().unwrap().expect("a batch to run");
    assert_eq!(*batch.base_model(), Model::before_ankle());
}

#[test]
fn a_checkpoint_whose_stored_model_does_not_load_is_refused_naming_the_field() {
    // The stored model is parsed as a checkpoint is read, so a state's base model is always the
    // one it stored (no silent fallback to the default).
    let bad = |toml: &str| {
        let mut v: serde_json::Value = serde_json::from_str(&to_text(&fresh())).unwrap();
        v["state"]["model_toml"] = toml.into();
        from_text(&v.to_string()).unwrap_err()
    };
    let e = bad("[trunk]\nmass = -1.0\n");
    assert!(
        e.starts_with("field state.model_toml: ") && e.contains("trunk.mass"),
        "{e}"
    );
    let e = bad("not = [toml");
    assert!(e.starts_with("field state.model_toml: "), "{e}");
}

#[test]
fn a_campaign_stores_the_gains_it_starts_from_and_its_candidates_keep_the_unsearched_ones() {
    // A fresh campaign writes its base gain table (Table 1 and the unstated gains) into the
    // checkpoint; every candidate keeps the gains it does not search at that table's values, so
    // a later build's different default gains cannot change a resumed campaign's controller.
    let mut s = fresh();
    assert_eq!(s.base_gains(), engine::Gains::default());
    assert!(s.config.base_gains.is_some());
    let back = from_text(&to_text(&s)).unwrap();
    assert_eq!(back.config.base_gains, s.config.base_gains);
    // As if a build with another knee PD had started it: the candidates carry that PD.
    let mut table = s.config.base_gains.clone().unwrap();
    for (id, v) in table.iter_mut() {
        if *id == engine::param::ParamId::Gain(engine::GainId::knee_kp) {
            *v = 2.5;
        }
    }
    s.config.base_gains = Some(table);
    assert_eq!(s.base_gains().knee_kp, 2.5);
    let batch = s.ask().unwrap().expect("a batch to run");
    assert!(
        batch.gains.iter().all(|g| g.knee_kp == 2.5),
        "{:?}",
        batch.gains
    );
    // A checkpoint written before base gains were stored starts from the defaults.
    s.config.base_gains = None;
    assert_eq!(s.base_gains(), engine::Gains::default());
}

#[test]
fn a_campaign_over_the_new_disturbances_resumes_from_its_checkpoint_to_the_same_end() {
    // Drops, rough ground and pushes, friction and payload drawn per scenario: stopped after
    // each batch in turn, resumed from the checkpoint text alone, it ends as the whole run.
    let text = TINY
        .replace(
            "kind = \"step\"\ndifficulty = [0.1, 0.3]",
            "kind = \"push\"\n\n[[scenarios.families]]\nkind = \"rough\"",
        )
        .replace("kind = \"slope_up\"", "kind = \"drop\"")
        .replace(
            "duration_s = 1.0",
            "duration_s = 3.2\nfriction = [0.4, 0.9]\npayload = [0.0, 0.3]",
        );
    let c = Campaign::from_toml(&text).unwrap();
    let state = || RunState::new(c.clone(), None, provenance(&c)).unwrap();
    let model = Model::default();
    let mut backend = CpuBackend::with_threads(2).unwrap();
    let whole = run_to_done(state(), &mut backend, &model);
    assert_eq!(whole.solver.stage, Stage::DONE);
    assert_resumes_to(&whole, state, &[1, 4], &mut backend, &model);
}

#[test]
fn a_candidate_whose_cpg_does_not_oscillate_fails_every_episode_without_being_simulated() {
    use engine::Gains;
    use engine::controller::{REFLEX_ALL, cpg_oscillates, free_oscillator};
    use optimizer::objective::Outcome;
    use optimizer::search::rng::Split;

    // Without self-inhibition (β = 0) a Matsuoka pair settles on a fixed point: `quadcpg cpg`
    // says it does not oscillate.
    let silent = Gains {
        beta: 0.0,
        ..Gains::default()
    };
    assert!(!free_oscillator(&silent, 20.0, 1e-4).oscillates);
    assert!(!cpg_oscillates(&silent) && cpg_oscillates(&Gains::default()));
    let c =
        Campaign::from_toml("[[scenarios.families]]\nkind = \"step\"\ndifficulty = [0.2, 0.4]\n")
            .unwrap();
    let set = c.scenarios.distribution().sample(3, Split::Search, 0, 3);
    let model = Model::default();
    let mut backend = CpuBackend::with_threads(2).unwrap();
    let mut runner = Evaluator::new(&mut backend, &model);
    let all = runner
        .outcomes(&[Gains::default(), silent], &set, 3.0, REFLEX_ALL)
        .unwrap();
    assert!(all[1].iter().all(|o| *o == Outcome::silent()));
    assert_eq!((runner.episodes, runner.silent), (3, 3), "only Table 1 ran");
    for (s, o) in set.iter().zip(&all[0]) {
        assert_eq!(*o, alone_on_its_variant(s, &model, &Gains::default(), 3.0));
    }
    assert!(all[0].iter().any(|o| o.progress > 0.0));

    // A campaign whose CMA-ES draws silent CPGs says so and goes on.
    let text = TINY.replace(
        "k_er = [0.0, 10.0]",
        "k_er = [0.0, 10.0]\nbeta = [0.0, 0.2]",
    );
    let c = Campaign::from_toml(&text).unwrap();
    let p = provenance(&c);
    let mut state = RunState::new(c, None, p).unwrap();
    let mut b = CpuBackend::with_threads(2).unwrap();
    let mut runner = Evaluator::new(&mut b, &model);
    state.drive(&mut runner, |_, _| Ok(true)).unwrap();
    assert!(
        state
            .archive
            .events
            .iter()
            .any(|e| e.message.contains("does not oscillate")),
        "{:?}",
        state.archive.events
    );
}

#[test]
fn a_curriculum_moves_its_levels_draws_the_search_from_them_and_resumes_exactly() {
    // Easy steps and impossible ones in one family: the curriculum promotes the step family while
    // the population crosses its band, and demotes it when the band is too high.
    let text = TINY
        .replace("[budget]\nevaluations = 11", "[budget]\nevaluations = 20")
        .replace("difficulty = [0.1, 0.3]", "difficulty = [0.0, 2.0]")
        .replace("duration_s = 1.0", "duration_s = 8.0")
        .replace("per_generation = 3", "per_generation = 4")
        + "\n[curriculum]\nenabled = true\nlevels = 4\npromote = 0.5\ndemote = 0.25\n";
    let c = Campaign::from_toml(&text).unwrap();
    assert!(c.to_toml().contains("[curriculum]"));
    assert_ne!(
        c.scenario_hash(),
        Campaign::from_toml(&text.replace("enabled = true", "enabled = false"))
            .unwrap()
            .scenario_hash()
    );
    let state = || RunState::new(c.clone(), None, provenance(&c)).unwrap();
    let model = Model::default();
    let mut backend = CpuBackend::with_threads(2).unwrap();
    let mut whole = state();
    // Each CMA-ES generation's step scenarios lie in the band of the family's current level
    // (0.5 wide); the held-out test's span the whole range.
    let mut test_span = (f64::INFINITY, 0.0f64);
    while let Some(work) = whole.ask().unwrap() {
        let steps = work.scenarios.iter().filter(|s| s.family == 0);
        if work.stage == Stage::CMA {
            let level = whole
                .solver
                .solvers
                .get::<CmaSearch>()
                .unwrap()
                .curriculum
                .as_ref()
                .unwrap()
                .levels[0];
            let [lo, hi] = [f64::from(level) * 0.5, f64::from(level + 1) * 0.5];
            for s in steps {
                assert!(
                    (lo..=hi).contains(&s.difficulty),
                    "{} at level {level}",
                    s.difficulty
                );
            }
        } else if work.stage == Stage::TEST {
            for s in steps {
                test_span = (test_span.0.min(s.difficulty), test_span.1.max(s.difficulty));
            }
        }
        let outcomes = work.run(&mut backend, 0..work.len()).unwrap();
        whole.tell(outcomes).unwrap();
    }
    assert!(
        test_span.1 - test_span.0 > 0.5,
        "wider than a band: {test_span:?}"
    );
    let notes = &whole.solver.solvers.get::<CmaSearch>().unwrap().generations;
    assert_eq!(
        notes[0].levels,
        vec![0, 0],
        "both families start at level 0"
    );
    let moved = whole
        .archive
        .events
        .iter()
        .filter(|e| e.message.starts_with("curriculum: step level"))
        .count();
    assert!(moved > 0, "{:?}", whole.archive.events);
    assert!(notes.iter().any(|n| n.levels[0] > 0));
    assert_resumes_to(&whole, state, &[1, 3], &mut backend, &model);
}

#[test]
fn a_campaign_with_learning_rate_adaptation_keeps_its_rates_in_the_checkpoint_and_resumes_exactly()
{
    // The tiny campaign with `[noise] learning_rate_adaptation`: CMA-ES's learning rates move
    // (they start at 1), they are part of the state, and a run stopped after any batch and
    // resumed from its checkpoint text ends as the whole run; without the switch the state has
    // no rates at all (the checkpoint of a campaign that does not use it is as before).
    let text = TINY.replace(
        "[scenarios]\n",
        "[noise]\nlearning_rate_adaptation = true\n\n[scenarios]\n",
    );
    let c = Campaign::from_toml(&text).unwrap();
    assert!(c.noise.learning_rate_adaptation);
    let state = || RunState::new(c.clone(), None, provenance(&c)).unwrap();
    let model = Model::default();
    let mut backend = CpuBackend::with_threads(2).unwrap();
    let whole = run_to_done(state(), &mut backend, &model);
    let lra = whole
        .solver
        .solvers
        .get::<CmaSearch>()
        .unwrap()
        .ipop
        .cma
        .lra
        .as_ref()
        .expect("the rates are in the state");
    assert!(lra.eta_mean < 1.0 && lra.eta_sigma < 1.0, "{lra:?}");
    assert!(to_text(&whole).contains("\"eta_mean\":"));
    assert_resumes_to(&whole, state, &[1, 2], &mut backend, &model);
    assert!(
        fresh()
            .solver
            .solvers
            .get::<CmaSearch>()
            .unwrap()
            .ipop
            .cma
            .lra
            .is_none()
    );
    assert!(!to_text(&fresh()).contains("eta_mean"));
    assert!(!to_text(&fresh()).contains("lr_adapt"));
}

#[test]
fn history_csv_appended_batch_by_batch_is_the_whole_file_after_every_batch() {
    let model = Model::default();
    let mut backend = CpuBackend::with_threads(2).unwrap();
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("history-append");
    let _ = std::fs::remove_dir_all(&dir);
    let mut run_dir = optimizer::rundir::RunDir::new(&dir, None);
    let mut state = fresh();
    run_dir.create(&state).unwrap();
    let mut runner = Evaluator::new(&mut backend, &model);
    let mut checked = 0;
    state
        .drive(&mut runner, |s, _| {
            run_dir.after_batch(s)?;
            let file = std::fs::read_to_string(dir.join("history.csv")).unwrap();
            assert_eq!(file, history_csv(s), "after batch {checked}");
            checked += 1;
            Ok(true)
        })
        .unwrap();
    assert!(checked > 3, "{checked} batches");
    // A file a killed run left short is mended by the next process's first write.
    let text = std::fs::read_to_string(dir.join("history.csv")).unwrap();
    std::fs::write(dir.join("history.csv"), &text[..text.len() / 2]).unwrap();
    let again = optimizer::rundir::RunDir::new(&dir, None);
    again.after_batch(&state).unwrap();
    assert_eq!(
        std::fs::read_to_string(dir.join("history.csv")).unwrap(),
        text
    );
}
