//! Writing results: stdout (JSON or text, a closed pipe is not an error), stderr notes, and
//! output files whose paths are checked before anything runs.

use std::io::Write;
use std::path::Path;

use serde::Serialize;

use crate::error::{CliResult, bad};

/// Writes `text` to stdout. A reader that closed the pipe early (`quadcpg model --mjcf | head`)
/// is not an error.
pub fn print_stdout(text: &str) -> CliResult<()> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(anyhow::Error::new(e)
            .context("cannot write to stdout")
            .into()),
    }
}

/// Prints `value` as one pretty JSON object on stdout.
pub fn print_json<T: Serialize>(value: &T) -> CliResult<()> {
    let mut text = serde_json::to_string_pretty(value)
        .map_err(|e| anyhow::Error::new(e).context("cannot serialise the JSON output"))?;
    text.push('\n');
    print_stdout(&text)
}

/// A one-line note on stderr (progress, warnings): never on stdout.
pub fn note(message: &str) {
    eprintln!("quadcpg: {message}");
}

/// Checks that `path` (given with `flag`) can be written: not a directory, its directory exists,
/// and an existing file there is not read-only. Nothing is created.
pub fn check_output_path(flag: &str, path: &Path) -> CliResult<()> {
    let shown = path.display();
    if path.as_os_str().is_empty() {
        return Err(bad(format!(
            "{flag}: expected a file path, got an empty one"
        )));
    }
    if path.is_dir() {
        return Err(bad(format!(
            "{flag} {shown}: is a directory; expected a file path"
        )));
    }
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(bad(format!(
            "{flag} {shown}: directory {} does not exist; create it first or choose another path",
            dir.display()
        )));
    }
    let read_only = std::fs::metadata(path).is_ok_and(|m| m.permissions().readonly());
    if read_only {
        return Err(bad(format!(
            "{flag} {shown}: the existing file is read-only"
        )));
    }
    Ok(())
}

/// Writes an output file (its path already checked with [`check_output_path`]). A failure
/// here (a full disk, say) is not bad input: exit status 1.
pub fn write_output(flag: &str, path: &Path, contents: &[u8]) -> CliResult<()> {
    std::fs::write(path, contents).map_err(|e| {
        crate::error::CliError::Io(format!(
            "{flag} {}: cannot write the file: {e}",
            path.display()
        ))
    })
}

/// An optional number for human output: `-` when absent.
pub fn opt(v: Option<f32>, decimals: usize) -> String {
    match v {
        Some(v) => format!("{v:.decimals$}"),
        None => "-".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_output_path_in_a_missing_directory_is_bad_input() {
        let e = check_output_path("--svg", Path::new("/nonexistent-dir-quadcpg/x.svg"));
        assert!(
            matches!(e, Err(crate::error::CliError::BadInput(m)) if m.contains("does not exist"))
        );
    }

    #[test]
    fn a_bare_file_name_is_written_in_the_current_directory() {
        assert!(check_output_path("--svg", Path::new("x-quadcpg-test.svg")).is_ok());
    }

    #[test]
    fn absent_numbers_print_as_a_dash() {
        assert_eq!(opt(None, 2), "-");
        assert_eq!(opt(Some(1.2345), 2), "1.23");
    }
}
