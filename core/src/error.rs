//! Error types shared by the config plumbing and the models.

use std::path::PathBuf;

/// A problem in user input: a config file, a TOML key or a command-line option.
///
/// The message always names *where* (file and dotted key path, or option name) and *what is
/// allowed*, so that it can be shown to a user unchanged.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{}: {message}", file.as_ref().map(|f| format!("{}: ", f.display())).unwrap_or_default(), describe_key(key))]
pub struct ConfigError {
    /// The file the value came from, if any.
    pub file: Option<PathBuf>,
    /// Dotted TOML path (`layout.core_radius`) or command-line option (`--poisson`).
    pub key: String,
    /// What is wrong and what would be accepted.
    pub message: String,
}

fn describe_key(key: &str) -> String {
    if key.starts_with("--") {
        format!("option `{key}`")
    } else if key.is_empty() {
        "top level".to_string()
    } else if key.chars().all(|c| c.is_ascii_uppercase() || c == '_') {
        format!("argument `{key}`")
    } else {
        format!("key `{key}`")
    }
}

impl ConfigError {
    /// A new error at `key` (no file yet; see [`ConfigError::in_file`]).
    pub fn new(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            file: None,
            key: key.into(),
            message: message.into(),
        }
    }

    /// Attach the file the offending value came from.
    pub fn in_file(mut self, file: impl Into<PathBuf>) -> Self {
        self.file = Some(file.into());
        self
    }
}

/// Join a parent TOML path and a child key into a dotted path.
pub fn join_key(parent: &str, child: &str) -> String {
    if parent.is_empty() {
        child.to_string()
    } else {
        format!("{parent}.{child}")
    }
}
