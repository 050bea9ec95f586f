//! Post-processing of impact simulations: fragment identification, the
//! fidelity comparison against laboratory fragment distributions (Schwartz,
//! Michel & Richardson 2013, Eq. 6) and figure output.
//!
//! - [`fragments`]: bonded components → [`Fragment`]s with mass, centre of
//!   mass and velocity, plus summary statistics.
//! - [`fidelity`](mod@fidelity): cumulative mass distributions G(m), the
//!   fidelity parameter A = ∫₀¹ |F − G| dm, and the experiment-table reader.
//!
//! All results are deterministic: no hashing, fixed summation orders.

pub mod bound;
pub mod fidelity;
pub mod fragments;

pub use fidelity::{
    ExperimentError, FractionError, cumulative_at, cumulative_steps, fidelity,
    parse_experiment_fragments, read_experiment_fragments,
};
pub use fragments::{
    Fragment, FragmentError, FragmentSummary, UnionFind, fragments_from_labels, label_components,
    largest_fraction, mass_fractions, single_particle_count, sum_squared_fractions,
};
