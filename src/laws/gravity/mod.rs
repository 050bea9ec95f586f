//! Newtonian self-gravity of point masses: an exact pairwise sum and a
//! Barnes–Hut octree with quadrupole moments, both as pure functions of
//! positions and masses (the `self_gravity` system feeds them the dense
//! state).
//!
//! Both use Plummer softening: the pair potential is −G m_i m_j / √(r² + ε²),
//! so ε = 0 is plain Newtonian gravity (the right choice when contacts keep
//! spheres apart: outside each other, uniform spheres attract exactly as
//! point masses) and ε > 0 bounds close encounters in collisionless runs.
//!
//! ## Determinism
//! Every particle's field is a sum in a fixed order that depends on the
//! positions alone: the direct sum runs over sources in index order, the
//! tree walk visits nodes in the depth-first order of a tree built from the
//! particles sorted by (Morton key, index). Parallel evaluation splits the
//! targets (the tree: its leaves) into chunks of a constant size and never
//! combines floats across threads, so results are bit-identical for any
//! thread count. The total potential energy is summed serially in index order.

pub mod direct;
pub mod multipole;
pub mod octree;

pub use direct::direct;
pub use octree::Octree;

use glam::DVec3;

/// Targets per parallel task. A constant, so the split never depends on the
/// pool size (a tree walk costs ~10³ interactions, so small chunks balance
/// well without measurable overhead).
pub const TARGET_CHUNK: usize = 64;

/// Gravitational constant of SI units \[m³ kg⁻¹ s⁻²\] (CODATA 2018).
pub const G_SI: f64 = 6.674_30e-11;

/// The pair interaction: G and the Plummer softening length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kernel {
    /// G \[m³ kg⁻¹ s⁻²\].
    pub g: f64,
    /// ε² \[m²\].
    pub eps2: f64,
}

impl Kernel {
    pub fn new(g: f64, softening: f64) -> Kernel {
        Kernel {
            g,
            eps2: softening * softening,
        }
    }
}

/// The field at every particle: acceleration \[m/s²\] and potential per unit
/// mass \[J/kg\], indexed like the input positions.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Field {
    pub acc: Vec<DVec3>,
    pub pot: Vec<f64>,
}

impl Field {
    pub fn zeros(n: usize) -> Field {
        Field {
            acc: vec![DVec3::ZERO; n],
            pot: vec![0.0; n],
        }
    }

    /// Total potential energy W = ½ Σ m_i φ_i \[J\], summed in index order.
    pub fn potential_energy(&self, mass: &[f64]) -> f64 {
        let mut w = 0.0;
        for (m, p) in mass.iter().zip(&self.pot) {
            w += m * p;
        }
        0.5 * w
    }
}

/// Bad arguments to the gravity routines (caller bugs, reported rather than panicking).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GravityError {
    #[error("`theta` must be in (0, 1], got {0}")]
    Theta(f64),
    #[error("`softening` must be a finite length ≥ 0 m, got {0}")]
    Softening(f64),
    #[error("`g_const` must be finite and > 0, got {0}")]
    GConst(f64),
    #[error("{what} has {found} entries, positions have {expected}")]
    Length {
        what: &'static str,
        expected: usize,
        found: usize,
    },
}

/// Check a (θ, ε, G) triple the way scenes and tools need it checked.
pub fn check_params(theta: Option<f64>, softening: f64, g: f64) -> Result<(), GravityError> {
    if let Some(t) = theta
        && !(t.is_finite() && t > 0.0 && t <= 1.0)
    {
        return Err(GravityError::Theta(t));
    }
    if !(softening.is_finite() && softening >= 0.0) {
        return Err(GravityError::Softening(softening));
    }
    if !(g.is_finite() && g > 0.0) {
        return Err(GravityError::GConst(g));
    }
    Ok(())
}

/// Potential energy of a uniform ball, −3 G M² / (5 R) \[J\].
pub fn uniform_ball_energy(g: f64, mass: f64, radius: f64) -> f64 {
    -0.6 * g * mass * mass / radius
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_outside_their_range_are_refused() {
        assert!(check_params(Some(0.5), 0.0, 1.0).is_ok());
        assert!(check_params(None, 1e-3, G_SI).is_ok());
        assert_eq!(
            check_params(Some(0.0), 0.0, 1.0),
            Err(GravityError::Theta(0.0))
        );
        assert_eq!(
            check_params(Some(1.5), 0.0, 1.0),
            Err(GravityError::Theta(1.5))
        );
        assert!(matches!(
            check_params(Some(0.5), -1.0, 1.0),
            Err(GravityError::Softening(_))
        ));
        assert!(matches!(
            check_params(Some(0.5), 0.0, 0.0),
            Err(GravityError::GConst(_))
        ));
        assert!(matches!(
            check_params(Some(0.5), f64::NAN, 1.0),
            Err(GravityError::Softening(_))
        ));
    }
}
