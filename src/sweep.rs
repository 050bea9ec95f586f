//! `sinter sweep` (being written).
use std::path::{Path, PathBuf};
use std::process::ExitCode;

pub fn main(
    _sweep: &Path,
    _out: Option<PathBuf>,
    _threads: Option<usize>,
    _quiet: bool,
) -> ExitCode {
    eprintln!("error: sweeps are not available in this build yet");
    ExitCode::from(2)
}
