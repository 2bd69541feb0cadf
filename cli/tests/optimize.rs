//! `quadcpg optimize`, `evaluate` and `export` against the contract: bad campaigns exit 2 naming
//! the field and write nothing, a killed campaign (stopped, or SIGKILLed) resumes to exactly the
//! uninterrupted result, corrupt checkpoints are refused and left alone, `--min-success` exits 3.
//! Every campaign here is tiny (a few episodes of 1–3 s).

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

mod common;
use common::{quadcpg, stderr, stdout};

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("optimize-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

fn s(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

/// Exit 2, exactly one stderr line containing every needle, no panic.
fn assert_bad_input(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "expected exit 2, stderr: {err}");
    assert_eq!(err.lines().count(), 1, "expected one stderr line: {err}");
    assert!(!err.contains("panic"), "{err}");
    for n in needles {
        assert!(err.contains(n), "stderr {err:?} should contain {n:?}");
    }
}

/// A campaign of 3 CMA-ES generations of 4 on 3 scenarios of `duration` s, refinement on.
fn tiny(seed: u64, duration: f64) -> String {
    format!(
        r#"
name = "tiny"
seed = {seed}

[search]
population = 4

[search.bounds]
k_tsr = [4.0, 12.0]
k_er = [0.0, 10.0]

[budget]
evaluations = 15

[refine]
enabled = true
evaluations = 3
batch = 3

[scenarios]
per_generation = 3
duration_s = {duration}

[[scenarios.families]]
kind = "step"
difficulty = [0.1, 0.3]

[[scenarios.families]]
kind = "slope_down"

[selection]
candidates = 2
scenarios = 3

[report]
test_episodes = 4
random_search = true
"#
    )
}

/// The campaign file `campaign` run uninterrupted into `dir/whole`, the run a resume must match.
fn uninterrupted(dir: &Path, campaign: &str) -> PathBuf {
    let whole = dir.join("whole");
    let o = quadcpg(&[
        "optimize",
        campaign,
        "--out",
        &s(&whole),
        "--backend",
        "cpu",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    whole
}

/// `--resume` of `run` ends at `whole`'s `best.toml` (timestamps aside); returns it.
fn assert_resumes_to(run: &Path, whole: &Path) -> String {
    let o = quadcpg(&["optimize", "--out", &s(run), "--resume", "--backend", "cpu"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let best = read(&run.join("best.toml"));
    assert_eq!(
        without_timestamps(&best),
        without_timestamps(&read(&whole.join("best.toml")))
    );
    best
}

fn without_timestamps(text: &str) -> String {
    text.lines()
        .filter(|l| !l.contains("_at = "))
        .collect::<Vec<_>>()
        .join("\n")
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn bad_campaigns_exit_2_naming_the_field_and_write_nothing() {
    let dir = scratch("bad");
    let cases: [(&str, &str, &[&str]); 6] = [
        (
            "unknown.toml",
            "[budget]\nevalutions = 10\n",
            &["budget.evalutions", "unknown field"],
        ),
        (
            "inverted.toml",
            "[search.bounds]\nk_tsr = [20.0, 2.0]\n",
            &["search.bounds.k_tsr", "inverted"],
        ),
        (
            "zero.toml",
            "[budget]\nevaluations = 0\n",
            &["budget.evaluations", "zero budget"],
        ),
        (
            "nan.toml",
            "[search.bounds]\nk_tr = [nan, 2.0]\n",
            &["search.bounds.k_tr", "NaN"],
        ),
        (
            "name.toml",
            "[search.bounds]\nk_wobble = [0.0, 2.0]\n",
            &["search.bounds.k_wobble", "no gain is named"],
        ),
        (
            "family.toml",
            "[[scenarios.families]]\nkind = \"slope_up\"\ndifficulty = [0.9, 0.1]\n",
            &["scenarios.families[0].difficulty"],
        ),
    ];
    for (file, text, needles) in cases {
        let path = write(&dir, file, text);
        let out = dir.join(format!("out-{file}"));
        let o = quadcpg(&["optimize", &path, "--out", &s(&out), "--backend", "cpu"]);
        assert_bad_input(&o, needles);
        assert!(stderr(&o).contains(file), "names the file: {}", stderr(&o));
        assert!(!out.exists(), "{file}: nothing written");
    }
}

#[test]
fn a_family_whose_ground_the_models_leg_cannot_reach_is_refused_naming_it() {
    let dir = scratch("short-leg");
    let short = write(
        &dir,
        "short.toml",
        "[leg]\nthigh_length = 0.05\nshank_length = 0.05\n",
    );
    let drops = tiny(2, 1.0).replace(
        "kind = \"slope_down\"",
        "kind = \"drop\"\ndifficulty = [1.0, 2.0]",
    );
    let campaign = write(&dir, "c.toml", &drops);
    let out = dir.join("run");
    let o = quadcpg(&[
        "optimize",
        &campaign,
        "--model",
        &short,
        "--out",
        &s(&out),
        "--backend",
        "cpu",
    ]);
    assert_bad_input(
        &o,
        &[
            "scenarios.families[1] (drop)",
            "at difficulty 2",
            "more than the model's leg",
        ],
    );
    assert!(!out.exists(), "nothing written");
    // The model's own 30 cm leg reaches a 15.5 cm drop.
    let o = quadcpg(&[
        "optimize",
        &campaign,
        "--out",
        &s(&out),
        "--backend",
        "cpu",
        "--stop-after",
        "1",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_non_empty_directory_is_refused_without_resume_and_left_alone() {
    let dir = scratch("nonempty");
    let out = dir.join("run");
    std::fs::create_dir_all(&out).unwrap();
    write(&out, "notes.txt", "mine");
    let campaign = write(&dir, "c.toml", &tiny(1, 1.0));
    let o = quadcpg(&["optimize", &campaign, "--out", &s(&out), "--backend", "cpu"]);
    assert_bad_input(&o, &["--out", "not empty", "--resume"]);
    assert_eq!(read(&out.join("notes.txt")), "mine");
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 1);
    let o = quadcpg(&["optimize", &campaign, "--out", &s(&out), "--resume"]);
    assert_bad_input(&o, &["checkpoint.json", "nothing to resume"]);
}

#[test]
fn a_stopped_campaign_resumes_to_the_uninterrupted_best_toml() {
    let dir = scratch("stop");
    let campaign = write(&dir, "c.toml", &tiny(3, 1.0));
    let whole = dir.join("whole");
    let o = quadcpg(&[
        "optimize",
        &campaign,
        "--out",
        &s(&whole),
        "--backend",
        "cpu",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: Value = serde_json::from_str(&stdout(&o)).expect("one JSON object on stdout");
    assert_eq!(j["stage"], "done");
    assert_eq!(j["cma_evaluations"], 12);
    assert_eq!(j["refine_evaluations"], 3);
    assert_eq!(j["random_evaluations"], 15);
    assert_eq!(j["random_episodes"], 45);
    assert_eq!(
        j["cma_episodes"].as_u64().unwrap() + j["refine_episodes"].as_u64().unwrap(),
        45,
        "random search spends exactly the search's episodes"
    );
    assert_eq!(j["held_out"].as_array().unwrap().len(), 3);
    // The same counters by stage name, one object per stage the campaign runs.
    let solvers = j["solvers"].as_object().expect("a solvers object");
    assert_eq!(
        solvers.keys().collect::<Vec<_>>(),
        ["cma", "random", "refine"]
    );
    for (name, spent) in solvers {
        for k in ["evaluations", "episodes"] {
            assert_eq!(spent[k], j[format!("{name}_{k}")], "{name}.{k}");
        }
        assert!(
            spent["batches"].as_u64().unwrap() > 0,
            "{name} ran no batch"
        );
    }
    for f in [
        "campaign.toml",
        "checkpoint.json",
        "history.csv",
        "best.toml",
        "best.json",
        "best.provenance.json",
        "best.csv",
        "report.md",
    ] {
        assert!(whole.join(f).is_file(), "{f} written");
    }
    let best = read(&whole.join("best.toml"));
    for key in [
        "git_revision",
        "git_dirty",
        "backend = cpu",
        "master_seed = 3",
        "scenario_hash",
        "budget",
        "objective",
        "started_at",
        "finished_at",
        "version",
    ] {
        assert!(best.contains(key), "best.toml provenance has {key}");
    }
    // The history has one row per search evaluation: 12 + 3 + 15 and a header.
    assert_eq!(read(&whole.join("history.csv")).lines().count(), 31);
    // The convergence plot: a best and a median per method and generation, best ≥ median, and
    // its SVG draws one series per CSV column pair.
    let objective = read(&whole.join("objective.csv"));
    let rows: Vec<Vec<&str>> = objective
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert!(!rows.is_empty());
    for r in &rows {
        let (best, median): (f64, f64) = (r[2].parse().unwrap(), r[3].parse().unwrap());
        assert!(best >= median && (0.0..=1.0).contains(&best), "{r:?}");
    }
    let methods: std::collections::BTreeSet<&str> = rows.iter().map(|r| r[0]).collect();
    let svg = read(&whole.join("objective.svg"));
    assert_eq!(svg.matches("data-series=").count(), 2 * methods.len());

    let part = dir.join("part");
    let o = quadcpg(&[
        "optimize",
        &campaign,
        "--out",
        &s(&part),
        "--backend",
        "cpu",
        "--stop-after",
        "2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!part.join("best.toml").exists(), "not finished yet");
    let o = quadcpg(&[
        "optimize",
        "--out",
        &s(&part),
        "--resume",
        "--backend",
        "cpu",
        "--stop-after",
        "3",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = quadcpg(&[
        "optimize",
        &campaign,
        "--out",
        &s(&part),
        "--resume",
        "--backend",
        "cpu",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let resumed = read(&part.join("best.toml"));
    assert!(
        resumed.contains("resumed_at"),
        "the resumes are in the provenance"
    );
    assert_eq!(without_timestamps(&resumed), without_timestamps(&best));
    assert_eq!(
        read(&part.join("history.csv")),
        read(&whole.join("history.csv"))
    );

    // A different campaign file cannot resume it.
    let other = write(&dir, "other.toml", &tiny(4, 1.0));
    let o = quadcpg(&["optimize", &other, "--out", &s(&part), "--resume"]);
    assert_bad_input(&o, &["other.toml", "differs"]);

    // export renders exactly the run directory's files; the JSON table loads with --gains.
    for (format, file) in [
        ("toml", "best.toml"),
        ("json", "best.json"),
        ("csv", "best.csv"),
        ("md", "report.md"),
    ] {
        let o = quadcpg(&["export", &s(&whole), "--format", format]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(
            stdout(&o),
            read(&whole.join(file)),
            "export --format {format}"
        );
    }
    let exported = write(
        &dir,
        "exported.json",
        &stdout(&quadcpg(&["export", &s(&whole), "--json"])),
    );
    for g in [exported, s(&whole.join("best.toml"))] {
        let o = quadcpg(&[
            "simulate",
            "--gains",
            &g,
            "--duration",
            "0.01",
            "--backend",
            "cpu",
        ]);
        assert!(o.status.success(), "--gains {g}: {}", stderr(&o));
    }
    let o = quadcpg(&["export", &s(&dir), "--format", "toml"]);
    assert_bad_input(&o, &["checkpoint.json"]);
    // This campaign searched no model value: export --model is bad input, and wrote no model.
    assert!(!whole.join("best.model.toml").exists());
    let o = quadcpg(&["export", &s(&whole), "--model"]);
    assert_bad_input(&o, &["--model", "no model value"]);
}

#[test]
fn a_co_design_campaign_writes_and_exports_its_model() {
    let dir = scratch("codesign");
    let text = tiny(7, 1.0).replace(
        "k_er = [0.0, 10.0]",
        "k_er = [0.0, 10.0]\n\"model.hip_motor.damping\" = [0.2, 0.4]",
    );
    let campaign = write(&dir, "c.toml", &text);
    let run = dir.join("run");
    let o = quadcpg(&["optimize", &campaign, "--out", &s(&run), "--backend", "cpu"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let model = read(&run.join("best.model.toml"));
    let o = quadcpg(&["export", &s(&run), "--model"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stdout(&o), model);
    // The exported model loads with --model, its searched value inside the bounds.
    let path = write(&dir, "m.toml", &model);
    let j =
        serde_json::from_str::<Value>(&stdout(&quadcpg(&["model", "--model", &path, "--json"])))
            .expect("model --json");
    let d = j["parameters"]["hip_motor"]["damping"].as_f64().unwrap();
    assert!((0.2..=0.4).contains(&d), "{d}");
    assert!(read(&run.join("best.toml")).contains("co-designed model.hip_motor.damping"));
    // An unquoted dotted model key is bad input that says how to write it.
    let bad = write(
        &dir,
        "bad.toml",
        "[search.bounds]\nmodel.hip_motor.damping = [0.2, 0.4]\n",
    );
    let o = quadcpg(&["optimize", &bad, "--out", &s(&dir.join("x"))]);
    assert_bad_input(&o, &["search.bounds.model", "quote it"]);
    assert!(!dir.join("x").exists(), "nothing written");
}

#[test]
fn a_sigkilled_campaign_with_a_schedule_in_its_search_resumes_to_the_uninterrupted_best_toml() {
    let dir = scratch("sigkill");
    // Two Δ of a gain schedule and a blend's gate searched beside the gains, from a base table
    // whose blend shifts the swing.
    let with_schedule = tiny(5, 3.0).replace(
        "k_er = [0.0, 10.0]",
        "k_er = [0.0, 10.0]\n\"schedule.u0.pitch\" = [-8.0, 8.0]\n\"schedule.knee_swing_offset.stumble\" = [-0.3, 0.3]\n\"blend.0.gate.stumble\" = [-2.0, 2.0]",
    ) + "\n[search.base]\nknee_kd = 0.2\n[search.base.blend.0]\nshift = { knee_swing_offset = 0.1 }\n";
    let campaign = write(&dir, "c.toml", &with_schedule);
    let whole = uninterrupted(&dir, &campaign);

    let part = dir.join("part");
    let mut child = Command::new(env!("CARGO_BIN_EXE_quadcpg"))
        .args([
            "optimize",
            &campaign,
            "--out",
            &s(&part),
            "--backend",
            "cpu",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Kill it (SIGKILL) once two CMA-ES generations are checkpointed.
    let start = Instant::now();
    loop {
        let text = std::fs::read_to_string(part.join("checkpoint.json")).unwrap_or_default();
        if text.contains("\"cma_batches\":2") || start.elapsed() > Duration::from_secs(60) {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let text = read(&part.join("checkpoint.json"));
    assert!(!text.contains("\"stage\":\"done\""), "killed mid-run");
    assert!(!part.join("best.toml").exists());
    let best = assert_resumes_to(&part, &whole);
    assert!(
        best.contains("[schedule"),
        "the tuned table carries its schedule: {best}"
    );
    assert!(
        best.contains("[blend.0.gate]\nstumble = ")
            && best.contains("# searched in [-2.0, 2.0]")
            && best.contains("[blend.0.shift]\nknee_swing_offset = 0.1\n")
            && best.contains("knee_kd = 0.2\n"),
        "the tuned table carries its base's blend and its searched gate: {best}"
    );
    // A `[search.base]` is what the report and best.toml compare with, and they say so.
    let report = read(&whole.join("report.md"));
    assert!(
        report.contains("| gain | tuned | The base table (model values: the base model) |")
            && report.contains("keeps its value in the base table")
            && !report.contains("Table 1 (model values"),
        "{report}"
    );
    assert!(best.contains("; the base table: "), "{best}");
    // The exported CSV and Markdown list each searched Δ, with its bounds.
    for (format, row) in [("csv", ",true,-8.0,8.0"), ("md", "| [-8.0, 8.0] |")] {
        let o = quadcpg(&["export", &s(&part), "--format", format]);
        assert!(o.status.success(), "{}", stderr(&o));
        let line = stdout(&o)
            .lines()
            .find(|l| l.contains("schedule.u0.pitch"))
            .map(str::to_string);
        assert!(
            line.as_ref().is_some_and(|l| l.ends_with(row)),
            "{format}: {line:?}"
        );
    }
}

fn spawn_optimize(args: &[&str]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_quadcpg"))
        .arg("optimize")
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

#[test]
fn a_second_process_on_a_run_directory_exits_2_naming_the_holder_and_a_sigkilled_holder_blocks_no_resume()
 {
    let dir = scratch("lock");
    // Long enough to be running while the others try (dozens of generations of 8 s episodes).
    let campaign = write(
        &dir,
        "c.toml",
        &tiny(8, 8.0).replace("evaluations = 15", "evaluations = 400"),
    );
    let run = dir.join("run");
    let mut holder = spawn_optimize(&[&campaign, "--out", &s(&run), "--backend", "cpu"]);
    let start = Instant::now();
    while !run.join("checkpoint.json").is_file() && start.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(5));
    }
    let pid = holder.id().to_string();
    assert_eq!(
        read(&run.join("run.lock")).trim(),
        pid,
        "the lock names its holder"
    );
    for args in [
        vec!["--out", &s(&run), "--resume", "--backend", "cpu"],
        vec![&campaign, "--out", &s(&run), "--resume", "--backend", "cpu"],
        vec![&campaign, "--out", &s(&run), "--backend", "cpu"],
    ] {
        let o = quadcpg(&[&["optimize"][..], &args].concat());
        assert_bad_input(&o, &["run directory", "is in use by process", &pid]);
    }
    assert!(
        holder.try_wait().unwrap().is_none(),
        "the holder still runs"
    );
    holder.kill().unwrap();
    holder.wait().unwrap();
    // The operating system released the killed holder's lock: a resume runs.
    let o = quadcpg(&[
        "optimize",
        "--out",
        &s(&run),
        "--resume",
        "--backend",
        "cpu",
        "--stop-after",
        "1",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read(&run.join("run.lock")), "", "released on exit: empty");
}

#[test]
fn of_two_fresh_campaigns_started_together_on_one_directory_exactly_one_runs() {
    let dir = scratch("race");
    let campaign = write(&dir, "c.toml", &tiny(9, 1.0));
    let run = dir.join("run");
    let args = [campaign.as_str(), "--out", &s(&run), "--backend", "cpu"];
    let (a, b) = (spawn_optimize(&args), spawn_optimize(&args));
    let ids = [a.id(), b.id()];
    let outs = [a.wait_with_output().unwrap(), b.wait_with_output().unwrap()];
    let codes: Vec<_> = outs.iter().map(|o| o.status.code()).collect();
    assert!(
        codes == [Some(0), Some(2)] || codes == [Some(2), Some(0)],
        "{codes:?}"
    );
    let loser = codes.iter().position(|c| *c == Some(2)).unwrap();
    let err = stderr(&outs[loser]);
    let winner = ids[1 - loser].to_string();
    // In use (its holder caught before it wrote its id reads "another process"), or already
    // written to by the winner.
    assert!(
        err.contains(&format!("in use by process {winner}"))
            || err.contains("in use by another process")
            || err.contains("not empty"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(run.join("best.toml").is_file());
}

#[test]
fn a_campaign_whose_directory_stops_taking_writes_exits_in_one_line_and_resumes_once_it_does() {
    // The directory is swapped for a file mid-run: every write fails, as on a directory turned
    // read-only (which root, as CI runs, would write through) or a full disk.
    let dir = scratch("unwritable");
    let campaign = write(&dir, "c.toml", &tiny(7, 3.0));
    let whole = uninterrupted(&dir, &campaign);
    let (run, aside) = (dir.join("run"), dir.join("aside"));
    let child = spawn_optimize(&[&campaign, "--out", &s(&run), "--backend", "cpu"]);
    let start = Instant::now();
    loop {
        let text = std::fs::read_to_string(run.join("checkpoint.json")).unwrap_or_default();
        if text.contains("\"cma_batches\":1") || start.elapsed() > Duration::from_secs(60) {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    std::fs::rename(&run, &aside).unwrap();
    std::fs::write(&run, "not a directory").unwrap();
    let o = child.wait_with_output().unwrap();
    let err = stderr(&o);
    assert!(
        !o.status.success(),
        "a write failed, yet it exited 0: {err}"
    );
    // After the progress lines, the error: one line naming the file.
    let last = err.trim().lines().last().unwrap_or("");
    assert!(
        last.contains("cannot write the file") && last.contains(&s(&run)),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    let kept = read(&aside.join("checkpoint.json"));
    assert!(!kept.contains("\"stage\":\"done\""), "stopped mid-run");
    std::fs::remove_file(&run).unwrap();
    std::fs::rename(&aside, &run).unwrap();
    assert_resumes_to(&run, &whole);
}

/// A tmpfs mounted for one test, unmounted when dropped (a failed assertion included).
struct Tmpfs(PathBuf);

impl Tmpfs {
    /// A tmpfs of `bytes` at `at`, or why not (mounting needs root, or CAP_SYS_ADMIN).
    fn mount(at: &Path, bytes: u64) -> Result<Tmpfs, String> {
        std::fs::create_dir_all(at).unwrap();
        let o = Command::new("mount")
            .args([
                "-t",
                "tmpfs",
                "-o",
                &format!("size={bytes}"),
                "tmpfs",
                &s(at),
            ])
            .output()
            .map_err(|e| format!("mount: {e}"))?;
        if o.status.success() {
            Ok(Tmpfs(at.to_path_buf()))
        } else {
            Err(String::from_utf8_lossy(&o.stderr).trim().to_string())
        }
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

fn dir_bytes(dir: &Path) -> u64 {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().metadata().unwrap().len())
        .sum()
}

#[test]
fn a_campaign_on_a_full_disk_stops_in_one_line_and_its_directory_copied_out_resumes() {
    // Issue 38: on a tmpfs of half a finished run's size, `optimize` stops with "No space left on
    // device", and the directory, copied out, resumes to the uninterrupted run's `best.toml`.
    // Mounting needs root; `.ci/run` sets QUADCPG_REQUIRE_TMPFS=1 where it can mount, so a
    // skip there is a failure.
    let dir = scratch("full-disk");
    let campaign = write(&dir, "c.toml", &tiny(7, 3.0));
    let whole = uninterrupted(&dir, &campaign);
    let half = dir_bytes(&whole) / 2;
    let disk = match Tmpfs::mount(&dir.join("disk"), half) {
        Ok(disk) => disk,
        Err(why) if std::env::var_os("QUADCPG_REQUIRE_TMPFS").is_none() => {
            eprintln!(
                "skipped: cannot mount a tmpfs here ({why}); QUADCPG_REQUIRE_TMPFS=1 makes this a failure"
            );
            return;
        }
        Err(why) => panic!("QUADCPG_REQUIRE_TMPFS is set but a tmpfs will not mount: {why}"),
    };
    let run = disk.0.join("run");
    let o = quadcpg(&["optimize", &campaign, "--out", &s(&run), "--backend", "cpu"]);
    let err = stderr(&o);
    assert!(
        !o.status.success(),
        "the disk filled, yet it exited 0: {err}"
    );
    let last = err.trim().lines().last().unwrap_or("");
    assert!(
        last.contains("No space left on device") && last.contains(&s(&run)),
        "the last line names the file and the cause: {err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    let kept = read(&run.join("checkpoint.json"));
    assert!(!kept.contains("\"stage\":\"done\""), "it stopped mid-run");
    let out = dir.join("copied");
    std::fs::create_dir_all(&out).unwrap();
    for e in std::fs::read_dir(&run).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), out.join(e.file_name())).unwrap();
    }
    drop(disk);
    assert_resumes_to(&out, &whole);
}

#[test]
fn a_corrupt_checkpoint_is_refused_and_never_overwritten() {
    let dir = scratch("corrupt");
    let campaign = write(&dir, "c.toml", &tiny(6, 1.0));
    let out = dir.join("run");
    let o = quadcpg(&[
        "optimize",
        &campaign,
        "--out",
        &s(&out),
        "--backend",
        "cpu",
        "--stop-after",
        "1",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let path = out.join("checkpoint.json");
    let good = read(&path);
    for (what, text) in [
        ("truncated", good[..good.len() / 3].to_string()),
        (
            "tampered",
            good.replacen("\"cma_batches\":1", "\"cma_batches\":7", 1),
        ),
        ("garbage", "not json at all".to_string()),
    ] {
        std::fs::write(&path, &text).unwrap();
        let o = quadcpg(&[
            "optimize",
            "--out",
            &s(&out),
            "--resume",
            "--backend",
            "cpu",
        ]);
        assert_bad_input(&o, &["checkpoint.json", "corrupt checkpoint"]);
        assert_eq!(
            read(&path),
            text,
            "{what}: the checkpoint is left as it was"
        );
    }
}

#[test]
fn evaluate_reports_both_tables_and_min_success_exits_3() {
    let dir = scratch("evaluate");
    // Hard blocks: Table 1 crosses none of them in 1 s.
    let campaign = write(
        &dir,
        "hard.toml",
        "[scenarios]\nduration_s = 1.0\n[[scenarios.families]]\nkind = \"step\"\ndifficulty = [1.0, 1.0]\n",
    );
    let gains = write(&dir, "g.toml", "k_tsr = 9.0\n");
    let args = |extra: &[&str]| {
        let mut v = vec![
            "evaluate",
            "--gains",
            gains.as_str(),
            "--campaign",
            campaign.as_str(),
            "--episodes",
            "4",
            "--backend",
            "cpu",
            "--json",
        ];
        v.extend_from_slice(extra);
        v.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let run = |extra: &[&str]| {
        let a = args(extra);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        quadcpg(&a)
    };
    let o = run(&[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: Value = serde_json::from_str(&stdout(&o)).expect("one JSON object");
    for key in [
        "episodes",
        "success_rate",
        "ci95",
        "mean_speed_mps",
        "fell_rate",
        "seed",
        "table1",
    ] {
        assert!(j.get(key).is_some(), "evaluate --json has {key}");
    }
    assert_eq!(j["episodes"], 4);
    assert_eq!(j["success_rate"], 0.0);
    assert_eq!(j["ci95"][0], 0.0);
    assert!(
        j["ci95"][1].as_f64().unwrap() > 0.4,
        "Wilson upper bound for 0 of 4"
    );
    assert!(j["table1"]["ci95"].is_array());
    let fam = j["families"].as_array().unwrap();
    assert_eq!(fam.len(), 1);
    assert_eq!(fam[0]["family"], "step");
    assert_eq!(fam[0]["episodes"], 4);
    assert_eq!(fam[0]["success_rate"], j["success_rate"]);
    assert_eq!(fam[0]["table1_success_rate"], j["table1"]["success_rate"]);
    let o = run(&["--no-table1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let k: Value = serde_json::from_str(&stdout(&o)).expect("one JSON object");
    assert!(k["table1"].is_null());
    assert_eq!(
        k["success_rate"], j["success_rate"],
        "the same held-out set"
    );
    let o = run(&["--min-success", "0.5"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("--min-success"));
    let _: Value = serde_json::from_str(&stdout(&o)).expect("the result is still printed");
    let o = run(&["--min-success", "0"]);
    assert_eq!(o.status.code(), Some(0));
    let o = run(&["--min-success", "1.5"]);
    assert_bad_input(&o, &["--min-success"]);
}

#[test]
fn presets_are_listed_printed_and_run_and_an_unknown_one_is_refused() {
    let o = quadcpg(&["optimize", "--list-presets"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let names: Vec<String> = stdout(&o)
        .lines()
        .map(|l| l.split_whitespace().next().unwrap_or("").to_string())
        .collect();
    assert_eq!(
        names[0], "frontier-preview-round2",
        "the default is listed first"
    );
    assert!(names.contains(&"frontier".to_string()), "{names:?}");
    assert!(names.contains(&"paper".to_string()), "{names:?}");
    let paper = include_str!("../../optimizer/src/campaign/presets/paper.toml");
    let default = include_str!("../../optimizer/src/campaign/presets/frontier_preview_round2.toml");
    let o = quadcpg(&["optimize", "--preset", "paper", "--print-default"]);
    assert_eq!(stdout(&o), paper);
    assert_eq!(stdout(&quadcpg(&["optimize", "--print-default"])), default);
    // One batch of the paper preset: its resolved campaign is the paper file's.
    let dir = scratch("preset");
    let run = dir.join("run");
    let o = quadcpg(&[
        "optimize",
        "--preset",
        "paper",
        "--out",
        &s(&run),
        "--backend",
        "cpu",
        "--stop-after",
        "1",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let written = optimizer::Campaign::from_toml(&read(&run.join("campaign.toml"))).unwrap();
    assert_eq!(written, optimizer::Campaign::from_toml(paper).unwrap());
    let o = quadcpg(&["optimize", "--preset", "papr", "--out", &s(&dir.join("x"))]);
    assert_bad_input(&o, &["--preset", "\"papr\"", "frontier", "paper"]);
    assert!(!dir.join("x").exists(), "nothing written");
    let file = write(&dir, "c.toml", paper);
    let o = quadcpg(&[
        "optimize",
        &file,
        "--preset",
        "paper",
        "--out",
        &s(&dir.join("y")),
    ]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "a file and a preset: {}",
        stderr(&o)
    );
}

#[test]
fn a_campaign_that_asks_for_its_envelope_reports_experiment_envelopes_points_first() {
    let dir = scratch("envelope-report");
    let text = tiny(11, 4.0) + "\n[report.envelope]\nstarts = 3\npoints = 2\nduration_s = 4.0\n";
    let campaign = write(&dir, "c.toml", &text);
    let run = dir.join("run");
    let o = quadcpg(&[
        "optimize",
        &campaign,
        "--out",
        &s(&run),
        "--backend",
        "cpu",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out: Value = serde_json::from_str(&stdout(&o)).expect("--json");
    let curves = out["envelope"]["curves"].as_array().expect("the envelope");
    assert_eq!(curves.len(), 20, "two tables x ten families");
    let report = read(&run.join("report.md"));
    let (env, test) = (
        report.find("## Envelope").expect("an envelope section"),
        report.find("## Held-out test").unwrap(),
    );
    assert!(env < test, "the report opens with the envelope");
    // Without a `[search.base]` the base is Table 1, and the report calls it that.
    assert!(
        report.contains("table and Table 1 (each on its own model)")
            && report.contains("| gain | tuned | Table 1 (model values"),
        "{report}"
    );
    assert!(read(&run.join("envelope.csv")).starts_with("table,family,unit,value"));
    assert!(read(&run.join("envelope.svg")).starts_with("<svg"));
    // Its points are `experiment envelope`'s on the same seed, starts and duration.
    let exp = serde_json::from_str::<Value>(&stdout(&quadcpg(&[
        "experiment",
        "envelope",
        "--starts",
        "3",
        "--points",
        "2",
        "--duration",
        "4",
        "--seed",
        "11",
        "--gains",
        &format!("tuned={}", s(&run.join("best.toml"))),
        "--backend",
        "cpu",
        "--json",
    ])))
    .expect("experiment --json");
    let exp_curves = exp["curves"].as_array().expect("curves");
    assert_eq!(exp_curves.len(), 20);
    let key = |c: &Value| {
        let table = c["table"].as_str().unwrap().replace("Table 1", "table1");
        (table, c["family"].as_str().unwrap().to_string())
    };
    for c in curves {
        let e = exp_curves
            .iter()
            .find(|e| key(e) == key(c))
            .expect("the same curve");
        assert_eq!(c["points"], e["points"], "{:?}", key(c));
    }
    // A resume of the finished campaign does not run the envelope again.
    let before = read(&run.join("checkpoint.json"));
    let o = quadcpg(&["optimize", &campaign, "--out", &s(&run), "--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let after = read(&run.join("checkpoint.json"));
    let episodes = |t: &str| {
        serde_json::from_str::<Value>(t).unwrap()["state"]["envelope"]["episodes"].clone()
    };
    assert_eq!(episodes(&before), episodes(&after));
    assert!(episodes(&after).as_u64().unwrap() > 0);
}
