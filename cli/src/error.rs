//! The CLI's error: bad input (exit 2), a check the user asked for that did not hold (exit 3), a
//! failure to write an output (exit 1) or an internal failure (exit 1), each printed as one line.

use std::fmt;

/// Why a command failed.
#[derive(Debug)]
pub enum CliError {
    /// The user's input was wrong: the message names the file, field or flag and what was
    /// expected. Exit status 2.
    BadInput(String),
    /// A check the user asked for did not hold (`evaluate --min-success`). Exit status 3.
    CheckFailed(String),
    /// An output could not be written although its path was valid (a full disk, say): not the
    /// user's input. Exit status 1.
    Io(String),
    /// Something inside quadcpg failed. Exit status 1.
    Internal(anyhow::Error),
}

/// Result of a command.
pub type CliResult<T> = Result<T, CliError>;

/// A bad-input error.
pub fn bad(message: impl Into<String>) -> CliError {
    CliError::BadInput(message.into())
}

impl From<engine::inputs::BadInput> for CliError {
    fn from(e: engine::inputs::BadInput) -> Self {
        CliError::BadInput(e.0)
    }
}

impl From<anyhow::Error> for CliError {
    fn from(e: anyhow::Error) -> Self {
        CliError::Internal(e)
    }
}

impl CliError {
    /// The process exit status for this error.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::BadInput(_) => 2,
            CliError::CheckFailed(_) => 3,
            CliError::Io(_) | CliError::Internal(_) => 1,
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::BadInput(m) | CliError::CheckFailed(m) | CliError::Io(m) => {
                f.write_str(&one_line(m))
            }
            CliError::Internal(e) => write!(f, "internal error: {}", one_line(&format!("{e:#}"))),
        }
    }
}

pub use engine::inputs::one_line;

/// A clap usage error's message as one line: its message, tips and lists, without the usage
/// block and the `error: ` prefix.
pub fn clap_message(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let parts: Vec<&str> = text
        .lines()
        .map(str::trim)
        .take_while(|l| !l.starts_with("Usage:"))
        .filter(|l| !l.is_empty() && !l.starts_with("For more information"))
        .collect();
    let message = parts.join("; ");
    message
        .strip_prefix("error: ")
        .unwrap_or(&message)
        .to_string()
}

/// A clap usage error as the command line prints it: [`clap_message`] and where to look.
pub fn clap_one_line(e: &clap::Error) -> String {
    format!("{} (see quadcpg --help)", clap_message(e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_are_printed_on_one_line() {
        let e = bad("model.toml: trunk.mass:\n  -1 must be\n\n a finite number > 0\n");
        assert_eq!(
            e.to_string(),
            "model.toml: trunk.mass: -1 must be a finite number > 0"
        );
        assert_eq!(e.exit_code(), 2);
        let e = CliError::from(anyhow::anyhow!("boom\nagain"));
        assert_eq!(e.to_string(), "internal error: boom again");
        assert_eq!(e.exit_code(), 1);
        assert_eq!(CliError::CheckFailed("below".into()).exit_code(), 3);
        assert_eq!(CliError::Io("disk full".into()).exit_code(), 1);
    }
}
