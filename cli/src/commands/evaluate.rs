//! `quadcpg evaluate --gains FILE`: a gain table's success rate on held-out scenarios (a split
//! whose random streams no search uses), with its Wilson 95% interval, beside Table 1's on the
//! same scenarios. `--min-success RATE` exits 3 when the rate is below RATE.

use optimizer::OptimizerError;
use optimizer::heldout::{HeldoutRequest, Side, heldout};

use crate::args::EvaluateArgs;
use crate::commands::optimize::{default_campaign, load_campaign};
use crate::error::{CliError, CliResult, bad};
use crate::inputs::{check_backend, load_gains, load_model, start_backend};
use crate::output::{print_json, print_stdout};

/// Runs `evaluate`.
pub fn run(a: &EvaluateArgs) -> CliResult<()> {
    let gains = load_gains(Some(&a.gains))?;
    let campaign = match &a.campaign {
        Some(p) => load_campaign(p)?,
        None => default_campaign(),
    };
    let model = load_model(a.model.as_deref(), None)?;
    check_backend(a.device.backend)?;
    let (mut backend, _) = start_backend(a.device.backend, a.device.threads)?;
    let out = heldout(
        backend.as_mut(),
        &HeldoutRequest {
            gains,
            label: a.gains.display().to_string(),
            model: &model,
            campaign: &campaign,
            episodes: a.episodes as usize,
            seed: a.seed,
            table1: !a.no_table1,
            min_success: a.min_success,
        },
    )
    .map_err(|e| match e {
        OptimizerError::Input(m) => bad(m),
        other => CliError::Internal(anyhow::Error::new(other)),
    })?;
    let (name, passed) = (out.backend, out.passed);
    let tuned_rate = out.tuned.success_rate;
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
            tuned_rate
        )));
    }
    Ok(())
}
