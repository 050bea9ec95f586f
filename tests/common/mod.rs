//! Helpers shared by the system-level tests.
#![allow(dead_code)]

use std::path::Path;

use sinter::engine::sim::{RunOptions, Simulation};

/// Build a simulation from scene text (no output files).
pub fn sim(text: &str) -> Simulation {
    let loaded = sinter::scene::load_str(Path::new("test.ron"), text, &[])
        .unwrap_or_else(|e| panic!("scene does not load:\n{e}"));
    Simulation::new(loaded, &RunOptions::default())
        .unwrap_or_else(|e| panic!("scene does not build:\n{e}"))
}

/// Same, with `--set` style overrides.
pub fn sim_with(text: &str, sets: &[&str]) -> Simulation {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let loaded = sinter::scene::load_str(Path::new("test.ron"), text, &sets)
        .unwrap_or_else(|e| panic!("scene does not load:\n{e}"));
    Simulation::new(loaded, &RunOptions::default())
        .unwrap_or_else(|e| panic!("scene does not build:\n{e}"))
}

/// The paper's glass bead: radius 2.4 mm, density 2500 kg/m³.
pub const R: f64 = 2.4e-3;
pub const RHO: f64 = 2500.0;
pub const KN: f64 = 5.91e4;
pub const CN: f64 = 1.16;

pub fn bead_mass() -> f64 {
    RHO * 4.0 / 3.0 * std::f64::consts::PI * R * R * R
}

/// Closed-form ε_n and τ of the linear spring–dashpot (docs/physics.md §3).
pub fn closed_form(k: f64, c: f64, mu: f64) -> (f64, f64) {
    let alpha = c / (2.0 * mu);
    let w1 = (k / mu - alpha * alpha).sqrt();
    (
        (-std::f64::consts::PI * alpha / w1).exp(),
        std::f64::consts::PI / w1,
    )
}

pub fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}
