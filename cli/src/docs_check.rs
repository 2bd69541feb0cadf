//! `quadcpg docs check`: what a Markdown page promises, held against the files and the CLI.
//!
//! - **Links**: every relative link `[text](path)`, image `![alt](path)`, reference definition
//!   `[label]: path` and HTML `<img src>` / `<a href>` names an existing file or directory,
//!   relative to the page's own directory (a symlinked page: the link's directory, not its
//!   target's). `#anchor` and `?query` are cut off; URLs (`http:`, `mailto:`, any scheme) and
//!   pure anchors are not checked. Links in code (fenced and indented blocks, inline spans) and
//!   in HTML comments are not links. The page is parsed by `pulldown-cmark`, the parser mdBook
//!   renders it with.
//! - **Commands**: every `quadcpg …` command line parses as the binary would parse it: in a fenced
//!   block whose info is `sh`, `bash`, `shell`, `console` (there only lines after a `$ ` prompt),
//!   `text` or nothing, and in inline code spans. A line may start with a `$ ` prompt and
//!   `NAME=value` assignments; `target/release/quadcpg`, `target/debug/quadcpg` (with or without
//!   `./`) and `cargo run [--release] [-p|--bin quadcpg] -- ` stand for `quadcpg`. `\`
//!   continuations are joined; words are split with shell quoting and end at an unquoted `|`,
//!   `>`, `<`, `&`, `;` or a word starting `#`. `--help` and `--version` parse. An inline span,
//!   or a line of a `text` block, that holds a placeholder (an all-caps word of 2+ letters such as
//!   `FILE`, a lone capital such as `N`, `[OPTIONAL]`, `…`, `...`, `<`, `>` or `|`) is a
//!   synopsis, not a command, and is not checked. An inline span may also be a mention that
//!   leaves out required arguments (`quadcpg optimize`, `quadcpg evaluate --json`); every flag
//!   and value it does give must parse. A shell block's line must parse whole.
//! - **Campaigns**: every fenced block whose info is exactly `toml` loads as a campaign, else as a
//!   gain table (`--gains`), else as a model (`--model`); if none, the campaign's error is the
//!   problem, at the line of the field it names.

use std::path::{Path, PathBuf};

use clap::Parser;
use clap::error::ErrorKind;

use crate::args::Cli;
use crate::error::clap_message;

/// One thing wrong on a page.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Problem {
    /// 1-based line.
    pub line: usize,
    /// What was wrong, on one line.
    pub message: String,
}

/// What was checked.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    /// Relative links resolved.
    pub links: usize,
    /// Command lines parsed.
    pub commands: usize,
    /// ```toml blocks loaded.
    pub campaigns: usize,
}

impl Counts {
    /// Adds `other`'s counts.
    pub fn add(&mut self, other: Counts) {
        self.links += other.links;
        self.commands += other.commands;
        self.campaigns += other.campaigns;
    }
}

/// A page's problems and counts.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Report {
    /// In line order.
    pub problems: Vec<Problem>,
    /// What was checked.
    pub counts: Counts,
}

impl Report {
    fn problem(&mut self, line: usize, message: impl Into<String>) {
        self.problems.push(Problem {
            line,
            message: message.into(),
        });
    }
}

/// A fenced code block.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
struct Fence {
    /// The info string's first word, lower case (`sh`, `toml`; empty for none).
    lang: String,
    /// The whole info string, trimmed.
    info: String,
    /// The line of the opening fence.
    open_line: usize,
    /// The content lines with their line numbers, the fence's indentation removed.
    lines: Vec<(usize, String)>,
}

/// What a page holds, as pulldown-cmark parses it: its fenced code blocks, its inline code
/// spans and its link destinations, each with its line. Indented code blocks are code (neither
/// commands nor links); HTML comments are not links.
#[derive(Debug, Default, PartialEq, Eq)]
struct Page {
    fences: Vec<Fence>,
    spans: Vec<(usize, String)>,
    links: Vec<(usize, String)>,
}

