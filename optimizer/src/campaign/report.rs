//! A finished campaign's outputs, each rendered from its [`RunState`] alone (so `export` and the
//! run directory always agree): the tuned table as TOML (loadable with `--gains`, provenance in
//! comments), JSON (the bare table, loadable with `--gains`), its provenance as JSON, CSV, the
//! Markdown report, and the search history as CSV.

use std::fmt::Write as _;

use engine::senses::SignalId;
use engine::{GAIN_BOUNDS, GainId, Gains};

use crate::campaign::objective::Score;
use crate::campaign::run::{CmaSearch, Progress, Record, Refinement, RunState, Stage, kind};
use crate::plot::Csv;
use crate::search::space::{BlendWord, ModelValues, ParamId};

/// An export format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// best.toml.
    Toml,
    /// best.json.
    Json,
    /// best.csv.
    Csv,
    /// report.md.
    Md,
}

/// An f32 for TOML/CSV: shortest round-trip text, always with a decimal point.
pub fn fmt_f32(v: f64) -> String {
    let s = format!("{}", v as f32);
    if s.contains(['.', 'e', 'E']) || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}

fn pct(v: f64) -> String {
    format!("{:.1}%", 100.0 * v)
}

/// `(key, value)` provenance lines; timestamp keys end in `_at`.
pub fn provenance_lines(s: &RunState) -> Vec<(String, String)> {
    let p = &s.config.provenance;
    let mut v = vec![
        ("tool".to_string(), "quadcpg optimize".to_string()),
        ("version".into(), p.version.clone()),
        ("git_revision".into(), p.git_revision.clone()),
        (
            "git_dirty".into(),
            p.git_dirty.map_or("unknown".into(), |d| d.to_string()),
        ),
        ("backend".into(), p.backend.clone()),
        ("adapter".into(), p.adapter.clone()),
        ("campaign".into(), s.config.campaign.name.clone()),
        ("master_seed".into(), p.master_seed.to_string()),
        ("scenario_hash".into(), p.scenario_hash.clone()),
        ("test_set_hash".into(), s.test_set_hash()),
        ("budget".into(), budget_line(s)),
        ("objective".into(), p.objective.clone()),
        ("started_at".into(), p.started_at.clone()),
    ];
    for r in &p.resumes {
        v.push((
            "resumed_at".into(),
            format!(
                "{} (at stage {}, backend {}, git {})",
                r.at, r.stage, r.backend, r.git_revision
            ),
        ));
    }
    v.push((
        "finished_at".into(),
        p.finished_at.clone().unwrap_or_else(|| "unfinished".into()),
    ));
    v
}

/// One line of progress after batch `p`: the search's episodes and best so far (with what its
/// solver adds, [`crate::campaign::run::Solver::progress`]), random search's against it, or the final
/// stages'.
pub fn progress_line(s: &RunState, p: &Progress) -> String {
    let (tuned, random) = s.best_scores();
    let best = |r: Option<&Record>| {
        r.map_or("-".to_string(), |r| {
            format!(
                "{:.1}% success (CVaR time {:.1} s)",
                100.0 * r.score.success_rate,
                r.score.cvar_time_s
            )
        })
    };
    let budget = s.config.campaign.search_episodes();
    let solver = s.solver.solvers.by_stage(p.stage);
    match (p.stage, solver.and_then(|v| kind(v.name()))) {
        (stage, Some(k)) if k.tuned() => format!(
            "{} batch {}: episodes {}/{budget}{}, best {}",
            stage.name(),
            p.batch,
            s.tuned_episodes(),
            solver.map_or(String::new(), |v| v.progress()),
            best(tuned)
        ),
        (stage, Some(_)) => format!(
            "{} batch {}: episodes {}/{}, best {}",
            if stage == Stage::RANDOM {
                "random search"
            } else {
                stage.name()
            },
            p.batch,
            s.solver.spent(stage).episodes,
            s.tuned_episodes(),
            best(random)
        ),
        (Stage::SELECT, None) => format!(
            "selection: {} candidates and {} on {} validation scenarios",
            s.archive.candidates.len(),
            s.base_label(),
            s.config.campaign.selection.scenarios
        ),
        _ => format!(
            "held-out test: {} episodes per gain table",
            s.config.campaign.report.test_episodes
        ),
    }
}

