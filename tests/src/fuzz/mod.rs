//! A small deterministic mutation fuzzer for every input parser (issue 38, item 3), on stable Rust
//! and with no dependency beyond the workspace's: a seeded mutator over a corpus of the repo's own
//! files, a runner that catches panics, times each input and checks what the parser returned, and
//! one [`Target`] per parser ([`targets`]).
//!
//! Every input must give Ok or a clean error: no panic, no input slower than [`HANG_LIMIT`], no
//! NaN or infinity in an accepted value, and a rejection's message one non-empty line. Anything
//! else is a [`Finding`], kept with the input that caused it.

use std::cell::{Cell, RefCell};
use std::panic::{AssertUnwindSafe, PanicHookInfo};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, mpsc};
use std::time::{Duration, Instant};

mod mutate;
mod targets;
pub use mutate::*;
pub use targets::*;

use engine::{Gains, Model};
use optimizer::run::{RunState, WorkBatch};
use optimizer::{Campaign, checkpoint};
use terrains::{BatchTerrains, Profile};

/// An input that takes longer than this is a finding (the "no hang past a second").
pub const HANG_LIMIT: Duration = Duration::from_secs(1);

/// How long the runner waits for a parser that has not returned before it gives the target up
/// (the input is recorded as a hang; the stuck worker thread is left behind).
pub const GIVE_UP_AFTER: Duration = Duration::from_secs(20);

/// The longest input the mutator makes (bytes): long enough for a checkpoint and a long line.
pub const MAX_INPUT: usize = 96 * 1024;

/// How many findings a report keeps with their inputs (it counts them all).
pub const MAX_KEPT: usize = 100;

// ---------------------------------------------------------------------------------------------
// Targets and the runner.

/// What a parser made of one input.
#[derive(Clone, Debug, PartialEq)]
pub enum Verdict {
    /// It was accepted; `finite` says every number in the accepted value is finite.
    Accepted {
        /// Every number of the accepted value is finite (and the value round-trips).
        finite: bool,
    },
    /// It was refused with this message.
    Rejected {
        /// The error as the user would see it.
        message: String,
    },
}

impl Verdict {
    /// A rejection with `e`'s message.
    pub fn rejected(e: impl std::fmt::Display) -> Self {
        Verdict::Rejected {
            message: e.to_string(),
        }
    }
}

/// A parser to fuzz: its name, its seed corpus, and the function that parses one input and
/// checks what it accepted.
#[derive(Clone)]
pub struct Target {
    /// A short name (the example's TARGET argument and the findings' file names).
    pub name: &'static str,
    /// The seed inputs: the repo's own files for this parser.
    pub corpus: Vec<String>,
    /// Parses one input.
    pub run: fn(&str) -> Verdict,
}

/// How much to fuzz.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Budget {
    /// This many inputs.
    Inputs(u64),
    /// Until this many seconds have passed.
    Seconds(f64),
}

/// What was wrong with one input's handling.
#[derive(Clone, Debug, PartialEq)]
pub enum FindingKind {
    /// The parser panicked, with this message and location.
    Panic(String),
    /// It took this long (over [`HANG_LIMIT`]); at least [`GIVE_UP_AFTER`] if it never returned.
    Hang(Duration),
    /// It accepted a value with a NaN or an infinity in it.
    NotFinite,
    /// Its error ran over more than one line.
    MultiLineError(String),
    /// Its error said nothing.
    EmptyError,
}

impl FindingKind {
    /// One word for the kind (the table's and the files' label).
    pub fn label(&self) -> &'static str {
        match self {
            FindingKind::Panic(_) => "panic",
            FindingKind::Hang(_) => "hang",
            FindingKind::NotFinite => "not-finite",
            FindingKind::MultiLineError(_) => "multi-line-error",
            FindingKind::EmptyError => "empty-error",
        }
    }
}

