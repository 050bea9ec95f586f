//! `sinter accuracy` (being written).
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct AccuracyArgs {
    /// Fewer settings and shorter runs.
    #[arg(long)]
    pub quick: bool,
}

pub fn main(_args: &AccuracyArgs) -> ExitCode {
    eprintln!("error: accuracy is not available in this build yet");
    ExitCode::from(2)
}
