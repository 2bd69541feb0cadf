//! `quadcpg docs book DIR`: the rendered book (`mdbook build docs`, DIR its `book/`) held against
//! its sources: every chapter of `SUMMARY.md` rendered, and in every page every relative `href`
//! and `src` naming an existing file (relative to the page; a link out of the book into the
//! repository, such as `../frontier-best.toml`, counts where it lands) and every `#anchor` an
//! `id` of its target page; every figure (`src` of an SVG, PNG, JPEG or GIF) loads: an SVG
//! parses whole as XML with an `<svg>` root (xml-rs), a raster image has its format's signature.
//! URLs with a scheme and `javascript:` are not checked.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Component, Path, PathBuf};

/// One thing wrong in the rendered book: the page (relative to the book) and what.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BookProblem {
    /// The page, relative to the book's directory.
    pub page: String,
    /// What was wrong, on one line.
    pub message: String,
}

/// Why the figure at `file` would not load in a browser, if it would not: an SVG that is not
/// well-formed XML with an `<svg>` root, or a PNG, JPEG or GIF without its signature. Other
/// files are not figures.
fn figure_problem(file: &Path) -> Option<String> {
    let ext = file.extension()?.to_str()?.to_ascii_lowercase();
    let bytes = match std::fs::read(file) {
        Ok(b) => b,
        Err(e) => return Some(format!("cannot read it: {e}")),
    };
    let signature: &[u8] = match ext.as_str() {
        "png" => b"\x89PNG\r\n\x1a\n",
        "jpg" | "jpeg" => b"\xff\xd8\xff",
        "gif" => b"GIF8",
        "svg" => {
            use xml::reader::{EventReader, XmlEvent};
            let mut root = None;
            for event in EventReader::new(bytes.as_slice()) {
                match event {
                    Ok(XmlEvent::StartElement { name, .. }) if root.is_none() => {
                        root = Some(name.local_name);
                    }
                    Ok(_) => {}
                    Err(e) => return Some(format!("not well-formed SVG: {e}")),
                }
            }
            return match root.as_deref() {
                Some("svg") => None,
                Some(r) => Some(format!("an SVG whose root element is <{r}>, not <svg>")),
                None => Some("an SVG with no element".into()),
            };
        }
        _ => return None,
    };
    (!bytes.starts_with(signature))
        .then(|| format!("not a {} image (no signature)", ext.to_uppercase()))
}

/// The values of every `NAME="..."` (or `'...'`) attribute in `html`, in order.
fn attributes<'a>(html: &'a str, name: &str) -> Vec<&'a str> {
    let mut out = Vec::new();
    let needle = format!("{name}=");
    let mut rest = html;
    while let Some(i) = rest.find(&needle) {
        let before = rest[..i].chars().next_back();
        rest = &rest[i + needle.len()..];
        // `data-href=` is not `href=`.
        if before.is_some_and(|c| c.is_alphanumeric() || c == '-' || c == '_') {
            continue;
        }
        let Some(q) = rest.chars().next().filter(|c| *c == '"' || *c == '\'') else {
            continue;
        };
        if let Some(end) = rest[1..].find(q) {
            out.push(&rest[1..1 + end]);
            rest = &rest[1 + end..];
        }
    }
    out
}

/// `&amp;` and the percent-escapes of a URL path, decoded.
fn decode(url: &str) -> String {
    crate::docs_check::percent_decode(&url.replace("&amp;", "&"))
}

/// `dir/rel` with `.` and `..` resolved lexically.
fn join(dir: &Path, rel: &str) -> PathBuf {
    let mut p = dir.to_path_buf();
    for c in Path::new(rel).components() {
        match c {
            Component::ParentDir => {
                p.pop();
            }
            Component::Normal(s) => p.push(s),
            _ => {}
        }
    }
    p
}

/// The chapters' pages that `SUMMARY.md` (in `src`) lists, as rendered paths (`x.md` → `x.html`).
fn chapters(summary: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in summary.lines() {
        let mut rest = line;
        while let Some(i) = rest.find("](") {
            rest = &rest[i + 2..];
            let Some(end) = rest.find(')') else { break };
            let target = rest[..end].trim();
            if let Some(page) = target.strip_suffix(".md") {
                let page = page.trim_start_matches("./");
                out.push(if page == "README" || page.ends_with("/README") {
                    format!("{}index.html", &page[..page.len() - "README".len()])
                } else {
                    format!("{page}.html")
                });
            }
            rest = &rest[end..];
        }
    }
    out
}

