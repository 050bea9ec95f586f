//! The paper's numbers, embedded so a report never depends on files
//! outside the project: Table 1 (⟨A⟩ per impact point), Table 2 (the 17
//! best runs), the experiment's largest remnant and the measured Brazilian
//! strength, with the lookups the reports set beside their own results.

//
// Provenance: Schwartz, Michel & Richardson (2013), "Numerically simulating
// impact disruptions of cohesive glass bead agglomerates using the soft-sphere
// discrete element method", Icarus 226, 67–76: Table 1 (28 impact points of
// the 3.07 mm, 78 m/s impact, ⟨A⟩ over 36 friction sets each, in the paper's
// order of increasing ⟨A⟩, left column then right) and Table 2 (the 17 best
// runs). Offsets in mm from the target's centre, as printed.

/// One row of the paper's Table 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperPoint {
    pub x_mm: f64,
    pub y_mm: f64,
    pub mean_a: f64,
}

/// One row of the paper's Table 2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperBest {
    pub x_mm: f64,
    pub y_mm: f64,
    pub mu_s: f64,
    pub mu_r: f64,
    pub mu_t: f64,
    pub largest: f64,
    pub a: f64,
}

const fn pp(x_mm: f64, y_mm: f64, mean_a: f64) -> PaperPoint {
    PaperPoint { x_mm, y_mm, mean_a }
}

#[allow(clippy::too_many_arguments)]
const fn pb(
    x_mm: f64,
    y_mm: f64,
    mu_s: f64,
    mu_r: f64,
    mu_t: f64,
    largest: f64,
    a: f64,
) -> PaperBest {
    PaperBest {
        x_mm,
        y_mm,
        mu_s,
        mu_r,
        mu_t,
        largest,
        a,
    }
}

/// The paper's Table 1, best first. The last eight share ⟨A⟩ = 0.714857
/// (targets left whole in every run).
pub const PAPER_TABLE1: [PaperPoint; 28] = [
    pp(0.506856, 3.54584, 0.110412),
    pp(4.04949, -0.611243, 0.111942),
    pp(-6.05097, -0.0956444, 0.113853),
    pp(0.906545, 3.16675, 0.11974),
    pp(5.57488, -5.02434, 0.123184),
    pp(-5.63123, 0.618798, 0.124316),
    pp(-6.75735, -2.75084, 0.131877),
    pp(-4.47548, 2.53149, 0.142),
    pp(-3.85291, 6.84779, 0.148301),
    pp(4.67133, -3.78316, 0.149337),
    pp(-5.10094, -3.11317, 0.150283),
    pp(4.4179, 5.21704, 0.158512),
    pp(4.00789, 7.96096, 0.167667),
    pp(7.24145, -6.76692, 0.168172),
    pp(-5.4794, -2.18385, 0.175271),
    pp(4.04424, -4.56093, 0.201764),
    pp(7.5203, 7.03134, 0.214827),
    pp(-6.40953, -8.23685, 0.229588),
    pp(-7.37184, -7.76246, 0.270061),
    pp(-0.721407, -5.98887, 0.286138),
    pp(-1.28281, 0.0986582, 0.714857),
    pp(1.51821, 1.8634, 0.714857),
    pp(2.65272, -0.337877, 0.714857),
    pp(3.58045, -0.630038, 0.714857),
    pp(3.6803, -2.13386, 0.714857),
    pp(3.77577, -2.17328, 0.714857),
    pp(-3.85397, 0.328069, 0.714857),
    pp(-0.347942, -4.32904, 0.714857),
];

