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
// Randomness.

/// SplitMix64: the fuzzer's one random stream, so that a seed names a run exactly.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A stream from `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform integer in `0..n` (0 when `n` is 0).
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next_u64() % n as u64) as usize
        }
    }

    /// True with probability `num / den`.
    pub fn chance(&mut self, num: u64, den: u64) -> bool {
        self.next_u64() % den < num
    }

    /// A uniformly chosen element of a non-empty slice.
    pub fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

// ---------------------------------------------------------------------------------------------
// The mutator.

/// Tokens put in place of a number: the values parsers get wrong (non-finite, out of f32 or
/// integer range, signs, other types).
pub const INTERESTING_NUMBERS: &[&str] = &[
    "nan",
    "NaN",
    "+nan",
    "-nan",
    "inf",
    "-inf",
    "+inf",
    "Infinity",
    "1e309",
    "-1e309",
    "-1",
    "0",
    "-0",
    "0.0",
    "-0.0",
    "1e38",
    "3.4e38",
    "3.5e38",
    "-3.5e38",
    "1e-45",
    "1e-320",
    "1e18",
    "1e100",
    "0.5",
    "2",
    "255",
    "65536",
    "4294967295",
    "4294967296",
    "9223372036854775807",
    "-9223372036854775808",
    "9223372036854775808",
    "18446744073709551615",
    "18446744073709551616",
    "99999999999999999999999999999",
    "0x7f",
    "1_000",
    "1.",
    ".5",
    "1e",
    "\"\"",
    "\"1\"",
    "true",
    "null",
    "[]",
    "{}",
    "[1, 2]",
];

/// Strings put in place of a quoted string's contents: empty, escaped newlines and controls,
/// unicode, and names that are numbers.
pub const INTERESTING_STRINGS: &[&str] = &[
    "",
    " ",
    "nan",
    "inf",
    "a\\nb",
    "\\n",
    "\\u0000",
    "\\t",
    "é✓𝄞",
    "\u{202e}rtl",
    "model.",
    ".",
    "..",
    "model.nope",
    "model.hip_motor.nope",
    "schedule",
    "all",
    "none",
    "tsr,tsr",
    "tsr,,vsr",
    "random",
    "step",
    "cma",
    "-1",
    "1e309",
];

/// Characters a byte is set to: the structure of TOML, JSON and SPEC strings.
const STRUCTURE: &[u8] = b"[]{}=,:.+-@\"'#\n\r\t \\0123456789eE_xnaif";

/// Random inputs' alphabet.
const ALPHABET: &[u8] =
    b"abcdefghijklmnopqrstuvwxyz0123456789[]{}=,:.+-@\"'#\n\t \\_flatslopesteprandomroughbumps";

/// The byte ranges of the numbers in `s` (a digit run with its sign, point and exponent).
fn numbers(s: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < s.len() {
        if s[i].is_ascii_digit() {
            let mut start = i;
            if start > 0 && (s[start - 1] == b'-' || s[start - 1] == b'+') {
                start -= 1;
            }
            let mut end = i;
            while end < s.len()
                && (s[end].is_ascii_digit() || matches!(s[end], b'.' | b'e' | b'E' | b'_'))
            {
                end += 1;
                if end < s.len()
                    && matches!(s[end - 1], b'e' | b'E')
                    && matches!(s[end], b'-' | b'+')
                {
                    end += 1;
                }
            }
            out.push((start, end));
            i = end;
        } else {
            i += 1;
        }
    }
    out
}

/// The byte ranges of the contents of the double-quoted strings in `s` (no escapes followed).
fn strings(s: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut open = None;
    for (i, &b) in s.iter().enumerate() {
        if b == b'\n' {
            open = None;
        } else if b == b'"' {
            match open {
                None => open = Some(i + 1),
                Some(start) => {
                    out.push((start, i));
                    open = None;
                }
            }
        }
    }
    out
}

/// The byte ranges of the lines of `s`, each with its newline.
fn lines(s: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = 0;
    for (i, &b) in s.iter().enumerate() {
        if b == b'\n' {
            out.push((start, i + 1));
            start = i + 1;
        }
    }
    if start < s.len() {
        out.push((start, s.len()));
    }
    out
}