/// Parses `text` (CommonMark with tables, footnotes and strikethrough, as mdBook renders it).
fn parse_page(text: &str) -> Page {
    use pulldown_cmark::{CodeBlockKind, Event, LinkType, Options, Parser, Tag, TagEnd};
    let starts = line_starts(text);
    let line = |at: usize| line_at(&starts, at);
    let options =
        Options::ENABLE_TABLES | Options::ENABLE_FOOTNOTES | Options::ENABLE_STRIKETHROUGH;
    let parser = Parser::new_ext(text, options);
    let mut page = Page::default();
    // Reference definitions, `[label]: destination`, at their own line (a link that uses one
    // is checked there, once).
    for (_, def) in parser.reference_definitions().iter() {
        page.links
            .push((line(def.span.start), def.dest.to_string()));
    }
    // The fenced block being read: the block and its text so far.
    let mut open: Option<(Fence, String)> = None;
    let mut in_indented = false;
    for (event, range) in parser.into_offset_iter() {
        match event {
            Event::Start(Tag::CodeBlock(CodeBlockKind::Fenced(info))) => {
                let info = info.trim().to_string();
                let lang = info
                    .split(|c: char| c.is_whitespace() || c == ',' || c == '{')
                    .next()
                    .unwrap_or("")
                    .to_lowercase();
                let fence = Fence {
                    lang,
                    info,
                    open_line: line(range.start),
                    lines: Vec::new(),
                };
                open = Some((fence, String::new()));
            }
            Event::Start(Tag::CodeBlock(CodeBlockKind::Indented)) => in_indented = true,
            Event::Text(t) if open.is_some() => {
                if let Some((_, body)) = &mut open {
                    body.push_str(&t);
                }
            }
            Event::End(TagEnd::CodeBlock) => {
                in_indented = false;
                if let Some((mut fence, body)) = open.take() {
                    let first = fence.open_line + 1;
                    fence.lines = body
                        .lines()
                        .enumerate()
                        .map(|(k, l)| (first + k, l.to_string()))
                        .collect();
                    page.fences.push(fence);
                }
            }
            Event::Code(c) if !in_indented => {
                page.spans.push((line(range.start), c.trim().to_string()));
            }
            Event::Start(Tag::Link {
                link_type,
                dest_url,
                ..
            })
            | Event::Start(Tag::Image {
                link_type,
                dest_url,
                ..
            }) if matches!(link_type, LinkType::Inline) => {
                // The destination's own line: a link's text may span lines before it.
                let at = text[range.clone()]
                    .rfind("](")
                    .map_or(range.start, |k| range.start + k);
                page.links.push((line(at), dest_url.to_string()));
            }
            Event::Html(h) | Event::InlineHtml(h) => {
                for (k, dest) in html_links(&h) {
                    page.links.push((line(range.start + k), dest));
                }
            }
            _ => {}
        }
    }
    page.links.sort_by_key(|l| l.0);
    page
}

/// Where each line starts in `text`, for [`line_at`].
fn line_starts(text: &str) -> Vec<usize> {
    std::iter::once(0)
        .chain(text.match_indices('\n').map(|(i, _)| i + 1))
        .collect()
}

/// The 1-based line of byte `at`.
fn line_at(starts: &[usize], at: usize) -> usize {
    starts.partition_point(|&s| s <= at)
}

/// The `src` of `<img>` and the `href` of `<a>` tags in an HTML fragment, with their byte offsets
/// (HTML comments skipped).
fn html_links(html: &str) -> Vec<(usize, String)> {
    let lower = html.to_ascii_lowercase();
    let mut out = Vec::new();
    let mut at = 0;
    while at < lower.len() {
        if lower[at..].starts_with("<!--") {
            at = lower[at + 4..]
                .find("-->")
                .map_or(lower.len(), |e| at + 4 + e + 3);
            continue;
        }
        let tag = ["<img", "<a "]
            .into_iter()
            .find(|t| lower[at..].starts_with(t));
        let Some(tag) = tag else {
            at += lower[at..].chars().next().map_or(1, char::len_utf8);
            continue;
        };
        let end = lower[at..].find('>').map_or(lower.len(), |e| at + e);
        let inside = &lower[at + tag.len()..end];
        for attr in ["src=", "href="] {
            let mut search = 0;
            while let Some(p) = inside[search..].find(attr) {
                let a = search + p;
                search = a + attr.len();
                if a > 0 && !inside.as_bytes()[a - 1].is_ascii_whitespace() {
                    continue;
                }
                let v = at + tag.len() + a + attr.len();
                let raw = &html[v..end];
                let value = match raw.chars().next() {
                    Some(q @ ('"' | '\'')) => raw[1..].split(q).next().unwrap_or(""),
                    _ => raw.split_whitespace().next().unwrap_or(""),
                };
                out.push((v, value.to_string()));
            }
        }
        at = end;
    }
    out
}