/// The budget actually used, in words.
pub fn budget_line(s: &RunState) -> String {
    let c = &s.config.campaign;
    // The search (CMA-ES, or the solver `search.method` names), then refinement.
    let search = crate::campaign::run::search_stage(c);
    let title = kind(search.name()).map_or("the search", |k| k.title);
    let mut line = format!(
        "{} of {} search episodes of {} s ({title} {} episodes in {} candidate evaluations, \
         refinement {} in {})",
        s.tuned_episodes(),
        c.search_episodes(),
        c.scenarios.duration_s,
        s.solver.spent(search).episodes,
        s.solver.spent(search).evaluations,
        s.solver.spent(Stage::REFINE).episodes,
        s.solver.spent(Stage::REFINE).evaluations,
    );
    if c.report.random_search {
        let _ = write!(
            line,
            "; random search {} episodes in {} evaluations",
            s.solver.spent(Stage::RANDOM).episodes,
            s.solver.spent(Stage::RANDOM).evaluations
        );
    }
    let _ = write!(line, "; {} episodes in all", s.archive.episodes);
    line
}

fn searched(s: &RunState) -> Vec<String> {
    s.space().names()
}

/// `s` with its first letter upper case ("the base table" as a table's cell).
fn upper_first(s: &str) -> String {
    let mut c = s.chars();
    c.next()
        .map_or_else(String::new, |f| f.to_uppercase().chain(c).collect())
}

fn best_or_table1(s: &RunState) -> Gains {
    s.best_gains().unwrap_or_else(|| s.base_gains())
}

/// best.toml: every gain, loadable with `--gains`; provenance and the searched ranges in
/// comments.
pub fn best_toml(s: &RunState) -> String {
    let base_label = s.base_label();
    let mut t = String::new();
    let _ = writeln!(
        t,
        "# quadcpg tuned gain table (load with --gains FILE; missing gains keep Table 1 values)"
    );
    for (k, v) in provenance_lines(s) {
        let _ = writeln!(t, "# {k} = {v}");
    }
    if let Some(r) = s.archive.tested.first() {
        let _ = writeln!(
            t,
            "# held_out = {} of {} crossed ({}), Wilson 95% [{:.3}, {:.3}]",
            r.score.successes,
            r.score.episodes,
            pct(r.score.success_rate),
            r.ci95[0],
            r.ci95[1]
        );
    }
    for &(id, v) in tuned_model_values(s).iter() {
        let _ = writeln!(
            t,
            "# co-designed {} = {} (the whole model: best.model.toml, load it with --model)",
            ParamId::Model(id),
            fmt_f32(v)
        );
    }
    let _ = writeln!(t);
    let g = best_or_table1(s);
    let table1 = s.base_gains();
    let space = s.space();
    for (id, v) in g.values() {
        let v = f64::from(v);
        let t1 = f64::from(table1.get(id));
        let note = match space.bounds(ParamId::Gain(id)) {
            Some((lo, hi)) => format!(
                "  # searched in [{}, {}]; {}: {}",
                fmt_f32(lo),
                fmt_f32(hi),
                base_label,
                fmt_f32(t1)
            ),
            None => String::new(),
        };
        let _ = writeln!(t, "{id} = {}{note}", fmt_f32(v));
    }
    // The schedule's Δ, a table per scheduled gain (engine::schedule).
    for &id in engine::GainId::ALL {
        let row: Vec<_> = engine::senses::SignalId::ALL
            .iter()
            .map(|&sig| (sig, g.schedule.get(id, sig)))
            .filter(|(sig, d)| *d != 0.0 || space.bounds(ParamId::Schedule(id, *sig)).is_some())
            .collect();
        if row.is_empty() {
            continue;
        }
        let _ = writeln!(t, "\n[schedule.{id}]");
        for (sig, d) in row {
            let note = match space.bounds(ParamId::Schedule(id, sig)) {
                Some((lo, hi)) => format!(
                    "  # per {}; searched in [{}, {}]",
                    sig.signal().unit,
                    fmt_f32(lo),
                    fmt_f32(hi)
                ),
                None => String::new(),
            };
            let _ = writeln!(t, "{sig} = {}{note}", fmt_f32(f64::from(d)));
        }
    }
    // The blend's gates and shifts, a table per gate (engine::gains::Blend).
    for k in 0..engine::schedule::NGATES {
        let searched = |w: BlendWord| space.bounds(ParamId::Blend(w));
        let gate: Vec<_> = engine::schedule::GateInput::all()
            .map(|i| (i, g.blend.gate(k, i)))
            .filter(|&(i, v)| v != 0.0 || searched(BlendWord::Gate(k, i)).is_some())
            .collect();
        let shift: Vec<_> = engine::GainId::ALL
            .iter()
            .map(|&id| (id, g.blend.shift(k, id)))
            .filter(|&(id, v)| v != 0.0 || searched(BlendWord::Shift(k, id)).is_some())
            .collect();
        let note = |w: BlendWord| match searched(w) {
            Some((lo, hi)) => format!("  # searched in [{}, {}]", fmt_f32(lo), fmt_f32(hi)),
            None => String::new(),
        };
        if !gate.is_empty() {
            let _ = writeln!(t, "\n[blend.{k}.gate]");
            for (i, v) in gate {
                let n = note(BlendWord::Gate(k, i));
                let _ = writeln!(t, "{i} = {}{n}", fmt_f32(f64::from(v)));
            }
        }
        if !shift.is_empty() {
            let _ = writeln!(t, "\n[blend.{k}.shift]");
            for (id, v) in shift {
                let n = note(BlendWord::Shift(k, id));
                let _ = writeln!(t, "{id} = {}{n}", fmt_f32(f64::from(v)));
            }
        }
    }
    t
}

