//! Error types. Scene errors carry the file, line:column and field path and
//! say what would be valid; simulation errors say where (step, particles) and
//! why, and the engine keeps the last good state when they happen.

use std::fmt;
use std::path::PathBuf;

/// One problem in a scene (or body, or sweep) file.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneIssue {
    pub file: PathBuf,
    /// 1-based line and column, when the position is known.
    pub at: Option<(usize, usize)>,
    /// Field path such as `bodies[0].source.radius`.
    pub field: Option<String>,
    pub message: String,
}

impl fmt::Display for SceneIssue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some((l, c)) = self.at {
            write!(f, ":{l}:{c}")?;
        }
        write!(f, ": ")?;
        if let Some(p) = &self.field {
            write!(f, "`{p}`: ")?;
        }
        write!(f, "{}", self.message)
    }
}

/// All problems found in a scene; loading reports every one it can.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneError {
    pub issues: Vec<SceneIssue>,
}

impl SceneError {
    pub fn single(issue: SceneIssue) -> SceneError {
        SceneError {
            issues: vec![issue],
        }
    }
    pub fn plain(file: impl Into<PathBuf>, message: impl Into<String>) -> SceneError {
        SceneError::single(SceneIssue {
            file: file.into(),
            at: None,
            field: None,
            message: message.into(),
        })
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, i) in self.issues.iter().enumerate() {
            if k > 0 {
                writeln!(f)?;
            }
            write!(f, "error: {i}")?;
        }
        Ok(())
    }
}

impl std::error::Error for SceneError {}

/// Errors while stepping.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(
        "numerical instability at step {step} (t = {time:.6e} s): {cause}; particles {particles:?}. \
         The last good state (step {last_good_step}) was kept. {hint}"
    )]
    Numerical {
        step: u64,
        time: f64,
        last_good_step: u64,
        particles: Vec<u64>,
        cause: String,
        hint: String,
    },
    #[error("{0}")]
    Io(#[from] std::io::Error),
    #[error("{0}")]
    Other(String),
    #[error("interrupted by signal at step {step}")]
    Interrupted { step: u64 },
}
