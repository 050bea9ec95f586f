//! Input and output: writers of run files, VTK, the run summary, and the
//! run directory's lock and manifest, and the one CSV reader for the files
//! sinter reads back.

pub mod atomic;
pub mod csv;
pub mod num;
pub mod output;
pub mod paths;
pub mod progress;
pub mod run_dir;
pub mod summary;
pub mod vtk;
pub mod vtk_output;