/// Whether `dest` is checked as a path: not empty, not a pure anchor, not a URL.
fn is_relative_link(dest: &str) -> bool {
    if dest.is_empty() || dest.starts_with('#') || dest.starts_with("//") {
        return false;
    }
    // A scheme: letters, digits, `+`, `-`, `.`, then `:` (http:, https:, mailto:, data:, ...).
    let scheme_end = dest.find(':');
    !scheme_end.is_some_and(|e| {
        e > 0
            && dest[..e].starts_with(|c: char| c.is_ascii_alphabetic())
            && dest[..e]
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.'))
    })
}

/// `%XX` escapes decoded (a bad escape is kept as written).
pub(crate) fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let escape = (b[i] == b'%')
            .then(|| s.get(i + 1..i + 3))
            .flatten()
            .and_then(|hex| u8::from_str_radix(hex, 16).ok());
        if let Some(v) = escape {
            out.push(v);
            i += 3;
            continue;
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// The file a relative link names, from the page's directory.
fn link_target(dir: &Path, dest: &str) -> PathBuf {
    let cut = dest.find(['#', '?']).unwrap_or(dest.len());
    dir.join(percent_decode(&dest[..cut]))
}

/// `s` split into words as a POSIX shell would (single and double quotes, backslash), up to the
/// first unquoted `|`, `;`, `&`, `<`, `>` (with a `2>`'s digit) or a word starting `#`.
/// Hand-written, not the `shell-words` crate: that crate splits words but reads `|`, `>` and
/// `;` as ordinary characters, so finding where the command ends would still need this scan of
/// the quotes.
pub fn shell_words(s: &str) -> Vec<String> {
    let mut words = Vec::new();
    let mut cur = String::new();
    let mut in_word = false;
    let mut chars = s.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\'' => {
                in_word = true;
                for c in chars.by_ref() {
                    if c == '\'' {
                        break;
                    }
                    cur.push(c);
                }
            }
            '"' => {
                in_word = true;
                while let Some(c) = chars.next() {
                    match c {
                        '"' => break,
                        '\\' if matches!(chars.peek(), Some('"' | '\\' | '$' | '`')) => {
                            cur.push(chars.next().expect("peeked"));
                        }
                        _ => cur.push(c),
                    }
                }
            }
            '\\' => {
                in_word = true;
                if let Some(n) = chars.next() {
                    cur.push(n);
                }
            }
            '#' if !in_word => break,
            '|' | ';' | '&' | '<' | '>' => {
                if matches!(c, '<' | '>') && in_word && (cur == "1" || cur == "2") {
                    in_word = false;
                }
                break;
            }
            c if c.is_whitespace() => {
                if in_word {
                    words.push(std::mem::take(&mut cur));
                    in_word = false;
                }
            }
            _ => {
                in_word = true;
                cur.push(c);
            }
        }
    }
    if in_word {
        words.push(cur);
    }
    words
}

/// `NAME=value`: an environment assignment before a command.
fn is_assignment(word: &str) -> bool {
    word.split_once('=').is_some_and(|(name, _)| {
        name.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
            && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
    })
}

/// The words that run the quadcpg binary, as its arguments (`quadcpg` first); `None` when the
/// words run something else or the binary with no arguments.
pub fn quadcpg_args(words: &[String]) -> Option<Vec<String>> {
    let start = words.iter().take_while(|w| is_assignment(w)).count();
    let w = &words[start..];
    let rest: &[String] = match w.first().map(String::as_str)? {
        "quadcpg"
        | "target/release/quadcpg"
        | "./target/release/quadcpg"
        | "target/debug/quadcpg"
        | "./target/debug/quadcpg" => &w[1..],
        "cargo" if w.get(1).is_some_and(|s| s == "run") => {
            let dashes = w.iter().position(|s| s == "--")?;
            let cargo = &w[2..dashes];
            for (i, a) in cargo.iter().enumerate() {
                let named = match a.as_str() {
                    "-p" | "--package" | "--bin" => cargo.get(i + 1).map(String::as_str),
                    _ => a
                        .strip_prefix("--package=")
                        .or_else(|| a.strip_prefix("--bin="))
                        .or_else(|| a.strip_prefix("-p").filter(|s| !s.is_empty())),
                };
                if named.is_some_and(|n| n != "quadcpg") || a == "--example" {
                    return None;
                }
            }
            &w[dashes + 1..]
        }
        _ => return None,
    };
    if rest.is_empty() {
        return None;
    }
    Some(
        std::iter::once("quadcpg".to_string())
            .chain(rest.iter().cloned())
            .collect(),
    )
}