/// The paper's Table 2, best first. Row 15 is printed as (4.47548, 2.53149),
/// a point that is not in Table 1; it is read here as Table 1's
/// (−4.47548, 2.53149) — a dropped minus sign — so that all 17 rows are
/// Table 1 points (PHYSICS note).
pub const PAPER_TABLE2: [PaperBest; 17] = [
    pb(-6.75735, -2.75084, 0.141, 0.1, 0.05, 0.511, 0.01460),
    pb(-6.75735, -2.75084, 0.14, 0.1, 0.02, 0.511, 0.01691),
    pb(-6.75735, -2.75084, 0.143, 0.1, 0.05, 0.511, 0.01740),
    pb(-6.75735, -2.75084, 0.141, 0.15, 0.02, 0.511, 0.01790),
    pb(-6.75735, -2.75084, 0.148, 0.2, 0.02, 0.533, 0.02200),
    pb(-5.4794, -2.18385, 0.145, 0.1, 0.02, 0.522, 0.02375),
    pb(-6.75735, -2.75084, 0.142, 0.1, 0.05, 0.489, 0.02694),
    pb(-5.4794, -2.18385, 0.144, 0.1, 0.02, 0.489, 0.02743),
    pb(-6.75735, -2.75084, 0.147, 0.2, 0.02, 0.489, 0.02843),
    pb(4.04949, -0.611243, 0.148, 0.1, 0.02, 0.522, 0.04031),
    pb(-4.47548, 2.53149, 0.145, 0.1, 0.02, 0.522, 0.04031),
    pb(-6.75735, -2.75084, 0.143, 0.1, 0.02, 0.544, 0.04573),
    pb(-6.75735, -2.75084, 0.145, 0.1, 0.02, 0.533, 0.05015),
    pb(-6.75735, -2.75084, 0.146, 0.1, 0.02, 0.544, 0.05042),
    pb(-4.47548, 2.53149, 0.147, 0.1, 0.02, 0.478, 0.05119),
    pb(-6.75735, -2.75084, 0.146, 0.15, 0.02, 0.567, 0.05346),
    pb(-6.75735, -2.75084, 0.147, 0.1, 0.02, 0.544, 0.05437),
];

/// Largest remnant of the first experiment (the paper's Table 2 caption).
pub const EXPERIMENT_LARGEST: f64 = 0.516;

/// Two impact points are the same if both offsets agree within this [m]:
/// the paper prints six significant figures, so 1 µm separates every pair.
pub const POINT_TOLERANCE: f64 = 1e-6;

/// Brazilian-test strength of the real targets (Machii & Nakamura 2011, as
/// quoted by the paper: "significant variance around about 0.5 MPa") [Pa].
pub const MEASURED_STRENGTH: f64 = 0.5e6;

/// Target size from docs/target.md (both built targets), used when the
/// body file cannot be read [m].
pub const DEFAULT_DIAMETER: f64 = 28.34e-3;
pub const DEFAULT_THICKNESS: f64 = 12.13e-3;

/// Index in [`PAPER_TABLE1`] of the point within [`POINT_TOLERANCE`] of (x, y) [m].
pub fn paper_point(x: f64, y: f64) -> Option<usize> {
    PAPER_TABLE1.iter().position(|p| {
        (p.x_mm * 1e-3 - x).abs() <= POINT_TOLERANCE && (p.y_mm * 1e-3 - y).abs() <= POINT_TOLERANCE
    })
}

/// 1-based rank range of Table 1 row `k`: tied ⟨A⟩ share the range.
pub(super) fn paper_rank(k: usize) -> (usize, usize) {
    let a = PAPER_TABLE1[k].mean_a;
    let lo = PAPER_TABLE1.iter().filter(|p| p.mean_a < a).count() + 1;
    let hi = PAPER_TABLE1.iter().filter(|p| p.mean_a <= a).count();
    (lo, hi)
}

/// (count, X mm, Y mm) of the point most of the paper's Table 2 shares.
pub(super) fn paper_shared_best() -> (usize, f64, f64) {
    let mut best = (0, 0.0, 0.0);
    for p in &PAPER_TABLE2 {
        let n = PAPER_TABLE2
            .iter()
            .filter(|q| q.x_mm == p.x_mm && q.y_mm == p.y_mm)
            .count();
        if n > best.0 {
            best = (n, p.x_mm, p.y_mm);
        }
    }
    best
}
