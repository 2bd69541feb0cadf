//! The book against the binary: its generated reference pages are what `quadcpg docs` prints, and
//! every link, `quadcpg` command and campaign block in the README and the book checks (`quadcpg
//! docs check`); the check itself catches a dead link, a misspelt flag and a bad campaign field.

use std::path::{Path, PathBuf};

mod common;
use common::{quadcpg_in, stderr, stdout};

/// The repository's root.
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("cli/ is in the workspace")
        .to_path_buf()
}

/// A fresh scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("docs-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Asserts that docs/src/`page` is what `quadcpg docs ACTION` prints.
fn assert_generated(action: &str, page: &str) {
    let o = quadcpg_in(&root(), &["docs", action]);
    assert!(o.status.success(), "quadcpg docs {action}: {}", stderr(&o));
    let want = stdout(&o);
    let path = root().join("docs/src").join(page);
    let have = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("docs/src/{page}: {e}; run scripts/reference.sh to write it"));
    if have != want {
        let line = have
            .lines()
            .zip(want.lines())
            .position(|(a, b)| a != b)
            .map_or_else(
                || have.lines().count().min(want.lines().count()) + 1,
                |i| i + 1,
            );
        panic!(
            "docs/src/{page} is not what `quadcpg docs {action}` prints (first difference at line \
             {line}): run scripts/reference.sh to regenerate it"
        );
    }
}

#[test]
fn the_cli_reference_in_the_book_is_the_generated_one() {
    assert_generated("cli", "cli.md");
}

#[test]
fn the_campaign_reference_in_the_book_is_the_generated_one() {
    assert_generated("campaign", "campaign-files.md");
}

#[test]
fn the_cli_reference_has_a_section_for_every_command_in_the_help() {
    let help = stdout(&quadcpg_in(&root(), &["--help"]));
    let commands: Vec<&str> = help
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .filter_map(|l| l.split_whitespace().next())
        .filter(|&c| c != "help")
        .collect();
    assert!(commands.len() >= 9, "{help}");
    let o = quadcpg_in(&root(), &["docs", "cli"]);
    let md = stdout(&o);
    for c in &commands {
        assert!(
            md.contains(&format!("\n## quadcpg {c}\n\n```text\n")),
            "no section for {c}"
        );
    }
    assert_eq!(md.matches("\n## ").count(), commands.len());
    assert!(!help.contains(" docs "), "docs is hidden: {help}");
}

/// Every page of the book is a chapter of its `SUMMARY.md`, and the chapters the issue names
/// are there.
#[test]
fn every_page_of_the_book_is_in_its_summary() {
    let src = root().join("docs/src");
    let summary = std::fs::read_to_string(src.join("SUMMARY.md")).unwrap();
    let mut pages = Vec::new();
    markdown_under(&src, &mut pages);
    for page in pages {
        let rel = page
            .strip_prefix(&src)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        if rel == "SUMMARY.md" {
            continue;
        }
        assert!(
            summary.contains(&format!("]({rel})")),
            "docs/src/{rel} is not in SUMMARY.md"
        );
    }
    for chapter in [
        "getting-started.md",
        "cli.md",
        "campaign-files.md",
        "python.md",
        "model.md",
        "paper.md",
        "optimisation.md",
        "performance.md",
        "architecture.md",
        "status.md",
    ] {
        assert!(summary.contains(&format!("]({chapter})")), "{chapter}");
    }
}

/// The README is one screenful of decisions (issue 25): at most 320 lines, none over 120
/// characters, and "Which gains should I use?" within its first 80 lines; the book is linked.
#[test]
fn the_readme_is_short_its_lines_fit_and_it_answers_which_gains_early() {
    let text = std::fs::read_to_string(root().join("README.md")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines.len() <= 320, "README.md has {} lines", lines.len());
    for (i, l) in lines.iter().enumerate() {
        let n = l.chars().count();
        assert!(n <= 120, "README.md:{}: {n} characters", i + 1);
    }
    let at = lines
        .iter()
        .position(|l| l.starts_with('#') && l.contains("Which gains should I use?"))
        .expect("a \"Which gains should I use?\" section");
    assert!(
        at < 80,
        "\"Which gains should I use?\" is at line {}",
        at + 1
    );
    assert!(
        text.contains("(docs/src/SUMMARY.md)"),
        "the README links the book's contents"
    );
}