/// The tuned candidate's searched model values (empty when only gains were searched).
pub fn tuned_model_values(s: &RunState) -> ModelValues {
    s.archive
        .tuned
        .map(|i| s.archive.candidates[i].model_values.clone())
        .unwrap_or_default()
}

/// best.model.toml: the whole model with the co-designed values (None when no model value was
/// searched).
pub fn best_model_toml(s: &RunState) -> Option<String> {
    let m = s.best_model()?;
    let mut t =
        String::from("# quadcpg model co-designed with best.toml (load with --model FILE)\n");
    for &(id, v) in tuned_model_values(s).iter() {
        let _ = writeln!(t, "# searched: {} = {}", ParamId::Model(id), fmt_f32(v));
    }
    t.push_str(&m.to_toml_string());
    Some(t)
}

/// best.json: the bare gain table (loadable with `--gains`), in table order.
pub fn best_json(s: &RunState) -> String {
    let g = best_or_table1(s);
    let mut body: Vec<String> = g
        .values()
        .iter()
        .map(|(n, v)| {
            format!(
                "  \"{n}\": {}",
                serde_json::to_string(v).expect("finite gains serialise")
            )
        })
        .collect();
    let table = serde_json::to_value(g).expect("a gain table serialises");
    for section in ["schedule", "blend"] {
        if let Some(v) = table.get(section) {
            body.push(format!("  \"{section}\": {v}"));
        }
    }
    format!("{{\n{}\n}}\n", body.join(",\n"))
}

/// best.provenance.json: provenance, held-out results and searched ranges of best.json.
pub fn provenance_json(s: &RunState) -> serde_json::Value {
    let prov: serde_json::Map<String, serde_json::Value> = {
        let mut m = serde_json::Map::new();
        for (k, v) in provenance_lines(s) {
            match m.get_mut(&k) {
                Some(serde_json::Value::Array(a)) => a.push(v.into()),
                Some(old) => {
                    let first = old.take();
                    *old = serde_json::Value::Array(vec![first, v.into()]);
                }
                None => {
                    m.insert(k, v.into());
                }
            }
        }
        m
    };
    let space = s.space();
    serde_json::json!({
        "gains_file": "best.json",
        "provenance": prov,
        "provenance_struct": s.config.provenance,
        "searched": space.params,
        "held_out": s.archive.tested,
        "gains": gains_json_value(&best_or_table1(s)),
    })
}

