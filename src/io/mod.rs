//! Input and output: writers of run files, VTK, the run summary, and the
//! run directory's lock and manifest.

pub mod atomic;
pub mod num;
pub mod output;
pub mod paths;
pub mod progress;
pub mod run_dir;
pub mod summary;
pub mod vtk;
pub mod vtk_output;