/// Every `*.md` under `dir`, recursively, sorted.
fn markdown_under(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    for p in paths {
        if p.is_dir() {
            markdown_under(&p, out);
        } else if p.extension().is_some_and(|e| e == "md") {
            out.push(p);
        }
    }
}

#[test]
fn every_link_command_and_campaign_in_the_readme_and_the_book_checks() {
    let root = root();
    let mut files: Vec<PathBuf> = ["README.md", "python/README.md"]
        .iter()
        .map(|f| root.join(f))
        .filter(|p| p.exists())
        .collect();
    markdown_under(&root.join("docs/src"), &mut files);
    let args: Vec<String> = files
        .iter()
        .map(|p| {
            p.strip_prefix(&root)
                .unwrap_or(p)
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    let mut all = vec!["docs", "check"];
    all.extend(args.iter().map(String::as_str));
    let o = quadcpg_in(&root, &all);
    assert!(
        o.status.success(),
        "quadcpg docs check {}:\n{}",
        args.join(" "),
        stderr(&o)
    );
    assert!(stdout(&o).starts_with(&format!("checked {} files: ", files.len())));
}

/// A page with one of each thing the check checks, all good: a link to a sibling file, an image,
/// an HTML image, a command in a shell block, a command in prose and a campaign block.
const GOOD_PAGE: &str = "# A page

See [the other page](other.md#a-heading) and ![a figure](fig.svg), or
<img src=\"fig.svg\" alt=\"the same figure\">. [Away](https://example.invalid/x) and
[here](#a-page) are not files.

Run `quadcpg cpg --json`, or `quadcpg experiment NAME` (a synopsis), then:

```sh
$ quadcpg simulate --terrain flat \\
    --duration 1 | head -3
```

```toml
[budget]
episodes = 1200
```

```python
quadcpg.simulate(terrian=\"flat\")  # not a command line
```

Code is not a link: `[x](missing.md)`.
";

/// Writes `page` as page.md in a fresh directory beside other.md and fig.svg; returns the
/// directory and the page's path.
fn page_dir(name: &str, page: &str) -> (PathBuf, String) {
    let dir = scratch(name);
    std::fs::write(dir.join("other.md"), "# A heading\n").unwrap();
    std::fs::write(dir.join("fig.svg"), "<svg/>").unwrap();
    let path = dir.join("page.md");
    std::fs::write(&path, page).unwrap();
    (dir, path.to_string_lossy().into_owned())
}

/// The 1-based line of `page` holding `needle`.
fn line_of(page: &str, needle: &str) -> usize {
    page.lines()
        .position(|l| l.contains(needle))
        .expect("the needle is on the page")
        + 1
}

/// Runs the check on a page with one planted error and asserts exit 2, one problem line
/// `PAGE:LINE: ...` naming `token`, and the count line.
fn assert_one_problem(name: &str, page: &str, line: usize, token: &str) {
    let (dir, path) = page_dir(name, page);
    let o = quadcpg_in(&dir, &["docs", "check", &path]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "expected exit 2, stderr: {err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 2, "one problem and the count: {err}");
    let prefix = format!("{path}:{line}: ");
    assert!(
        lines[0].starts_with(&prefix),
        "expected {prefix}..., got: {err}"
    );
    assert!(lines[0].contains(token), "expected {token} in: {err}");
    assert_eq!(lines[1], "quadcpg: docs check: 1 problem in 1 of 1 files");
}

#[test]
fn a_clean_page_passes_the_docs_check_and_counts_what_it_checked() {
    let (dir, path) = page_dir("clean", GOOD_PAGE);
    let o = quadcpg_in(&dir, &["docs", "check", &path]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stderr(&o), "");
    assert_eq!(
        stdout(&o),
        "checked 1 files: 3 links, 2 commands, 1 campaigns\n"
    );
}

#[test]
fn a_dead_link_fails_the_docs_check() {
    let page = GOOD_PAGE.replace(
        "Code is not a link",
        "A [dead link](figures/nothere.svg).\n\nCode is not a link",
    );
    let line = line_of(&page, "nothere.svg");
    assert_one_problem("dead-link", &page, line, "figures/nothere.svg");
}

#[test]
fn a_misspelt_flag_fails_the_docs_check() {
    let page = GOOD_PAGE.replace("--duration 1 | head", "--duration 1 --terrian flat | head");
    // The command's first line.
    let line = line_of(&page, "$ quadcpg simulate");
    assert_one_problem("misspelt-flag", &page, line, "--terrian");
    // In prose too.
    let page = GOOD_PAGE.replace("`quadcpg cpg --json`", "`quadcpg cpg --jsno`");
    let line = line_of(&page, "--jsno");
    assert_one_problem("misspelt-flag-inline", &page, line, "--jsno");
}

#[test]
fn a_bad_campaign_field_fails_the_docs_check() {
    let page = GOOD_PAGE.replace("episodes = 1200", "episodes = 1200\nepisodez = 5");
    let line = line_of(&page, "episodez");
    assert_one_problem("bad-field", &page, line, "episodez");
}

#[test]
fn a_dead_link_a_missing_anchor_an_unrendered_chapter_and_a_broken_figure_fail_the_book_check() {
    let dir = scratch("book");
    let (book, src) = (dir.join("book"), dir.join("src"));
    std::fs::create_dir_all(book.join("results")).unwrap();
    std::fs::create_dir_all(&src).unwrap();
    std::fs::write(
        src.join("SUMMARY.md"),
        "# Summary\n\n- [A](a.md)\n- [B](results/b.md)\n- [C](c.md)\n",
    )
    .unwrap();
    std::fs::write(dir.join("table.toml"), "").unwrap();
    let page = |links: &str| format!("<html><body><h1 id=\"top\">T</h1>{links}</body></html>");
    std::fs::write(
        book.join("a.html"),
        page(r##"<a href="results/b.html#here">b</a> <a href="../table.toml">t</a> <a href="https://x.org/">x</a> <a href="#top">up</a>"##),
    )
    .unwrap();
    std::fs::write(book.join("c.html"), page("")).unwrap();
    let good = page(
        r##"<p id="here"></p><a href="../a.html#top">a</a><img src="../c.html"><img src="ok.svg">"##,
    );
    std::fs::write(book.join("results/b.html"), &good).unwrap();
    let svg = "<?xml version=\"1.0\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\"><g/></svg>\n";
    std::fs::write(book.join("results/ok.svg"), svg).unwrap();
    let run = || quadcpg_in(&dir, &["docs", "book", "book"]);
    let o = run();
    assert!(o.status.success(), "a clean book passes: {}", stderr(&o));
    // Plant one of each fault.
    std::fs::write(
        book.join("results/b.html"),
        good.replace("../a.html#top", "../a.html#gone")
            .replace("../c.html", "fig.svg"),
    )
    .unwrap();
    std::fs::remove_file(book.join("c.html")).unwrap();
    // A figure cut short, as a failed write leaves it.
    std::fs::write(book.join("results/ok.svg"), &svg[..svg.len() / 2]).unwrap();
    let o = run();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    for needle in [
        "c.html: listed in SUMMARY.md but not rendered",
        "results/b.html: link \"../a.html#gone\": no id \"gone\" there",
        "results/b.html: dead link \"fig.svg\"",
        "results/b.html: figure \"ok.svg\" does not load: not well-formed SVG",
        "docs book: 4 problems",
    ] {
        assert!(err.contains(needle), "{needle:?} in {err}");
    }
}

#[test]
fn the_rendered_book_has_every_chapter_and_no_dead_link_or_anchor() {
    let book = root().join("docs/book");
    if !book.join("index.html").is_file() {
        assert!(
            std::env::var_os("QUADCPG_REQUIRE_BOOK").is_none(),
            "QUADCPG_REQUIRE_BOOK=1 but docs/book is not built (mdbook build docs)"
        );
        eprintln!(
            "skipped: docs/book is not built (cargo install --locked mdbook; mdbook build docs)"
        );
        return;
    }
    let o = quadcpg_in(&root(), &["docs", "book", "docs/book"]);
    assert!(o.status.success(), "{}", stderr(&o));
}