/// Whether a command's text holds a placeholder: a synopsis (`quadcpg export RUN_DIR`), not a
/// command to run.
fn has_placeholder(text: &str, args: &[String]) -> bool {
    if text.contains('…') || text.contains("...") || text.contains(['<', '>', '|']) {
        return true;
    }
    args.iter().skip(1).any(|w| {
        (w.len() == 1 && w.chars().all(|c| c.is_ascii_uppercase()))
            || (w.starts_with('[') && w.ends_with(']'))
            || w.split(|c: char| !c.is_ascii_alphabetic())
                .any(|run| run.len() >= 2 && run.chars().all(|c| c.is_ascii_uppercase()))
    })
}

/// How strictly a command line is held.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Strictness {
    /// A command to run (a shell block's line): it must parse whole.
    Run,
    /// A line of a `text` block: a placeholder makes it a synopsis, not checked.
    Synopsis,
    /// An inline span in prose: a synopsis, or a mention (`quadcpg optimize`, `quadcpg evaluate
    /// --json`) that may leave out required arguments; what it gives must still parse.
    Mention,
}

/// Whether `args` parse as the command line would parse them; the error is clap's, on one line.
/// `partial`: required arguments (and a subcommand) may be missing. clap checks those only once
/// every given argument has parsed, so a partial command is still held to every flag and value
/// it names.
pub fn parse_command(args: &[String], partial: bool) -> Result<(), String> {
    match Cli::try_parse_from(args) {
        Ok(_) => Ok(()),
        Err(e) => match e.kind() {
            ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => Ok(()),
            ErrorKind::MissingRequiredArgument
            | ErrorKind::MissingSubcommand
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
                if partial =>
            {
                Ok(())
            }
            ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
                Err("a command is missing (clap would print the help)".to_string())
            }
            _ => Err(clap_message(&e)),
        },
    }
}

/// Checks one command-line text (from `line`).
fn check_command(report: &mut Report, line: usize, text: &str, strictness: Strictness) {
    let Some(args) = quadcpg_args(&shell_words(text)) else {
        return;
    };
    if strictness != Strictness::Run && has_placeholder(text, &args) {
        return;
    }
    report.counts.commands += 1;
    if let Err(m) = parse_command(&args, strictness == Strictness::Mention) {
        report.problem(line, format!("`{}`: {m}", args.join(" ")));
    }
}

/// The info words of fenced blocks whose lines are checked as commands.
const SHELL_LANGS: &[&str] = &["sh", "bash", "shell", "console", "text", ""];

/// Checks a shell-like fenced block's command lines.
fn check_shell_block(report: &mut Report, fence: &Fence) {
    let console = fence.lang == "console";
    let text_block = fence.lang == "text";
    let mut i = 0;
    while i < fence.lines.len() {
        let (n, ref first) = fence.lines[i];
        let mut joined = first.clone();
        while joined.ends_with('\\') && i + 1 < fence.lines.len() {
            joined.pop();
            joined.push(' ');
            i += 1;
            joined.push_str(&fence.lines[i].1);
        }
        i += 1;
        let t = joined.trim_start();
        let (t, prompted) = match t.strip_prefix("$ ") {
            Some(r) => (r, true),
            None => (t, false),
        };
        if console && !prompted {
            continue;
        }
        let strictness = if text_block {
            Strictness::Synopsis
        } else {
            Strictness::Run
        };
        check_command(report, n, t, strictness);
    }
}

/// The key of a TOML line (its last dotted part, unquoted), if it is `key = value`.
fn toml_key(line: &str) -> Option<&str> {
    let (key, _) = line.split_once('=')?;
    let key = key.trim();
    let last = key
        .rsplit('.')
        .next()?
        .trim()
        .trim_matches(|c| c == '"' || c == '\'');
    (!last.is_empty() && !key.starts_with('[')).then_some(last)
}