impl std::fmt::Display for FindingKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FindingKind::Panic(m) => write!(f, "panic: {m}"),
            FindingKind::Hang(d) => write!(f, "hang: {:.3} s", d.as_secs_f64()),
            FindingKind::NotFinite => f.write_str("accepted a non-finite value"),
            FindingKind::MultiLineError(m) => write!(f, "multi-line error: {m:?}"),
            FindingKind::EmptyError => f.write_str("empty error message"),
        }
    }
}

/// One finding, with the input that caused it.
#[derive(Clone, Debug, PartialEq)]
pub struct Finding {
    /// What went wrong.
    pub kind: FindingKind,
    /// The input.
    pub input: String,
}

/// A run's counts and its findings.
#[derive(Clone, Debug)]
pub struct Report {
    /// The target's name.
    pub target: &'static str,
    /// Inputs tried.
    pub inputs: u64,
    /// Inputs accepted.
    pub accepted: u64,
    /// Inputs refused.
    pub rejected: u64,
    /// Findings, the first [`MAX_KEPT`] with their inputs.
    pub findings: Vec<Finding>,
    /// Findings in all.
    pub finding_count: u64,
    /// Wall time of the run.
    pub elapsed: Duration,
}

impl Report {
    /// Inputs per second.
    pub fn rate(&self) -> f64 {
        self.inputs as f64 / self.elapsed.as_secs_f64().max(1e-9)
    }
}

type Hook = Box<dyn Fn(&PanicHookInfo<'_>) + Sync + Send + 'static>;

/// How many runs are fuzzing now, and the hook that was installed before the first.
static QUIET: Mutex<(usize, Option<Arc<Hook>>)> = Mutex::new((0, None));

thread_local! {
    /// Whether this thread is a fuzzing worker (its panics are findings, not printed).
    static FUZZING: Cell<bool> = const { Cell::new(false) };
    /// Where this worker's last panic happened.
    static LAST_PANIC_AT: RefCell<String> = const { RefCell::new(String::new()) };
}

/// While alive, panics on fuzzing workers are not printed (their location is kept for the
/// finding); panics elsewhere still reach the previous hook, which is restored by the last drop.
struct QuietPanics;

impl QuietPanics {
    fn new() -> Self {
        let mut q = QUIET.lock().unwrap_or_else(|e| e.into_inner());
        if q.0 == 0 {
            let previous: Arc<Hook> = Arc::new(std::panic::take_hook());
            let inner = Arc::clone(&previous);
            std::panic::set_hook(Box::new(move |info| {
                if FUZZING.with(Cell::get) {
                    let at = info
                        .location()
                        .map_or_else(String::new, |l| format!("{}:{}", l.file(), l.line()));
                    LAST_PANIC_AT.with(|p| *p.borrow_mut() = at);
                } else {
                    inner(info);
                }
            }));
            q.1 = Some(previous);
        }
        q.0 += 1;
        QuietPanics
    }
}

impl Drop for QuietPanics {
    fn drop(&mut self) {
        let mut q = QUIET.lock().unwrap_or_else(|e| e.into_inner());
        q.0 -= 1;
        if q.0 == 0 {
            drop(std::panic::take_hook());
            if let Some(previous) = q.1.take() {
                match Arc::try_unwrap(previous) {
                    Ok(hook) => std::panic::set_hook(hook),
                    // A stuck worker's hook still holds it: call through the shared one.
                    Err(shared) => std::panic::set_hook(Box::new(move |info| shared(info))),
                }
            }
        }
    }
}

/// What a worker sends back for one input: the verdict or the panic's message, and the time.
type Outcome = (Result<Verdict, String>, Duration);

/// The message of a caught panic's payload.
fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "(a panic without a message)".into()
    }
}

