//! The overlap guards' thresholds: the scene's `guards` (docs/scene-format.md),
//! resolved once into the run's parameters and read by every contact kernel.

use serde::{Deserialize, Serialize};

/// Overlap guards (docs/physics.md §4), as fractions of the smaller radius.
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GuardSpec {
    /// Count overlaps above this. Default 0.03.
    #[serde(default = "g_warn")]
    pub warn: f64,
    /// Count (and report) overlaps above this. Default 0.15.
    #[serde(default = "g_severe")]
    pub severe: f64,
    /// Stop the run above this. Default 0.5.
    #[serde(default = "g_stop")]
    pub stop: f64,
}

fn g_warn() -> f64 {
    0.03
}
fn g_severe() -> f64 {
    0.15
}
fn g_stop() -> f64 {
    0.5
}

impl Default for GuardSpec {
    fn default() -> Self {
        GuardSpec {
            warn: g_warn(),
            severe: g_severe(),
            stop: g_stop(),
        }
    }
}
