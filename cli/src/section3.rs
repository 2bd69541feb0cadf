//! The paper's Section 3 experiments (Figs. 4–6): `experiment entrainment | leg-length |
//! cpg-period`, each writing a CSV, an SVG and a short Markdown summary into `--out DIR`.

use std::fmt::Write as _;
use std::path::PathBuf;

use engine::controller::{REFLEX_TSR, reflex_list};
use engine::experiments::{
    ENTRAINMENT_K, EntrainmentRow, LEG_LENGTHS, WalkRow, cpg_half_periods, cpg_period_sweep,
    entrainment, leg_length_sweep,
};
use serde::Serialize;

use crate::args::{ExperimentArgs, ExperimentName};
use crate::error::{CliResult, bad};
use crate::inputs::{check_backend, load_gains, load_model, start_backend};
use crate::output::{print_json, print_stdout, write_output};
use optimizer::plot::line_chart;

/// The §3 experiments use the CPG with the tonic stretch reflex alone, as the paper's do.
pub const SECTION3_REFLEXES: u32 = REFLEX_TSR;

#[derive(Serialize)]
struct Out<T: Serialize> {
    experiment: &'static str,
    rows: Vec<T>,
    files: Vec<String>,
    starts: usize,
    duration_s: f32,
    reflexes: String,
}

fn opt(v: Option<f32>) -> String {
    v.map_or(String::new(), |x| x.to_string())
}

