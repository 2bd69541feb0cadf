//! The fuzzer's longer run (issue 38): every input parser, or those named, fed mutated and random
//! inputs from the repo's own files ([`quadcpg_tests::fuzz`]); prints a table, writes each
//! finding's input to `target/fuzz-findings/<target>-<n>.txt`, and exits 1 on any finding.
//!
//! `cargo run -p quadcpg-tests --example fuzz -- [--seconds S | --inputs N] [--seed K] [TARGET ...]`
//! (default: 30 s per target, seed 1, every target). Exit status 2 on a bad argument.

use quadcpg_tests::fuzz::{self, Budget, Report};

/// Findings printed per target (all kept ones are saved).
const SHOWN: usize = 5;

/// The parsed command line.
struct Args {
    budget: Budget,
    seed: u64,
    names: Vec<String>,
}

/// Reads the command line; the error is one line.
fn parse_args(args: &[String]) -> Result<Args, String> {
    let mut out = Args {
        budget: Budget::Seconds(30.0),
        seed: 1,
        names: Vec::new(),
    };
    let mut budget_given = false;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = |flag: &str| {
            it.next()
                .cloned()
                .ok_or_else(|| format!("{flag}: expected a value"))
        };
        match a.as_str() {
            "--seconds" | "--inputs" if budget_given => {
                return Err(format!("{a}: give one of --seconds and --inputs, once"));
            }
            "--seconds" => {
                let v = value(a)?;
                let s: f64 = v
                    .parse()
                    .ok()
                    .filter(|s: &f64| s.is_finite() && *s > 0.0)
                    .ok_or_else(|| format!("--seconds {v:?}: expected a positive number"))?;
                out.budget = Budget::Seconds(s);
                budget_given = true;
            }
            "--inputs" => {
                let v = value(a)?;
                let n: u64 = v
                    .parse()
                    .ok()
                    .filter(|&n| n > 0)
                    .ok_or_else(|| format!("--inputs {v:?}: expected a positive integer"))?;
                out.budget = Budget::Inputs(n);
                budget_given = true;
            }
            "--seed" => {
                let v = value(a)?;
                out.seed = v
                    .parse()
                    .map_err(|_| format!("--seed {v:?}: expected an integer in [0, 2^64)"))?;
            }
            "-h" | "--help" => {
                return Err(
                    "usage: fuzz [--seconds S | --inputs N] [--seed K] [TARGET ...]".into(),
                );
            }
            flag if flag.starts_with('-') => {
                return Err(format!(
                    "{flag:?}: unknown option; expected --seconds, --inputs or --seed"
                ));
            }
            name => out.names.push(name.to_string()),
        }
    }
    Ok(out)
}

fn main() {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    let args = match parse_args(&argv) {
        Ok(a) => a,
        Err(e) => {
            eprintln!("fuzz: {e}");
            std::process::exit(2);
        }
    };
    let all = fuzz::targets();
    let names: Vec<&str> = all.iter().map(|t| t.name).collect();
    for n in &args.names {
        if !names.contains(&n.as_str()) {
            eprintln!(
                "fuzz: no target is named {n:?}; expected one of {}",
                names.join(", ")
            );
            std::process::exit(2);
        }
    }
    let chosen: Vec<_> = all
        .into_iter()
        .filter(|t| args.names.is_empty() || args.names.iter().any(|n| n == t.name))
        .collect();
    let out_dir = fuzz::repo_root().join("target/fuzz-findings");
    println!(
        "fuzzing {} target(s), seed {}, {:?} each",
        chosen.len(),
        args.seed,
        args.budget
    );
    println!(
        "{:<18} {:>10} {:>10} {:>10} {:>9} {:>10}",
        "target", "inputs", "accepted", "rejected", "findings", "inputs/s"
    );
    let mut reports: Vec<Report> = Vec::new();
    for t in &chosen {
        let r = fuzz::run(t, args.seed, args.budget);
        println!(
            "{:<18} {:>10} {:>10} {:>10} {:>9} {:>10.0}",
            r.target,
            r.inputs,
            r.accepted,
            r.rejected,
            r.finding_count,
            r.rate()
        );
        reports.push(r);
    }
    let mut any = false;
    for r in &reports {
        for (n, f) in r.findings.iter().enumerate() {
            if !any {
                if let Err(e) = std::fs::create_dir_all(&out_dir) {
                    eprintln!("fuzz: {}: cannot create: {e}", out_dir.display());
                }
                println!("findings:");
                any = true;
            }
            let path = out_dir.join(format!("{}-{n}.txt", r.target));
            let saved = match std::fs::write(&path, &f.input) {
                Ok(()) => path.display().to_string(),
                Err(e) => format!("not saved ({e})"),
            };
            let mut kind = f.kind.to_string();
            if kind.len() > 300 {
                let mut cut = 300;
                while !kind.is_char_boundary(cut) {
                    cut -= 1;
                }
                kind.truncate(cut);
                kind.push('…');
            }
            if n < SHOWN {
                println!("  {} #{n}: {kind} (input: {saved})", r.target);
            }
        }
        if r.finding_count > SHOWN as u64 {
            println!(
                "  {}: {} more finding(s), the first {} saved in {}",
                r.target,
                r.finding_count - SHOWN as u64,
                r.findings.len(),
                out_dir.display()
            );
        }
        any |= r.finding_count > 0;
    }
    if any {
        std::process::exit(1);
    }
}