fn gains_json_value(g: &Gains) -> serde_json::Value {
    serde_json::to_value(g).expect("gains serialise")
}

/// best.csv: `gain,value,table1,searched,low,high`, provenance as `#` comment lines.
pub fn best_csv(s: &RunState) -> String {
    let mut t = String::new();
    for (k, v) in provenance_lines(s) {
        let _ = writeln!(t, "# {k}: {v}");
    }
    let mut csv = Csv::new(["gain", "value", "table1", "searched", "low", "high"]);
    let g = best_or_table1(s);
    let table1 = s.base_gains();
    let space = s.space();
    for (id, v) in g.values() {
        let t1 = table1.get(id);
        let (searched, lo, hi) = match space.bounds(ParamId::Gain(id)) {
            Some((lo, hi)) => ("true", fmt_f32(lo), fmt_f32(hi)),
            None => {
                let (lo, hi) = id.bounds();
                ("false", fmt_f32(f64::from(lo)), fmt_f32(f64::from(hi)))
            }
        };
        csv.row([
            id.to_string(),
            fmt_f32(f64::from(v)),
            fmt_f32(f64::from(t1)),
            searched.into(),
            lo,
            hi,
        ]);
    }
    // The schedule's Δ (engine::schedule): every searched one, then any other the table carries.
    let mut deltas: Vec<(GainId, SignalId)> = space
        .params
        .iter()
        .filter_map(|p| match p.id {
            ParamId::Schedule(gid, sig) => Some((gid, sig)),
            _ => None,
        })
        .collect();
    for (gid, sig, _) in g.schedule.deltas() {
        if !deltas.contains(&(gid, sig)) {
            deltas.push((gid, sig));
        }
    }
    for (gid, sig) in deltas {
        let name = ParamId::Schedule(gid, sig);
        let (searched, lo, hi) = match space.bounds(name) {
            Some((lo, hi)) => ("true", lo, hi),
            None => {
                let l = f64::from(engine::schedule::delta_limit(gid, sig));
                ("false", -l, l)
            }
        };
        csv.row([
            name.to_string(),
            fmt_f32(f64::from(g.schedule.get(gid, sig))),
            fmt_f32(f64::from(table1.schedule.get(gid, sig))),
            searched.into(),
            fmt_f32(lo),
            fmt_f32(hi),
        ]);
    }
    // Co-designed model values: `table1` holds the campaign's base model value.
    let base = s.base_model();
    for &(id, v) in tuned_model_values(s).iter() {
        let b = id.get(base);
        let name = ParamId::Model(id);
        let (lo, hi) = space.bounds(name).unwrap_or((f64::NAN, f64::NAN));
        csv.row([
            name.to_string(),
            fmt_f32(v),
            fmt_f32(f64::from(b)),
            "true".into(),
            fmt_f32(lo),
            fmt_f32(hi),
        ]);
    }
    t.push_str(&csv.text());
    t
}

/// history.csv: one row per search evaluation.
pub fn history_csv(s: &RunState) -> String {
    let names = searched(s);
    let header = [
        "method",
        "batch",
        "index",
        "evaluation",
        "role",
        "step",
        "episodes",
        "successes",
        "success_rate",
        "fell_rate",
        "mean_speed_mps",
        "cvar_time_s",
        "cvar_cot",
        "score",
    ];
    let mut t = Csv::new(header.iter().map(|h| h.to_string()).chain(names)).text();
    t.push_str(&history_rows(s, 0));
    t
}

/// The rows of `history.csv` from record `from` on: what a batch appends to the file.
pub fn history_rows(s: &RunState, from: usize) -> String {
    let mut t = Csv::rows_only();
    for r in s.archive.records.iter().skip(from) {
        let sc = &r.score;
        let row = [
            r.method.name().to_string(),
            r.batch.to_string(),
            r.index.to_string(),
            r.evaluation.to_string(),
            r.role.to_string(),
            format!("{:.6}", r.step),
            sc.episodes.to_string(),
            sc.successes.to_string(),
            format!("{:.6}", sc.success_rate),
            format!("{:.6}", sc.fell_rate),
            format!("{:.6}", sc.mean_speed_mps),
            format!("{:.6}", sc.cvar_time_s),
            format!("{:.6}", sc.cvar_cot),
            format!("{:.8}", sc.score),
        ];
        t.row(row.into_iter().chain(r.values.iter().map(|v| fmt_f32(*v))));
    }
    t.text()
}