/// A worker thread that parses what it is sent, so that the runner can give up on a parser that
/// never returns.
fn spawn_worker(run: fn(&str) -> Verdict) -> (mpsc::Sender<Arc<str>>, mpsc::Receiver<Outcome>) {
    let (to_worker, inputs) = mpsc::channel::<Arc<str>>();
    let (to_runner, outcomes) = mpsc::channel::<Outcome>();
    std::thread::Builder::new()
        .name("fuzz-worker".into())
        .stack_size(8 << 20)
        .spawn(move || {
            FUZZING.with(|f| f.set(true));
            for input in inputs {
                let t = Instant::now();
                let r = std::panic::catch_unwind(AssertUnwindSafe(|| run(&input)));
                let dt = t.elapsed();
                let r = r.map_err(|p| {
                    let at = LAST_PANIC_AT.with(|a| std::mem::take(&mut *a.borrow_mut()));
                    format!("{} at {at}", panic_message(&*p))
                });
                if to_runner.send((r, dt)).is_err() {
                    break;
                }
            }
        })
        .expect("a fuzz worker thread starts");
    (to_worker, outcomes)
}

/// Checks one outcome, returning the finding if any and counting the verdict.
fn judge(outcome: Outcome, report: &mut Report) -> Option<FindingKind> {
    let (r, dt) = outcome;
    let mut finding = None;
    match r {
        Err(panic) => finding = Some(FindingKind::Panic(panic)),
        Ok(Verdict::Accepted { finite }) => {
            report.accepted += 1;
            if !finite {
                finding = Some(FindingKind::NotFinite);
            }
        }
        Ok(Verdict::Rejected { message }) => {
            report.rejected += 1;
            if message.trim().is_empty() {
                finding = Some(FindingKind::EmptyError);
            } else if message.contains('\n') || message.contains('\r') {
                finding = Some(FindingKind::MultiLineError(message));
            }
        }
    }
    if finding.is_none() && dt > HANG_LIMIT {
        finding = Some(FindingKind::Hang(dt));
    }
    finding
}

/// Fuzzes `target` from `seed` for `budget`: first its corpus as it is, then mutated and random
/// inputs. Panics are caught (and not printed); a parser that has not returned after
/// [`GIVE_UP_AFTER`] ends the run with a hang.
pub fn run(target: &Target, seed: u64, budget: Budget) -> Report {
    let _quiet = QuietPanics::new();
    let (to_worker, outcomes) = spawn_worker(target.run);
    let mut rng = FuzzRng::new(seed ^ fnv(target.name));
    let mut report = Report {
        target: target.name,
        inputs: 0,
        accepted: 0,
        rejected: 0,
        findings: Vec::new(),
        finding_count: 0,
        elapsed: Duration::ZERO,
    };
    let start = Instant::now();
    let more = |report: &Report| match budget {
        Budget::Inputs(n) => report.inputs < n,
        Budget::Seconds(s) => start.elapsed().as_secs_f64() < s,
    };
    while more(&report) {
        let i = report.inputs as usize;
        let input: Arc<str> = if i < target.corpus.len() {
            target.corpus[i].as_str().into()
        } else {
            next_input(&mut rng, &target.corpus).into()
        };
        report.inputs += 1;
        if to_worker.send(Arc::clone(&input)).is_err() {
            break;
        }
        let (mut finding, mut stuck) = match outcomes.recv_timeout(GIVE_UP_AFTER) {
            Ok(outcome) => (judge(outcome, &mut report), false),
            Err(_) => (Some(FindingKind::Hang(GIVE_UP_AFTER)), true),
        };
        // A slow input is timed once more: the parsers are deterministic, so a second slow run
        // is the parser, a fast one was the machine (another process, a page fault).
        if !stuck && matches!(finding, Some(FindingKind::Hang(_))) {
            let _ = to_worker.send(Arc::clone(&input));
            match outcomes.recv_timeout(GIVE_UP_AFTER) {
                Ok((_, dt)) if dt <= HANG_LIMIT => finding = None,
                Ok((_, dt)) => finding = Some(FindingKind::Hang(dt)),
                Err(_) => stuck = true,
            }
        }
        if let Some(kind) = finding {
            report.finding_count += 1;
            if report.findings.len() < MAX_KEPT {
                report.findings.push(Finding {
                    kind,
                    input: input.to_string(),
                });
            }
        }
        if stuck {
            break;
        }
    }
    report.elapsed = start.elapsed();
    report
}

/// FNV-1a of a name (to give each target its own stream from one seed).
fn fnv(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}