/// A random span `(start, end)` of `len` bytes, at most `max` long (empty when `len` is 0).
fn span(rng: &mut SplitMix64, len: usize, max: usize) -> (usize, usize) {
    let start = rng.below(len + 1);
    let n = rng.below(max.min(len - start) + 1);
    (start, start + n)
}

/// A random character that needs more than one byte in UTF-8, or a control character.
fn unicode(rng: &mut SplitMix64) -> char {
    const SOME: &[char] = &[
        'é', 'Δ', '✓', '𝄞', '\u{0}', '\u{7f}', '\u{85}', '\u{2028}', '\u{feff}', '\u{fffd}', 'ﬃ',
        'İ', 'ß',
    ];
    if rng.chance(1, 2) {
        *rng.pick(SOME)
    } else {
        char::from_u32(rng.below(0x11_0000) as u32).unwrap_or('\u{fffd}')
    }
}

/// One mutation of `s` (bytes; the result is made valid UTF-8 by the caller), drawing on
/// `others` for splices.
fn mutate_once(rng: &mut SplitMix64, s: &mut Vec<u8>, others: &[String]) {
    let len = s.len();
    match rng.below(16) {
        // Flip one bit.
        0 if len > 0 => {
            let i = rng.below(len);
            s[i] ^= 1 << rng.below(8);
        }
        // Set a byte to a structural character.
        1 if len > 0 => {
            let i = rng.below(len);
            s[i] = *rng.pick(STRUCTURE);
        }
        // Delete a span.
        2 => {
            let (a, b) = span(rng, len, 32);
            s.drain(a..b);
        }
        // Duplicate a span in place.
        3 => {
            let (a, b) = span(rng, len, 64);
            let piece = s[a..b].to_vec();
            let at = rng.below(s.len() + 1);
            s.splice(at..at, piece);
        }
        // Duplicate a line (a duplicate key, a repeated table header).
        4 => {
            let ls = lines(s);
            if !ls.is_empty() {
                let (a, b) = *rng.pick(&ls);
                let mut piece = s[a..b].to_vec();
                if piece.last() != Some(&b'\n') {
                    piece.insert(0, b'\n');
                }
                let (c, _) = *rng.pick(&ls);
                s.splice(c..c, piece);
            }
        }
        // Splice: a prefix of this input, then a suffix of another.
        5 if !others.is_empty() => {
            let o = rng.pick(others).as_bytes();
            let cut = rng.below(len + 1);
            let from = rng.below(o.len() + 1);
            s.truncate(cut);
            s.extend_from_slice(&o[from..]);
        }
        // A line of another input in place of one of this.
        6 if !others.is_empty() => {
            let o = rng.pick(others).as_bytes();
            let ol = lines(o);
            let ls = lines(s);
            if !ol.is_empty() && !ls.is_empty() {
                let (oa, ob) = *rng.pick(&ol);
                let (a, b) = *rng.pick(&ls);
                s.splice(a..b, o[oa..ob].iter().copied());
            }
        }
        // A number replaced by an interesting token.
        7 | 8 => {
            let ns = numbers(s);
            if ns.is_empty() {
                let at = rng.below(len + 1);
                s.splice(at..at, rng.pick(INTERESTING_NUMBERS).bytes());
            } else {
                let (a, b) = *rng.pick(&ns);
                s.splice(a..b, rng.pick(INTERESTING_NUMBERS).bytes());
            }
        }
        // A string's contents replaced by an interesting string.
        9 => {
            let ss = strings(s);
            if !ss.is_empty() {
                let (a, b) = *rng.pick(&ss);
                s.splice(a..b, rng.pick(INTERESTING_STRINGS).bytes());
            }
        }
        // Deeply nested brackets.
        10 => {
            let open: &[&str] = &["[", "{", "{\"a\":", "a = [", "[[", "{a="];
            let o = rng.pick(open);
            let depth = 1 + rng.below(5000);
            let at = rng.below(len + 1);
            let piece = o.repeat(depth);
            s.splice(at..at, piece.bytes());
        }
        // A very long line, or a very long number.
        11 => {
            let at = rng.below(len + 1);
            let n = 1 + rng.below(20_000);
            let c = *rng.pick(b"9a0 #\"-");
            s.splice(at..at, std::iter::repeat_n(c, n));
        }
        // A unicode or control character.
        12 => {
            let at = rng.below(len + 1);
            let mut buf = [0u8; 4];
            let c = unicode(rng).encode_utf8(&mut buf);
            s.splice(at..at, c.bytes());
        }
        // Truncate.
        13 => {
            s.truncate(rng.below(len + 1));
        }
        // Swap two lines.
        14 => {
            let ls = lines(s);
            if ls.len() >= 2 {
                let i = rng.below(ls.len());
                let j = rng.below(ls.len());
                let (i, j) = (i.min(j), i.max(j));
                if i != j {
                    let (a, b) = ls[i];
                    let (c, d) = ls[j];
                    let mut out = Vec::with_capacity(s.len());
                    out.extend_from_slice(&s[..a]);
                    out.extend_from_slice(&s[c..d]);
                    out.extend_from_slice(&s[b..c]);
                    out.extend_from_slice(&s[a..b]);
                    out.extend_from_slice(&s[d..]);
                    *s = out;
                }
            }
        }
        // Insert a structural character.
        _ => {
            let at = rng.below(len + 1);
            s.insert(at, *rng.pick(STRUCTURE));
        }
    }
}