fn score_cells(sc: &Score) -> String {
    format!(
        "{}/{} | {} | {} | {:.3} | {:.2} | {:.2}",
        sc.successes,
        sc.episodes,
        pct(sc.success_rate),
        pct(sc.fell_rate),
        sc.mean_speed_mps,
        sc.cvar_time_s,
        sc.cvar_cot
    )
}

/// report.md.
pub fn report_md(s: &RunState) -> String {
    let base_label = s.base_label();
    let c = &s.config.campaign;
    let mut t = String::new();
    let _ = writeln!(t, "# quadcpg campaign `{}`\n", c.name);
    if s.solver.stage != Stage::DONE {
        let _ = writeln!(
            t,
            "**Unfinished** (stage {}): resume with `quadcpg optimize --out DIR --resume`.\n",
            s.solver.stage.name()
        );
    }
    let _ = writeln!(t, "Objective: {}.\n", c.objective_line());
    let _ = writeln!(t, "Budget: {}.\n", budget_line(s));
    if let Some(e) = &s.archive.envelope {
        let _ = writeln!(
            t,
            "## Envelope: how far each table reaches\n\n`quadcpg experiment envelope` on the tuned \
             table and {} (each on its own model): {} starts per point, seed {}, {} s \
             episodes, {} episodes. An edge is the severity where the success rate falls below \
             90% (50%), interpolated between grid points, with the interval of the Wilson \
             bounds' curves; `>` means the most severe point still holds it. Every point is in \
             `envelope.csv`; the curves are `envelope.svg`.\n\n{}\n![envelope](envelope.svg)\n",
            base_label,
            e.starts,
            e.seed,
            e.duration_s,
            e.episodes,
            e.edges_table()
        );
    }
    if !s.archive.tested.is_empty() {
        let _ = writeln!(
            t,
            "## Held-out test\n\n{} fresh episodes per gain table (test split, seeds never used by the \
             search or the selection; set hash {}). Success = crossed the goal line and still \
             standing 2 s (sim.success_hold) later.\n",
            c.report.test_episodes,
            s.test_set_hash()
        );
        let _ = writeln!(
            t,
            "| gains | succeeded | rate | Wilson 95% | fell | mean speed m/s | CVaR time s | CVaR CoT |"
        );
        let _ = writeln!(t, "|---|---|---|---|---|---|---|---|");
        for r in &s.archive.tested {
            let sc = &r.score;
            let _ = writeln!(
                t,
                "| {} | {}/{} | {} | [{:.3}, {:.3}] | {} | {:.3} | {:.2} | {:.2} |",
                r.label,
                sc.successes,
                sc.episodes,
                pct(sc.success_rate),
                r.ci95[0],
                r.ci95[1],
                pct(sc.fell_rate),
                sc.mean_speed_mps,
                sc.cvar_time_s,
                sc.cvar_cot
            );
        }
        let tuned = s.archive.tested.iter().find(|r| r.label == "tuned");
        let t1 = s.archive.tested.iter().find(|r| r.label == "table1");
        if let (Some(a), Some(b)) = (tuned, t1) {
            let verdict = if a.ci95[0] > b.ci95[1] {
                "the tuned gains win with non-overlapping 95% intervals".to_string()
            } else if a.score.success_rate > b.score.success_rate {
                "the tuned gains cross more often, but the 95% intervals overlap".to_string()
            } else {
                format!("the tuned gains do not beat {base_label} here")
            };
            let _ = writeln!(t, "\nVerdict: {verdict}.");
        }
        if let Some(first) = s.archive.tested.first().filter(|r| !r.families.is_empty()) {
            let _ = writeln!(t, "\nPer terrain family (success rate):\n");
            let labels: Vec<&str> = s.archive.tested.iter().map(|r| r.label.as_str()).collect();
            let _ = writeln!(t, "| family | episodes | {} |", labels.join(" | "));
            let _ = writeln!(t, "|---|---|{}", "---|".repeat(labels.len()));
            for (k, (name, n, _)) in first.families.iter().enumerate() {
                let cells: Vec<String> = s
                    .archive
                    .tested
                    .iter()
                    .map(|r| r.families.get(k).map_or("-".into(), |f| pct(f.2)))
                    .collect();
                let _ = writeln!(t, "| {name} | {n} | {} |", cells.join(" | "));
            }
        }
        let _ = writeln!(t);
    }
    let _ = writeln!(t, "## Tuned gains\n");
    let _ = writeln!(
        t,
        "| gain | tuned | {} (model values: the base model) | searched range |",
        upper_first(base_label)
    );
    let _ = writeln!(t, "|---|---|---|---|");
    let g = best_or_table1(s);
    let table1 = s.base_gains();
    let base = s.base_model();
    let model_values = tuned_model_values(s);
    for p in &s.space().params {
        let (tuned, paper) = match p.id {
            ParamId::Model(id) => (
                model_values
                    .iter()
                    .find(|(m, _)| *m == id)
                    .map_or(f32::NAN, |(_, v)| *v as f32),
                id.get(base),
            ),
            ParamId::Gain(id) => (g.get(id), table1.get(id)),
            ParamId::Schedule(id, sig) => (g.schedule.get(id, sig), table1.schedule.get(id, sig)),
            ParamId::Blend(w) => (w.get(&g), w.get(&table1)),
        };
        let _ = writeln!(
            t,
            "| {} | {} | {} | [{}, {}] |",
            p.id,
            fmt_f32(f64::from(tuned)),
            fmt_f32(f64::from(paper)),
            fmt_f32(p.lo),
            fmt_f32(p.hi)
        );
    }
    let _ = writeln!(
        t,
        "\nEvery other gain keeps its value in {} ({} gains in the table).\n",
        base_label,
        GAIN_BOUNDS.len()
    );
    if !s.archive.candidates.is_empty() {
        let _ = writeln!(
            t,
            "## Selection\n\nThe final candidates on {} validation scenarios (a split of their own); \
             the best of each method goes to the test.\n",
            c.selection.scenarios
        );
        let _ = writeln!(
            t,
            "| candidate | chosen | succeeded | rate | fell | mean speed m/s | CVaR time s | CVaR CoT |"
        );
        let _ = writeln!(t, "|---|---|---|---|---|---|---|---|");
        for (i, cand) in s.archive.candidates.iter().enumerate() {
            let chosen = Some(i) == s.archive.tuned || Some(i) == s.archive.random_best;
            if let Some(v) = &cand.validation {
                let _ = writeln!(
                    t,
                    "| {} | {} | {} |",
                    cand.label,
                    if chosen { "yes" } else { "" },
                    score_cells(v)
                );
            }
        }
        if let Some(v) = &s.archive.table1_validation {
            let label = upper_first(base_label);
            let _ = writeln!(t, "| {label} | | {} |", score_cells(v));
        }
        let _ = writeln!(t);
    }
    let generations = s
        .solver
        .solvers
        .get::<CmaSearch>()
        .map_or(&[][..], |c| &c.generations[..]);
    if !generations.is_empty() {
        let g = generations;
        let per: Vec<usize> = g.iter().map(|n| n.per_candidate).collect();
        let rho: Vec<f64> = g.iter().map(|n| n.rank_correlation).collect();
        let _ = writeln!(
            t,
            "## Noise treatment\n\n{} CMA-ES generations; episodes per candidate {} to {} (mean {:.1}); \
             rank correlation between the two halves of each generation's set: mean {:.2}, {} of {} \
             below noise.low = {} (the ranking was mostly noise there, and the next generation got \
             more episodes).\n",
            g.len(),
            per.iter().min().unwrap_or(&0),
            per.iter().max().unwrap_or(&0),
            per.iter().sum::<usize>() as f64 / g.len() as f64,
            rho.iter().sum::<f64>() / g.len() as f64,
            rho.iter().filter(|&&r| r < c.noise.low).count(),
            g.len(),
            c.noise.low
        );
        let cells: Vec<String> = g
            .iter()
            .map(|n| format!("{}:{}/{:.2}", n.batch, n.per_candidate, n.rank_correlation))
            .collect();
        let _ = writeln!(
            t,
            "Per generation (batch:episodes per candidate/rank correlation): {}\n",
            cells.join(", ")
        );
    }
    let _ = writeln!(t, "## Search\n");
    let _ = writeln!(
        t,
        "Per batch: the best and mean success rate on that batch's scenario set (at least {} \
         scenarios per candidate, common to the batch; the noise treatment's episodes per candidate \
         are in the CMA-ES table below), and CMA-ES's σ or the trust radius.\n",
        c.scenarios.per_generation
    );
    let _ = writeln!(
        t,
        "| method | batch | points | best rate | mean rate | best score | step |"
    );
    let _ = writeln!(t, "|---|---|---|---|---|---|---|");
    let mut i = 0;
    while i < s.archive.records.len() {
        let (m, b) = (s.archive.records[i].method, s.archive.records[i].batch);
        let j = s.archive.records[i..]
            .iter()
            .position(|r| r.method != m || r.batch != b)
            .map_or(s.archive.records.len(), |k| i + k);
        let group = &s.archive.records[i..j];
        let best = group
            .iter()
            .map(|r| r.score.score)
            .fold(f64::INFINITY, f64::min);
        let best_rate = group
            .iter()
            .map(|r| r.score.success_rate)
            .fold(0.0, f64::max);
        let mean_rate =
            group.iter().map(|r| r.score.success_rate).sum::<f64>() / group.len() as f64;
        let _ = writeln!(
            t,
            "| {} | {b} | {} | {} | {} | {best:.4} | {:.4} |",
            m.name(),
            group.len(),
            pct(best_rate),
            pct(mean_rate),
            group[0].step
        );
        i = j;
    }
    let _ = writeln!(t);
    let refinement = s.solver.solvers.get::<Refinement>();
    if let Some((tr, r)) = refinement.and_then(|r| r.trust.as_ref().map(|t| (t, r))) {
        let _ = writeln!(
            t,
            "## Refinement\n\n{} trust-region iterations ({} evaluations): {} model steps accepted, {} \
             subproblems failed; final radius {:.4}.\n",
            tr.iterations, r.evaluations, tr.accepted, tr.failures, tr.radius
        );
    }
    if !s.archive.events.is_empty() {
        let _ = writeln!(t, "## Events\n");
        for e in &s.archive.events {
            let _ = writeln!(t, "- {} batch {}: {}", e.stage.name(), e.batch, e.message);
        }
        let _ = writeln!(t);
    }
    let _ = writeln!(t, "## Scenarios\n");
    let _ = writeln!(
        t,
        "{} s per episode; CPG phase in [{}, {}], start x in [{}, {}] m.\n",
        c.scenarios.duration_s,
        c.scenarios.phase[0],
        c.scenarios.phase[1],
        c.scenarios.start_x_m[0],
        c.scenarios.start_x_m[1]
    );
    let _ = writeln!(
        t,
        "| family | weight | difficulty | feature start after x = 1 m |"
    );
    let _ = writeln!(t, "|---|---|---|---|");
    for f in &c.scenarios.families {
        let _ = writeln!(
            t,
            "| {} | {} | [{}, {}] | [{}, {}] m |",
            f.kind.name(),
            f.weight,
            f.difficulty[0],
            f.difficulty[1],
            f.position_m[0],
            f.position_m[1]
        );
    }
    let _ = writeln!(t, "\n## Provenance\n");
    let _ = writeln!(t, "| key | value |");
    let _ = writeln!(t, "|---|---|");
    for (k, v) in provenance_lines(s) {
        let _ = writeln!(t, "| {k} | {v} |");
    }
    t
}

/// The tuned table in `format`.
pub fn export(s: &RunState, format: Format) -> String {
    match format {
        Format::Toml => best_toml(s),
        Format::Json => best_json(s),
        Format::Csv => best_csv(s),
        Format::Md => report_md(s),
    }
}
