//! Tools built on the engine: sweeps, reports, the accuracy study,
//! rendering and plots, the target builder, analysis of finished runs,
//! benchmarks.

pub mod accuracy;
pub mod analyze;
pub mod bench;
pub mod build_target;
pub mod gravity_study;
pub mod plot;
pub mod render;
pub mod render_cli;
pub mod report;
pub mod sweep;