/// A purely random short input (up to 64 bytes, mostly of the inputs' own alphabet).
pub fn random_input(rng: &mut SplitMix64) -> String {
    let n = rng.below(65);
    let mut s = String::with_capacity(n);
    for _ in 0..n {
        if rng.chance(1, 16) {
            s.push(unicode(rng));
        } else {
            s.push(*rng.pick(ALPHABET) as char);
        }
    }
    s
}

/// The next input from `corpus`: one in twelve purely random, the rest an entry with one to
/// six stacked mutations (the others spliced in), valid UTF-8, at most [`MAX_INPUT`] bytes.
pub fn next_input(rng: &mut SplitMix64, corpus: &[String]) -> String {
    if corpus.is_empty() || rng.chance(1, 12) {
        return random_input(rng);
    }
    let mut s = rng.pick(corpus).as_bytes().to_vec();
    let n = 1 + rng.below(6);
    for _ in 0..n {
        mutate_once(rng, &mut s, corpus);
        if s.len() > MAX_INPUT {
            s.truncate(MAX_INPUT);
        }
    }
    match String::from_utf8(s) {
        Ok(t) => t,
        Err(e) => String::from_utf8_lossy(e.as_bytes()).into_owned(),
    }
}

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
    let mut rng = SplitMix64::new(seed ^ fnv(target.name));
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

// ---------------------------------------------------------------------------------------------
// Finiteness checks of accepted values.

/// Whether every float in a TOML value is finite.
fn toml_finite(v: &toml::Value) -> bool {
    match v {
        toml::Value::Float(f) => f.is_finite(),
        toml::Value::Array(a) => a.iter().all(toml_finite),
        toml::Value::Table(t) => t.values().all(toml_finite),
        _ => true,
    }
}

/// Whether every number of the gain table (gains, padding, schedule) is finite.
pub fn gains_finite(g: &Gains) -> bool {
    bytemuck::cast_slice::<Gains, f32>(std::slice::from_ref(g))
        .iter()
        .all(|v| v.is_finite())
}

/// Whether every value of the model is finite (through its TOML form, which keeps NaN).
pub fn model_finite(m: &Model) -> bool {
    toml::Value::try_from(m).is_ok_and(|v| toml_finite(&v))
}

/// Whether every vertex and the goal of a profile are finite.
pub fn profile_finite(p: &Profile) -> bool {
    p.goal_x.is_finite()
        && p.vertices
            .iter()
            .all(|v| v.x.is_finite() && v.z.is_finite())
}

/// Whether a work batch is finite: its gains and model, and it reads back as itself from its
/// JSON (JSON writes NaN and infinity as null, which would not read back).
pub fn work_finite(w: &WorkBatch) -> bool {
    w.gains.iter().all(gains_finite)
        && model_finite(w.base_model())
        && w.duration_s.is_finite()
        && serde_json::to_string(w)
            .ok()
            .and_then(|t| serde_json::from_str::<WorkBatch>(&t).ok())
            .is_some_and(|back| back == *w)
}

/// Whether a run state is finite: its checkpoint text reads back as the same state (a NaN or an
/// infinity is written as null and does not), and its model and pending batch are finite.
pub fn state_finite(s: &RunState) -> bool {
    model_finite(s.config.model.model())
        && s.pending.as_ref().is_none_or(work_finite)
        && checkpoint::from_text(&checkpoint::to_text(s)).is_ok_and(|back| back == *s)
}