/// Checks a ```toml block: a campaign, a gain table or a model.
fn check_toml_block(report: &mut Report, fence: &Fence) {
    let mut text: String = fence.lines.iter().map(|(_, l)| format!("{l}\n")).collect();
    if text.is_empty() {
        text.push('\n');
    }
    report.counts.campaigns += 1;
    let e = match optimizer::campaign::Campaign::from_toml(&text) {
        Ok(_) => return,
        Err(e) => e,
    };
    if engine::Gains::parse(&text, false).is_ok() || engine::Model::from_toml_str(&text).is_ok() {
        return;
    }
    // The line of the field the error names: a syntax error's line, an unknown field's key, the
    // field's last part, or the block's first line.
    let in_block = |k: usize| fence.lines.get(k.wrapping_sub(1)).map(|l| l.0);
    let syntax = e
        .field
        .strip_prefix("line ")
        .and_then(|n| n.parse::<usize>().ok())
        .and_then(in_block);
    let key = e
        .message
        .split_once("unknown field `")
        .and_then(|(_, r)| r.split_once('`'))
        .map(|(k, _)| k.to_string())
        .or_else(|| {
            let last = e.field.rsplit('.').next().unwrap_or("");
            Some(last.split('[').next().unwrap_or("").to_string())
        })
        .filter(|k| !k.is_empty());
    let at_key = key.and_then(|k| {
        fence
            .lines
            .iter()
            .find(|(_, l)| toml_key(l) == Some(k.as_str()))
            .map(|l| l.0)
    });
    let line = syntax.or(at_key).unwrap_or(fence.open_line);
    report.problem(
        line,
        format!("toml block: not a campaign, gain table or model; as a campaign: {e}"),
    );
}

