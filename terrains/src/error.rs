//! The crate's error type: every message is one line naming what was wrong and what was expected.

/// Why a terrain could not be built or accepted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TerrainError {
    /// A SPEC string that does not parse or is out of range.
    #[error("terrain spec {spec:?}: {message}")]
    Spec {
        /// The spec string as given (printed escaped, so the message stays one line).
        spec: String,
        /// What was wrong and what was expected.
        message: String,
    },
    /// A profile that breaks the representation's invariants.
    #[error("terrain profile {name:?}: {message}")]
    Invalid {
        /// The profile's name.
        name: String,
        /// What was wrong and what was expected.
        message: String,
    },
    /// A JSON profile that does not deserialize.
    #[error(
        "terrain JSON: {0}; expected {{\"name\": ..., \"vertices\": [{{\"x\": .., \"z\": ..}}, ...], \"goal_x\": ..}}"
    )]
    Json(String),
}

impl TerrainError {
    pub(crate) fn spec(spec: &str, message: impl Into<String>) -> Self {
        TerrainError::Spec {
            spec: spec.to_string(),
            message: one_line(message.into()),
        }
    }

    pub(crate) fn invalid(name: &str, message: impl Into<String>) -> Self {
        TerrainError::Invalid {
            name: name.to_string(),
            message: one_line(message.into()),
        }
    }
}

/// Collapse any line breaks so a message can never span lines.
pub(crate) fn one_line(s: String) -> String {
    if s.contains(['\n', '\r']) {
        s.split(['\n', '\r'])
            .filter(|p| !p.is_empty())
            .collect::<Vec<_>>()
            .join(" ")
    } else {
        s
    }
}
