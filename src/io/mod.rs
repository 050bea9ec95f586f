//! Input and output: writers of run files, VTK, the run summary, and the
//! one CSV reader for the files sinter reads back.

pub mod csv;
pub mod output;
pub mod summary;
pub mod vtk;
pub mod vtk_output;