/// Checks the Markdown `text` of the page at `path`.
pub fn check_markdown(path: &Path, text: &str) -> Report {
    let mut report = Report::default();
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let page = parse_page(text);
    for (line, dest) in &page.links {
        let dest = dest.trim();
        if !is_relative_link(dest) {
            continue;
        }
        report.counts.links += 1;
        let target = link_target(&dir, dest);
        if !target.exists() {
            report.problem(
                *line,
                format!("dead link {dest}: {} does not exist", target.display()),
            );
        }
    }
    for (line, span) in &page.spans {
        let t = span.strip_prefix("$ ").unwrap_or(span);
        check_command(&mut report, *line, t, Strictness::Mention);
    }
    for fence in &page.fences {
        if SHELL_LANGS.contains(&fence.lang.as_str()) {
            check_shell_block(&mut report, fence);
        } else if fence.info == "toml" {
            check_toml_block(&mut report, fence);
        }
    }
    report.problems.sort_by_key(|p| p.line);
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    fn words(s: &str) -> Vec<String> {
        shell_words(s)
    }

    #[test]
    fn shell_words_follow_quoting_and_stop_at_operators() {
        assert_eq!(
            words("a 'b c' \"d \\\" e\" f\\ g"),
            ["a", "b c", "d \" e", "f g"]
        );
        assert_eq!(
            words("quadcpg model --mjcf > x.xml"),
            ["quadcpg", "model", "--mjcf"]
        );
        assert_eq!(
            words("quadcpg cpg --json | jq ."),
            ["quadcpg", "cpg", "--json"]
        );
        assert_eq!(words("quadcpg cpg 2>/dev/null"), ["quadcpg", "cpg"]);
        assert_eq!(words("quadcpg cpg && echo"), ["quadcpg", "cpg"]);
        assert_eq!(words("quadcpg cpg # comment"), ["quadcpg", "cpg"]);
        assert_eq!(words("quadcpg a#b"), ["quadcpg", "a#b"]);
        assert_eq!(words("quadcpg cpg; ls"), ["quadcpg", "cpg"]);
    }

    #[test]
    fn the_binary_is_recognised_in_its_spellings() {
        let args = |s: &str| quadcpg_args(&words(s));
        let cpg = Some(vec!["quadcpg".to_string(), "cpg".to_string()]);
        assert_eq!(args("quadcpg cpg"), cpg);
        assert_eq!(args("QUADCPG_SIMD=avx2 target/release/quadcpg cpg"), cpg);
        assert_eq!(args("./target/debug/quadcpg cpg"), cpg);
        assert_eq!(args("cargo run --release -- cpg"), cpg);
        assert_eq!(args("cargo run --release -p quadcpg -- cpg"), cpg);
        assert_eq!(args("cargo run --release --bin quadcpg -- cpg"), cpg);
        assert_eq!(args("cargo run --release -p other -- cpg"), None);
        assert_eq!(args("cargo run --release"), None);
        assert_eq!(args("quadcpg"), None);
        assert_eq!(args("python3 quadcpg cpg"), None);
    }

    #[test]
    fn placeholders_make_a_synopsis() {
        let p = |s: &str| has_placeholder(s, &quadcpg_args(&words(s)).unwrap());
        assert!(p("quadcpg export RUN_DIR"));
        assert!(p("quadcpg experiment NAME --starts N"));
        assert!(p("quadcpg optimize --threads T"));
        assert!(p("quadcpg optimize CAMPAIGN.toml --out run1"));
        assert!(p("quadcpg optimize [--resume] --out run1"));
        assert!(p("quadcpg export run1 --format toml|json"));
        assert!(p("quadcpg simulate …"));
        assert!(!p("quadcpg simulate --terrain step:0.03 --duration 1"));
    }

    #[test]
    fn a_mention_may_leave_out_required_arguments_but_not_misspell_a_flag() {
        let v = |s: &str| words(s);
        assert_eq!(parse_command(&v("quadcpg optimize"), true), Ok(()));
        assert_eq!(parse_command(&v("quadcpg evaluate --json"), true), Ok(()));
        assert!(parse_command(&v("quadcpg optimize"), false).is_err());
        let e = parse_command(&v("quadcpg optimize --threds 1"), true).unwrap_err();
        assert!(e.contains("--threds"), "{e}");
        assert!(!e.contains('\n'), "{e}");
        assert!(parse_command(&v("quadcpg evaluate --episodes x"), true).is_err());
        assert!(parse_command(&v("quadcpg nosuch"), true).is_err());
        assert_eq!(parse_command(&v("quadcpg simulate --help"), false), Ok(()));
        assert_eq!(parse_command(&v("quadcpg --version"), false), Ok(()));
    }

    #[test]
    fn code_spans_may_span_lines_and_hide_their_links() {
        let page =
            parse_page("a `quadcpg cpg\n--json` b [x](y.md)\n\n`[z](w.md)` <!-- [c](d) -->\n");
        assert_eq!(page.spans[0], (1, "quadcpg cpg --json".to_string()));
        assert_eq!(page.spans[1], (4, "[z](w.md)".to_string()));
        assert_eq!(page.links, [(2, "y.md".to_string())]);
        let page = parse_page("`a\n\nb`");
        assert!(page.spans.is_empty(), "a span ends at its paragraph");
        let page = parse_page("text\n\n    [i](indented.md) `quadcpg nosuch`\n");
        assert!(
            page.links.is_empty() && page.spans.is_empty(),
            "indented code is code"
        );
    }

    #[test]
    fn links_of_every_form_are_found() {
        let text = "[a](one.md#x) ![b](<two words.svg> \"t\") [c](http://x) [d](#y) [e][ref]\n\n\
                    [ref]: three.md\n\n<img src=\"four.png\" alt=\"\"> <a href='five.md'>f</a>\n";
        let found: Vec<String> = parse_page(text).links.into_iter().map(|(_, d)| d).collect();
        assert_eq!(
            found,
            [
                "one.md#x",
                "two words.svg",
                "http://x",
                "#y",
                "three.md",
                "four.png",
                "five.md"
            ]
        );
        let relative: Vec<&String> = found.iter().filter(|d| is_relative_link(d)).collect();
        assert_eq!(relative.len(), 5);
        assert!(!is_relative_link("mailto:a@b"));
        assert_eq!(percent_decode("a%20b%zz"), "a b%zz");
    }

    #[test]
    fn fences_are_split_from_the_prose() {
        let page =
            parse_page("a\n```sh\nquadcpg cpg\n```\n  ~~~toml x\n  k = 1\n  ~~~\nb [l](m.md)\n");
        let fences = &page.fences;
        assert_eq!(fences.len(), 2);
        assert_eq!(fences[0].lang, "sh");
        assert_eq!(fences[0].open_line, 2);
        assert_eq!(fences[0].lines, [(3, "quadcpg cpg".to_string())]);
        assert_eq!(fences[1].lang, "toml");
        assert_eq!(fences[1].info, "toml x");
        assert_eq!(fences[1].lines, [(6, "k = 1".to_string())]);
        assert_eq!(page.links, [(8, "m.md".to_string())]);
    }
}
