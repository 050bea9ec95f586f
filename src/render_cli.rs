//! `sinter render` (being written).
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// A run's output directory.
    pub run_dir: PathBuf,
}

pub fn main(_args: &RenderArgs) -> ExitCode {
    eprintln!("error: render is not available in this build yet");
    ExitCode::from(2)
}
