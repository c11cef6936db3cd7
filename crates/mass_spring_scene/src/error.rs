//! Errors in a scene file, each naming the file and where: line and column for a syntax error,
//! the mass or link for a wrong value.

use core::fmt;

/// What is wrong with a scene, and where.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneError {
    /// The file (or `<string>`).
    pub file: String,
    /// 1-based line and column, for a syntax error.
    pub position: Option<(usize, usize)>,
    /// What is wrong, naming the mass or link when it is one.
    pub message: String,
}

impl SceneError {
    pub(crate) fn at(file: &str, message: impl Into<String>) -> Self {
        SceneError {
            file: file.into(),
            position: None,
            message: message.into(),
        }
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.position {
            Some((line, col)) => write!(f, "{}:{line}:{col}: {}", self.file, self.message),
            None => write!(f, "{}: {}", self.file, self.message),
        }
    }
}

impl std::error::Error for SceneError {}
