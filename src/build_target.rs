//! `sinter build-target` (being written).
use std::path::{Path, PathBuf};
use std::process::ExitCode;

pub fn main(_recipe: &Path, _out: Option<PathBuf>, _quiet: bool) -> ExitCode {
    eprintln!("error: build-target is not available in this build yet");
    ExitCode::from(2)
}
