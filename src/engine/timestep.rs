//! What the time-step analysis produces, and the adaptive step's rungs:
//! plain data and arithmetic on numbers. The analysis itself reads the scene
//! and asks systems for their rows, so it lives beside the assembly
//! (`systems::timestep::analyse`); the engine only runs the step it resolved.

use serde::Serialize;

/// What a row's time scale is, which decides how the analysis judges it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RowKind {
    /// A contact or bond oscillation: too few steps per collision is
    /// unstable, so it is refused (unless `run.allow_coarse_dt`).
    Collision,
    /// A dynamical time (self-gravity's orbit, free fall or softened core):
    /// resolved coarsely an orbit drifts but does not blow up, so it only warns.
    Dynamical,
}

/// One row of the analysis.
#[derive(Debug, Clone, Serialize)]
pub struct PairReport {
    /// e.g. "glass–glass", "glass–wall floor", "bonds".
    pub pair: String,
    /// Stiffness used for τ \[N/m\] (k_eff for bonds).
    pub k: f64,
    /// Smallest reduced mass of the pair \[kg\].
    pub mu: f64,
    /// Collision time \[s\].
    pub tau: f64,
    pub steps_per_collision: f64,
    /// Largest approach speed the scene sets up for this pair \[m/s\].
    pub approach_speed: f64,
    /// v sqrt(μ/k) \[m\].
    pub overlap_kinetic: f64,
    /// Static load estimate \[N\] (weight of the tallest column, or a wall's declared load) and F/k \[m\].
    pub load: f64,
    pub overlap_load: f64,
    /// max(overlap) / smaller radius.
    pub overlap_fraction: f64,
    /// Not in `summary.json`: the label already says what the row is.
    #[serde(skip)]
    pub kind: RowKind,
}

#[derive(Debug, Clone, Serialize)]
pub struct DtAnalysis {
    /// The step \[s\] (for a staged run, the fine step used near projectiles).
    pub dt: f64,
    /// A staged run's coarse step \[s\], used while no projectile is near a contact.
    pub coarse_dt: Option<f64>,
    /// η of self-gravity's acceleration criterion when the step adapts
    /// (`SelfGravity` with `dt: Auto` or `Staged`): each step is then the
    /// step above halved as often as η √(ℓ / |a|) asks (see [`rung`]).
    pub adaptive: Option<f64>,
    pub rows: Vec<PairReport>,
    pub warnings: Vec<String>,
    pub errors: Vec<String>,
}

impl DtAnalysis {
    /// Whether the step can change during the run (staged or adaptive).
    pub fn varies(&self) -> bool {
        self.coarse_dt.is_some() || self.adaptive.is_some()
    }
}

/// Deepest rung of the adaptive step: dt / 2^MAX_RUNG is the shortest step.
/// A criterion that asks for less is held there (and the energy ledger shows
/// the cost); 2^20 leaves a u64 tick count room for 10¹² steps.
pub const MAX_RUNG: u32 = 20;
/// Ticks in one Auto step: an adaptive run counts its time in ticks, so the
/// end, every cadence and every rung change fall on exact multiples.
pub const TICKS_PER_STEP: u64 = 1 << MAX_RUNG;

/// The rung k of the next step, which is `base / 2^k`: the shallowest rung
/// whose step is within `limit`, but no shallower than the time `ticks`
/// allows. Growing only at a multiple of the longer step's ticks makes the
/// steps tile every Auto step exactly (pkdgrav's block steps, with one
/// global rung): an adaptive run that never needs a shorter step takes the
/// same steps, outputs and end as a fixed one. Shrinking is never delayed.
pub fn rung(base: f64, limit: f64, ticks: u64) -> u32 {
    let mut need = 0;
    let mut h = base;
    // A NaN limit compares as not `Less`/`Equal` and descends too, so a
    // broken criterion cannot lengthen the step.
    while need < MAX_RUNG && h.partial_cmp(&limit).is_none_or(|o| o.is_gt()) {
        h *= 0.5;
        need += 1;
    }
    let aligned = MAX_RUNG - ticks.trailing_zeros().min(MAX_RUNG);
    need.max(aligned)
}

/// The step of rung `k`: exact, a power-of-two division.
pub fn rung_step(base: f64, k: u32) -> f64 {
    base / (1u64 << k) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rung_halves_to_the_limit_and_grows_only_on_aligned_ticks() {
        let t = TICKS_PER_STEP;
        assert_eq!(rung(1.0, 2.0, 0), 0);
        assert_eq!(rung(1.0, 1.0, 5 * t), 0);
        assert_eq!(rung(1.0, 0.3, 0), 2);
        assert_eq!(rung(1.0, 0.0, 0), MAX_RUNG);
        assert_eq!(rung(1.0, f64::NAN, 0), MAX_RUNG);
        // Half-way through an Auto step only half steps may be taken…
        assert_eq!(rung(1.0, 2.0, t / 2), 1);
        // …and a quarter past, quarter steps, however long the limit.
        assert_eq!(rung(1.0, 2.0, 3 * t / 4), 2);
        assert_eq!(rung(1.0, 0.1, 3 * t / 4), 4);
        assert_eq!(rung_step(0.75, 3), 0.75 / 8.0);
    }
}