/// Whether every number of a campaign is finite: through its TOML form, which keeps NaN, or
/// where TOML cannot hold it (an integer over i64's range), by reading its JSON back as itself.
pub fn campaign_finite(c: &Campaign) -> bool {
    match toml::Value::try_from(c) {
        Ok(v) => toml_finite(&v),
        Err(_) => serde_json::to_string(c)
            .ok()
            .and_then(|t| serde_json::from_str::<Campaign>(&t).ok())
            .is_some_and(|back| back == *c),
    }
}

// ---------------------------------------------------------------------------------------------
// The parsers.

/// The repo's root (the tests crate's parent).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the tests crate sits in the workspace")
        .to_path_buf()
}

/// The text of every file in `dir` (relative to the repo root) whose name ends in `ext` and
/// passes `keep`, sorted by name.
fn files(dir: &str, ext: &str, keep: impl Fn(&str) -> bool) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(repo_root().join(dir)) else {
        return Vec::new();
    };
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.ends_with(ext) && keep(n))
        })
        .collect();
    paths.sort();
    paths
        .iter()
        .filter_map(|p| std::fs::read_to_string(p).ok())
        .collect()
}

/// The repo's gain tables (TOML): docs' tuned tables and the specialists'.
fn gain_files() -> Vec<String> {
    let mut v = files("docs", ".toml", |n| {
        !n.contains("model") && n != "book.toml"
    });
    v.extend(files("docs/specialists", ".toml", |_| true));
    v.push(toml::to_string(&Gains::default()).expect("gains serialise"));
    v.push(String::new());
    v
}

/// The repo's model files, the built-in models' TOML and a partial table.
fn model_files() -> Vec<String> {
    let mut v = files("docs", ".toml", |n| n.contains("model"));
    v.push(Model::default().to_toml_string());
    v.push(Model::before_ankle().to_toml_string());
    v.push("[knee_motor]\ndamping = 0.05\n\n[sim]\ndt = 0.0005\n".into());
    v.push(String::new());
    v
}

/// TOML text as JSON (the Python dict form); None when it does not parse.
fn toml_to_json(text: &str) -> Option<String> {
    let v: toml::Value = toml::from_str(text).ok()?;
    serde_json::to_string(&v).ok()
}

/// The terrain SPECs the docs and tests use.
pub const TERRAIN_SPECS: &[&str] = &[
    "flat",
    "slope:12",
    "slope:-20",
    "step:0.03",
    "step:-0.03",
    "drop:0.05",
    "bumps:0.03",
    "rough:7:0.02",
    "course",
    "random:7",
    "random:7:0.5",
    "random:0:1",
    "slope:12+step:0.03",
    "flat+bumps:0.02+drop:0.04",
];

/// The campaign files: the presets and the test fixture.
fn campaign_files() -> Vec<String> {
    let mut v = files("optimizer/src/presets", ".toml", |_| true);
    v.extend(files("optimizer/tests/fixtures", ".toml", |_| true));
    v.push(String::new());
    v
}

/// The tiny campaign (the checkpoint fixture's) the checkpoint and work-batch corpora come from.
fn tiny_campaign() -> Campaign {
    let text = std::fs::read_to_string(repo_root().join("optimizer/tests/fixtures/codesign.toml"))
        .expect("the checkpoint fixture's campaign is in the repo");
    Campaign::from_toml(&text).expect("the fixture campaign is valid")
}

/// A fresh run state of a campaign, with a fixed provenance.
fn fresh_state(c: Campaign) -> Result<RunState, optimizer::OptimizerError> {
    let provenance = optimizer::rundir::provenance(&c, "cpu", "fuzz");
    RunState::new(c, None, provenance)
}

/// The checkpoints: the fixtures, and the tiny campaign's fresh and asked states.
fn checkpoint_files() -> Vec<String> {
    let mut v = files("optimizer/tests/fixtures", ".json", |_| true);
    let mut s = fresh_state(tiny_campaign()).expect("the tiny campaign starts");
    v.push(checkpoint::to_text(&s));
    if s.ask().is_ok() {
        v.push(checkpoint::to_text(&s));
    }
    v
}

