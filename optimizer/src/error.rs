//! The optimiser's errors. Every message is one line; campaign errors name their field.

/// A bad value in a campaign (or another input), naming the field.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct FieldError {
    /// The field, dotted (`search.bounds.k_tsr`).
    pub field: String,
    /// What was wrong and what was expected.
    pub message: String,
}

impl FieldError {
    /// An error about `field`.
    pub fn new(field: &str, message: impl Into<String>) -> Self {
        Self {
            field: field.to_string(),
            message: one_line(&message.into()),
        }
    }
}

/// Why a campaign could not run.
#[derive(Debug, thiserror::Error)]
pub enum OptimizerError {
    /// The campaign (or checkpoint) is bad input: exit status 2.
    #[error("{0}")]
    Input(String),
    /// The backend failed: internal error.
    #[error("backend: {0}")]
    Backend(#[from] engine::BackendError),
    /// Writing or reading the run directory failed.
    #[error("{0}")]
    Io(String),
    /// Something that should not happen.
    #[error("{0}")]
    Internal(String),
}

pub use engine::inputs::one_line;
