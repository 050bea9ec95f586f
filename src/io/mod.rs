//! Input and output: writers of run files, VTK, the run summary.

pub mod output;
pub mod summary;
pub mod vtk;
pub mod vtk_output;