/// Work batches as JSON: the tiny campaign's first and the fixture checkpoint's pending one.
fn work_files() -> Vec<String> {
    let mut v = Vec::new();
    let mut s = fresh_state(tiny_campaign()).expect("the tiny campaign starts");
    if let Ok(Some(w)) = s.ask() {
        v.push(serde_json::to_string(&w).expect("a batch serialises"));
    }
    for text in files("optimizer/tests/fixtures", ".json", |_| true) {
        if let Some(w) = checkpoint::from_text(&text).ok().and_then(|s| s.pending) {
            v.push(serde_json::to_string(&w).expect("a batch serialises"));
        }
    }
    v
}

/// Model TOML as `--model FILE` reads it: the syntax check (which must be one line too), then
/// [`Model::from_toml_str`].
fn run_model_toml(text: &str) -> Verdict {
    if let Some(e) = engine::inputs::toml_syntax_error(text)
        && e.contains('\n')
    {
        return Verdict::rejected(e);
    }
    match Model::from_toml_str(text) {
        Ok(m) => Verdict::Accepted {
            finite: model_finite(&m),
        },
        Err(e) => Verdict::rejected(engine::inputs::field_message(&e)),
    }
}

/// A model from JSON, as Python's `model=` dict reads it.
fn run_model_json(text: &str) -> Verdict {
    match engine::inputs::model_from_json("model", text) {
        Ok(m) => Verdict::Accepted {
            finite: model_finite(&m),
        },
        Err(e) => Verdict::rejected(e),
    }
}

/// A gain table from TOML or JSON.
fn run_gains(text: &str, json: bool) -> Verdict {
    match Gains::parse(text, json) {
        Ok(g) => Verdict::Accepted {
            finite: gains_finite(&g),
        },
        Err(e) => Verdict::rejected(engine::inputs::field_message(&e)),
    }
}

/// A campaign file, then a run state made of it, then its first work batch (validation happens
/// in all three).
fn run_campaign(text: &str) -> Verdict {
    let c = match Campaign::from_toml(text) {
        Ok(c) => c,
        Err(e) => return Verdict::rejected(e),
    };
    let finite = campaign_finite(&c);
    let mut s = match fresh_state(c) {
        Ok(s) => s,
        Err(e) => return Verdict::rejected(e),
    };
    match s.ask() {
        Ok(w) => Verdict::Accepted {
            finite: finite && w.as_ref().is_none_or(work_finite),
        },
        Err(e) => Verdict::rejected(e),
    }
}

/// A terrain SPEC, as one profile and as a batch of three instances.
fn run_terrain_spec(text: &str) -> Verdict {
    let one = match Profile::from_spec(text) {
        Ok(p) => p,
        Err(e) => return Verdict::rejected(e),
    };
    match BatchTerrains::from_spec(text, 3) {
        Ok(b) => Verdict::Accepted {
            finite: profile_finite(&one) && b.profiles.iter().all(profile_finite),
        },
        Err(e) => Verdict::rejected(e),
    }
}

/// A terrain profile from JSON.
fn run_terrain_json(text: &str) -> Verdict {
    match Profile::from_json(text) {
        Ok(p) => Verdict::Accepted {
            finite: profile_finite(&p),
        },
        Err(e) => Verdict::rejected(e),
    }
}

/// A checkpoint's text.
fn run_checkpoint(text: &str) -> Verdict {
    match checkpoint::from_text(text) {
        Ok(s) => Verdict::Accepted {
            finite: state_finite(&s),
        },
        Err(e) => Verdict::rejected(e),
    }
}

/// `text` with its checkpoint checksum rewritten to match its state, so that mutations reach past
/// the checksum into the state's own checks (an edited checkpoint whose sum was fixed by hand).
pub fn resum_checkpoint(text: &str) -> String {
    let key = "\"checksum\":\"";
    let Some(at) = text.find(key).map(|i| i + key.len()) else {
        return text.to_string();
    };
    let Some(len) = text[at..].find('"') else {
        return text.to_string();
    };
    let Some(start) = text.find("\"state\":").map(|i| i + "\"state\":".len()) else {
        return text.to_string();
    };
    let Some(raw) = text
        .trim_end()
        .strip_suffix('}')
        .and_then(|t| t.get(start..))
    else {
        return text.to_string();
    };
    let sum = optimizer::scenario::fnv1a_hex(raw.as_bytes());
    format!("{}{sum}{}", &text[..at], &text[at + len..])
}

