//! The fuzzer's randomness and its mutator: a seeded stream, and the edits that turn one corpus
//! entry into the next input.

use super::MAX_INPUT;

// ---------------------------------------------------------------------------------------------
// Randomness.

/// The fuzzer's one random stream, so that a seed names a run exactly: the engine's SplitMix64
/// (`engine::starts`), with the draws a mutator needs.
#[derive(Clone, Debug)]
pub struct FuzzRng(engine::starts::SplitMix64);

impl FuzzRng {
    /// A stream from `seed`.
    pub fn new(seed: u64) -> Self {
        Self(engine::starts::SplitMix64::new(seed))
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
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
fn span(rng: &mut FuzzRng, len: usize, max: usize) -> (usize, usize) {
    let start = rng.below(len + 1);
    let n = rng.below(max.min(len - start) + 1);
    (start, start + n)
}

/// A random character that needs more than one byte in UTF-8, or a control character.
fn unicode(rng: &mut FuzzRng) -> char {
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
fn mutate_once(rng: &mut FuzzRng, s: &mut Vec<u8>, others: &[String]) {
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
pub fn random_input(rng: &mut FuzzRng) -> String {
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
pub fn next_input(rng: &mut FuzzRng, corpus: &[String]) -> String {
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