/// Runs `experiment entrainment | leg-length | cpg-period`.
pub fn run(a: &ExperimentArgs) -> CliResult<()> {
    let model = load_model(a.model.as_deref(), None)?;
    let gains = load_gains(a.one_gains().map_err(bad)?.as_deref())?;
    let name = match a.name {
        ExperimentName::Entrainment => "entrainment",
        ExperimentName::LegLength => "leg-length",
        ExperimentName::CpgPeriod => "cpg-period",
        ExperimentName::Ablation | ExperimentName::Sensitivity | ExperimentName::Envelope => {
            unreachable!("ablation, sensitivity and envelope have their own runners")
        }
    };
    // Flags these experiments cannot honour are refused (before anything is written), not ignored.
    if a.seed != 0 {
        return Err(bad(format!(
            "--seed {}: experiment {name} starts its robots from evenly spread CPG phases and takes no seed",
            a.seed
        )));
    }
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("experiment-{name}")));
    if dir.exists() && !dir.is_dir() {
        return Err(bad(format!(
            "--out {}: is a file; expected a directory",
            dir.display()
        )));
    }
    std::fs::create_dir_all(&dir).map_err(|e| {
        bad(format!(
            "--out {}: cannot create the directory: {e}",
            dir.display()
        ))
    })?;
    let starts = a.starts_or(16) as usize;
    // Figs. 4, 5 and 6 run on the backend the user chose.
    check_backend(a.backend)?;
    let (mut backend, _) = start_backend(a.backend, a.threads)?;
    let mut files = Vec::new();
    let mut put = |file: &str, text: &str| -> CliResult<()> {
        let p = dir.join(file);
        write_output("--out", &p, text.as_bytes())?;
        files.push(p.display().to_string());
        Ok(())
    };
    let summary: String;
    let json = match a.name {
        ExperimentName::Entrainment => {
            // The pendulum needs 10 s to settle on its limit cycle: a shorter --duration is
            // raised, and said so.
            let duration = a.duration.max(10.0);
            if duration > a.duration {
                eprintln!(
                    "quadcpg: experiment entrainment: --duration {} raised to {duration} s (the entrained pendulum needs 10 s to settle)",
                    a.duration
                );
            }
            let rows = entrainment(backend.as_mut(), &model, &gains, &ENTRAINMENT_K, duration)
                .map_err(anyhow::Error::new)?;
            let mut csv = String::from("k_tsr,half_period_s,natural_half_period_s,free_cpg_half_period_s,amplitude_rad\n");
            for r in &rows {
                let _ = writeln!(csv, "{},{},{},{},{}", r.k_tsr, opt(r.half_period_s), r.natural_half_period_s, r.free_cpg_half_period_s, r.amplitude_rad);
            }
            put("entrainment.csv", &csv)?;
            let pts = |f: fn(&EntrainmentRow) -> Option<f32>| rows.iter().map(|r| (f64::from(r.k_tsr), f(r).map(f64::from))).collect::<Vec<_>>();
            put("entrainment.svg", &line_chart(
                "Fig. 4: half period of a leg pendulum entrained by a CPG",
                "k_tsr (1/rad)",
                "half period (s)",
                &[("entrained", pts(|r| r.half_period_s)), ("pendulum T_sw/2", pts(|r| Some(r.natural_half_period_s)))],
            ))?;
            let mono = rows.windows(2).all(|w| match (w[0].half_period_s, w[1].half_period_s) {
                (Some(a), Some(b)) => b < a,
                _ => false,
            });
            summary = format!(
                "# Fig. 4: entrainment\n\nThe robot's legs swinging from its trunk held in the air (knees held at the stance angle by a stiff PD, the trot network's links cut), each driven by its own CPG with the tonic stretch reflex; τ, τ' scaled so the free CPG period equals the leg's natural period T_sw = {:.3} s. The left fore hip is measured over the second half of the run.\n\n| k_tsr | half period (s) | amplitude (rad) |\n|---|---|---|\n{}\nThe entrained half period {} with k_tsr (the paper: the larger k_tsr, the smaller the period).\n",
                2.0 * rows[0].natural_half_period_s,
                rows.iter().map(|r| format!("| {} | {} | {:.3} |\n", r.k_tsr, r.half_period_s.map_or("—".into(), |v| format!("{v:.3}")), r.amplitude_rad)).collect::<String>(),
                if mono { "decreases monotonically" } else { "does NOT decrease monotonically" }
            );
            serde_json::to_value(Out { experiment: name, rows, files: vec![], starts: 1, duration_s: duration, reflexes: "tsr".into() })
        }
        ExperimentName::LegLength | ExperimentName::CpgPeriod => {
            let fig6_title = format!(
                "Fig. 6: half walking period against half the free CPG period ({:.2} m legs)",
                model.leg.thigh_length + model.leg.shank_length
            );
            let (rows, xname, xlabel, title): (Vec<WalkRow>, &str, &str, &str) = if a.name == ExperimentName::LegLength {
                (leg_length_sweep(backend.as_mut(), &model, &gains, SECTION3_REFLEXES, &LEG_LENGTHS, starts, a.duration).map_err(anyhow::Error::new)?, "leg_length_m", "leg length (m)", "Fig. 5: half walking period against leg length (T_cpg matched to T_sw)")
            } else {
                (cpg_period_sweep(backend.as_mut(), &model, &gains, SECTION3_REFLEXES, &cpg_half_periods(), starts, a.duration).map_err(anyhow::Error::new)?, "free_cpg_half_period_s", "half free CPG period (s)", &fig6_title)
            };
            let x = |r: &WalkRow| if a.name == ExperimentName::LegLength { f64::from(r.leg_length_m) } else { f64::from(r.free_cpg_half_period_s) };
            let mut csv = String::from("leg_length_m,free_cpg_half_period_s,natural_half_period_s,walking_half_period_s,stance_free_duration_s,stable_rate,joule_per_m,speed_mps\n");
            for r in &rows {
                let _ = writeln!(csv, "{},{},{},{},{},{},{},{}", r.leg_length_m, r.free_cpg_half_period_s, r.natural_half_period_s, opt(r.walking_half_period_s), opt(r.stance_free_duration_s), r.stable_rate, opt(r.joule_per_m), opt(r.speed_mps));
            }
            put(&format!("{name}.csv"), &csv)?;
            let pts = |f: &dyn Fn(&WalkRow) -> Option<f32>| rows.iter().map(|r| (x(r), f(r).map(f64::from))).collect::<Vec<_>>();
            put(&format!("{name}.svg"), &line_chart(title, xlabel, "s", &[
                ("walking T_cpg^w/2", pts(&|r| r.walking_half_period_s)),
                ("swing leg T_sw/2", pts(&|r| Some(r.natural_half_period_s))),
                ("stance free motion D_sp", pts(&|r| r.stance_free_duration_s)),
                ("free CPG T_cpg^0/2", pts(&|r| Some(r.free_cpg_half_period_s))),
            ]))?;
            put(&format!("{name}-energy.svg"), &line_chart("Joule loss per metre (stable starts)", xlabel, "J/m", &[("Joule loss", pts(&|r| r.joule_per_m))]))?;
            let stable: Vec<&WalkRow> = rows.iter().filter(|r| r.stable_rate >= 0.5).collect();
            let band = match (stable.first(), stable.last()) {
                (Some(a0), Some(b0)) => format!("{:.3}–{:.3}", x(a0), x(b0)),
                _ => "none".into(),
            };
            let best = stable.iter().filter(|r| r.joule_per_m.is_some()).min_by(|p, q| p.joule_per_m.partial_cmp(&q.joule_per_m).unwrap());
            summary = format!(
                "# {title}\n\nCPG with the tonic stretch reflex, {starts} starts per point, {} s each on flat ground. A point is stable when at least half of its starts walk (at 0.1 m/s or more) without falling.\n\n- stable band ({xname}): {band}\n- least Joule loss per metre: {}\n\n| {xname} | walking half period (s) | stable | J/m |\n|---|---|---|---|\n{}",
                a.duration,
                best.map_or("—".into(), |r| format!("{:.2} J/m at {:.3}", r.joule_per_m.unwrap(), x(r))),
                rows.iter().map(|r| format!("| {:.3} | {} | {:.0}% | {} |\n", x(r), r.walking_half_period_s.map_or("—".into(), |v| format!("{v:.3}")), 100.0 * r.stable_rate, r.joule_per_m.map_or("—".into(), |v| format!("{v:.2}")))).collect::<String>()
            );
            serde_json::to_value(Out { experiment: name, rows, files: vec![], starts, duration_s: a.duration, reflexes: reflex_list(SECTION3_REFLEXES) })
        }
        ExperimentName::Ablation | ExperimentName::Sensitivity | ExperimentName::Envelope => {
            unreachable!()
        }
    }
    .map_err(anyhow::Error::new)?;
    put("summary.md", &summary)?;
    if a.json {
        let mut v = json;
        v["files"] = serde_json::json!(files);
        return print_json(&v);
    }
    print_stdout(&format!("{summary}\nwrote {}\n", files.join(", ")))
}
