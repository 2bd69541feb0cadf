//! `quadcpg evaluate --gains FILE`: a gain table's success rate on held-out scenarios (a split
//! whose random streams no search uses), with its Wilson 95% interval, beside Table 1's on the
//! same scenarios. `--min-success RATE` exits 3 when the rate is below RATE.

use engine::Gains;
use optimizer::objective::{Score, family_scores, wilson95};
use optimizer::rng::Split;
use optimizer::scenario::scenarios_hash;
use optimizer::{OptimizerError, Runner};
use serde::Serialize;

use crate::args::EvaluateArgs;
use crate::commands::optimize::{default_campaign, load_campaign};
use crate::error::{CliError, CliResult, bad};
use crate::inputs::{check_backend, load_gains, load_model, start_backend};
use crate::output::{print_json, print_stdout};

/// One gain table's held-out result.
#[derive(Serialize)]
struct Side {
    success_rate: f64,
    ci95: [f64; 2],
    successes: u64,
    mean_speed_mps: f64,
    fell_rate: f64,
    cvar_time_s: f64,
    cvar_cot: f64,
}

impl Side {
    fn of(s: &Score) -> Self {
        Self {
            success_rate: s.success_rate,
            ci95: wilson95(s.successes, s.episodes),
            successes: s.successes,
            mean_speed_mps: s.mean_speed_mps,
            fell_rate: s.fell_rate,
            cvar_time_s: s.cvar_time_s,
            cvar_cot: s.cvar_cot,
        }
    }
}

/// One terrain family's held-out result.
#[derive(Serialize)]
struct FamilyRow {
    family: &'static str,
    episodes: u64,
    success_rate: f64,
    table1_success_rate: Option<f64>,
}

#[derive(Serialize)]
struct EvaluateOut {
    gains: String,
    episodes: u64,
    /// The tuned table's result, at the top level (`success_rate`, `ci95`, ...).
    #[serde(flatten)]
    tuned: Side,
    seed: u64,
    table1: Option<Side>,
    /// The tuned table's interval lies entirely above Table 1's.
    beats_table1: bool,
    /// Per terrain family of the distribution, in its order.
    families: Vec<FamilyRow>,
    min_success: Option<f64>,
    passed: bool,
    campaign: String,
    duration_s: f64,
    scenario_hash: String,
    backend: &'static str,
    adapter: String,
}

/// Runs `evaluate`.
pub fn run(a: &EvaluateArgs) -> CliResult<()> {
    let gains = load_gains(Some(&a.gains))?;
    let campaign = match &a.campaign {
        Some(p) => load_campaign(p)?,
        None => default_campaign(),
    };
    let model = load_model(a.model.as_deref(), None)?;
    check_backend(a.backend)?;
    let scenarios =
        campaign
            .scenarios
            .distribution()
            .sample(a.seed, Split::Heldout, 0, a.episodes as usize);
    let (mut backend, _) = start_backend(a.backend, a.threads)?;
    let (name, adapter) = (backend.name(), backend.adapter());
    let mut runner = Runner::new(backend.as_mut(), &model);
    let tables: Vec<Gains> = if a.no_table1 {
        vec![gains]
    } else {
        vec![gains, Gains::default()]
    };
    let outcomes = runner
        .outcomes_with_models(
            &tables,
            None,
            &scenarios,
            campaign.scenarios.duration_s,
            campaign.reflex_bits(),
        )
        .map_err(|e| match e {
            OptimizerError::Input(m) => bad(m),
            other => CliError::Internal(anyhow::Error::new(other)),
        })?;
    let objective = campaign.objective();
    let tuned = objective.score(&outcomes[0]);
    let table1 = outcomes.get(1).map(|o| objective.score(o));
    let t = Side::of(&tuned);
    let b = table1.as_ref().map(Side::of);
    let passed = a.min_success.is_none_or(|m| tuned.success_rate >= m);
    let fam = &campaign.scenarios.families;
    let t1_families = outcomes
        .get(1)
        .map(|o| family_scores(&objective, fam, &scenarios, o));
    let families = family_scores(&objective, fam, &scenarios, &outcomes[0])
        .into_iter()
        .enumerate()
        .map(|(k, (family, s))| FamilyRow {
            family,
            episodes: s.episodes,
            success_rate: s.success_rate,
            table1_success_rate: t1_families.as_ref().map(|v| v[k].1.success_rate),
        })
        .collect();
    let out = EvaluateOut {
        gains: a.gains.display().to_string(),
        episodes: tuned.episodes,
        seed: a.seed,
        beats_table1: b.as_ref().is_some_and(|b| t.ci95[0] > b.ci95[1]),
        tuned: t,
        table1: b,
        families,
        min_success: a.min_success,
        passed,
        campaign: campaign.name.clone(),
        duration_s: campaign.scenarios.duration_s,
        scenario_hash: scenarios_hash(&scenarios),
        backend: name,
        adapter,
    };
    if a.json {
        print_json(&out)?;
    } else {
        let row = |label: &str, s: &Side| {
            format!(
                "{label:<24} {:>5}/{:<5} {:>6.1}%  [{:.3}, {:.3}]  {:>6.1}%  {:>8.3}\n",
                s.successes,
                out.episodes,
                100.0 * s.success_rate,
                s.ci95[0],
                s.ci95[1],
                100.0 * s.fell_rate,
                s.mean_speed_mps
            )
        };
        let mut text = format!(
            "held-out evaluation: {} episodes of {} s (campaign {:?} scenarios, seed {}, set {}) on {name}\n",
            out.episodes, out.duration_s, out.campaign, out.seed, out.scenario_hash
        );
        text.push_str(&format!(
            "{:<24} {:>11} {:>7}  {:<14}  {:>7}  {:>8}\n",
            "gains", "crossed", "rate", "Wilson 95%", "fell", "speed"
        ));
        let label = a
            .gains
            .file_name()
            .map_or("gains".into(), |n| n.to_string_lossy().into_owned());
        text.push_str(&row(&label, &out.tuned));
        if let Some(b) = &out.table1 {
            text.push_str(&row("Table 1", b));
            text.push_str(&format!(
                "intervals {}\n",
                if out.beats_table1 {
                    "do not overlap: the table beats Table 1"
                } else {
                    "overlap or the table does not beat Table 1"
                }
            ));
        }
        text.push_str("per family (success rate; Table 1 beside it):\n");
        for f in &out.families {
            text.push_str(&format!(
                "  {:<11} {:>5} episodes  {:>6.1}%{}\n",
                f.family,
                f.episodes,
                100.0 * f.success_rate,
                f.table1_success_rate
                    .map_or(String::new(), |r| format!("  ({:.1}%)", 100.0 * r))
            ));
        }
        print_stdout(&text)?;
    }
    if let (Some(m), false) = (a.min_success, passed) {
        // A check the user asked for did not hold: exit status 3 (INTERFACE.md).
        return Err(CliError::CheckFailed(format!(
            "evaluate: success rate {:.4} is below --min-success {m}",
            tuned.success_rate
        )));
    }
    Ok(())
}