/// Every problem of the book rendered in `book` from the sources in `src`.
pub fn check_book(book: &Path, src: &Path) -> Vec<BookProblem> {
    // Absolute, so that a link up out of the book (`../..`) resolves past a relative DIR.
    let book = &std::fs::canonicalize(book).unwrap_or_else(|_| book.to_path_buf());
    let mut problems = Vec::new();
    let problem = |page: &str, message: String| BookProblem {
        page: page.to_string(),
        message,
    };
    let mut pages: BTreeMap<PathBuf, String> = BTreeMap::new();
    let mut stack = vec![book.to_path_buf()];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "html")
                && let Ok(text) = std::fs::read_to_string(&p)
            {
                pages.insert(p, text);
            }
        }
    }
    if pages.is_empty() {
        return vec![problem(
            ".",
            format!(
                "{}: no rendered page; run mdbook build first",
                book.display()
            ),
        )];
    }
    match std::fs::read_to_string(src.join("SUMMARY.md")) {
        Ok(summary) => {
            for ch in chapters(&summary) {
                if !pages.contains_key(&book.join(&ch)) {
                    problems.push(problem(&ch, "listed in SUMMARY.md but not rendered".into()));
                }
            }
        }
        Err(e) => problems.push(problem("SUMMARY.md", format!("cannot read it: {e}"))),
    }
    let ids: BTreeMap<&PathBuf, BTreeSet<&str>> = pages
        .iter()
        .map(|(p, t)| (p, attributes(t, "id").into_iter().collect()))
        .collect();
    for (path, text) in &pages {
        let page = path
            .strip_prefix(book)
            .unwrap_or(path)
            .display()
            .to_string();
        let dir = path.parent().unwrap_or(book);
        let mut seen = BTreeSet::new();
        let sources: BTreeSet<&str> = attributes(text, "src").into_iter().collect();
        for link in attributes(text, "href")
            .into_iter()
            .chain(attributes(text, "src"))
        {
            let is_src = sources.contains(link);
            let link = link.trim();
            let scheme = link
                .split_once(':')
                .is_some_and(|(s, _)| !s.is_empty() && !s.contains(['/', '#', '?', '.']));
            if link.is_empty() || scheme || link.starts_with("//") || !seen.insert(link) {
                continue;
            }
            let link = decode(link);
            let (target, anchor) = match link.split_once('#') {
                Some((t, a)) => (t, Some(a)),
                None => (link.as_str(), None),
            };
            let target = target.split('?').next().unwrap_or("");
            let file = if target.is_empty() {
                path.clone()
            } else {
                join(dir, target)
            };
            if !file.exists() {
                problems.push(problem(&page, format!("dead link {link:?}")));
                continue;
            }
            if is_src && let Some(why) = figure_problem(&file) {
                problems.push(problem(
                    &page,
                    format!("figure {link:?} does not load: {why}"),
                ));
            }
            if let Some(a) = anchor.filter(|a| !a.is_empty()) {
                let file = if file.is_dir() {
                    file.join("index.html")
                } else {
                    file
                };
                if let Some(ids) = ids.get(&file)
                    && !ids.contains(a)
                {
                    problems.push(problem(&page, format!("link {link:?}: no id {a:?} there")));
                }
            }
        }
    }
    problems
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attributes_are_read_whole_and_data_attributes_are_not_links() {
        let html = r#"<a href="a.html#x" data-href="no.html"><img src='f.svg'> <p id="x">"#;
        assert_eq!(attributes(html, "href"), vec!["a.html#x"]);
        assert_eq!(attributes(html, "src"), vec!["f.svg"]);
        assert_eq!(attributes(html, "id"), vec!["x"]);
        assert_eq!(decode("a%20b&amp;c.html"), "a b&c.html");
        assert_eq!(
            join(Path::new("/b/results"), "../x.html"),
            PathBuf::from("/b/x.html")
        );
    }

    #[test]
    fn summary_chapters_are_their_rendered_pages() {
        let s = "# Summary\n\n[Intro](README.md)\n- [A](a.md)\n  - [B](results/b.md)\n";
        assert_eq!(chapters(s), vec!["index.html", "a.html", "results/b.html"]);
    }
}