/// A checkpoint's text with its checksum made to match ([`resum_checkpoint`]).
fn run_checkpoint_state(text: &str) -> Verdict {
    run_checkpoint(&resum_checkpoint(text))
}

/// A work batch's JSON, as Python's `WorkBatch.from_json` reads it.
fn run_work_batch(text: &str) -> Verdict {
    match serde_json::from_str::<WorkBatch>(text) {
        Ok(w) => Verdict::Accepted {
            finite: work_finite(&w),
        },
        Err(e) => Verdict::rejected(format!(
            "work batch: not valid JSON: {}",
            engine::inputs::one_line(&e.to_string())
        )),
    }
}

/// A push `DV[@T]` as `--push` reads it, then checked against the built-in model over a 10 s
/// episode.
fn run_push(text: &str) -> Verdict {
    let spec = match engine::inputs::disturbances(None, None, Some(text), "--push") {
        Ok(s) => s,
        Err(e) => return Verdict::rejected(e),
    };
    if let Err(e) = spec.check(
        &Model::default(),
        10.0,
        ["--friction", "--payload", "--push"],
    ) {
        return Verdict::rejected(engine::inputs::field_message(&e));
    }
    let p = spec.push.expect("a push was given");
    Verdict::Accepted {
        finite: p.dv.is_finite() && p.at.is_none_or(f32::is_finite) && p.duration.is_finite(),
    }
}

/// A reflex list.
fn run_reflexes(text: &str) -> Verdict {
    match engine::inputs::reflexes("--reflexes", text) {
        Ok(bits) => Verdict::Accepted {
            finite: bits <= engine::controller::REFLEX_ALL,
        },
        Err(e) => Verdict::rejected(e),
    }
}

/// Every target, with its corpus read from the repo.
pub fn targets() -> Vec<Target> {
    let gains = gain_files();
    let gains_json: Vec<String> = gains.iter().filter_map(|t| toml_to_json(t)).collect();
    let models = model_files();
    let models_json: Vec<String> = models.iter().filter_map(|t| toml_to_json(t)).collect();
    let specs: Vec<String> = TERRAIN_SPECS.iter().map(|s| s.to_string()).collect();
    let profiles: Vec<String> = TERRAIN_SPECS
        .iter()
        .filter_map(|s| Profile::from_spec(s).ok().map(|p| p.to_json()))
        .collect();
    let checkpoints = checkpoint_files();
    vec![
        Target {
            name: "model-toml",
            corpus: models,
            run: run_model_toml,
        },
        Target {
            name: "model-json",
            corpus: models_json,
            run: run_model_json,
        },
        Target {
            name: "gains-toml",
            corpus: gains,
            run: |t| run_gains(t, false),
        },
        Target {
            name: "gains-json",
            corpus: gains_json,
            run: |t| run_gains(t, true),
        },
        Target {
            name: "campaign",
            corpus: campaign_files(),
            run: run_campaign,
        },
        Target {
            name: "terrain-spec",
            corpus: specs,
            run: run_terrain_spec,
        },
        Target {
            name: "terrain-json",
            corpus: profiles,
            run: run_terrain_json,
        },
        Target {
            name: "checkpoint",
            corpus: checkpoints.clone(),
            run: run_checkpoint,
        },
        Target {
            name: "checkpoint-state",
            corpus: checkpoints,
            run: run_checkpoint_state,
        },
        Target {
            name: "work-batch",
            corpus: work_files(),
            run: run_work_batch,
        },
        Target {
            name: "push",
            corpus: ["0.5", "-0.8@2.5", "1@0", "0", "-1.5@10", " 0.25 @ 3 "]
                .map(String::from)
                .to_vec(),
            run: run_push,
        },
        Target {
            name: "reflexes",
            corpus: [
                "none",
                "all",
                "tsr,vsr",
                "tsr,vsr,tr,er,fr",
                "",
                "tr",
                " er , fr ",
            ]
            .map(String::from)
            .to_vec(),
            run: run_reflexes,
        },
    ]
}

/// The target named `name`.
pub fn target(name: &str) -> Option<Target> {
    targets().into_iter().find(|t| t.name == name)
}
