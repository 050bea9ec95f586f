//! Exact pairwise summation: O(N²), the reference the tree is checked against.

use glam::DVec3;
use rayon::prelude::*;

use super::multipole::p2p;
use super::{Field, GravityError, Kernel, TARGET_CHUNK};

/// The field of every particle on particle `i` (itself excluded), summed over
/// sources in index order: (acceleration, potential per unit mass).
pub fn direct_one(pos: &[DVec3], mass: &[f64], k: Kernel, i: usize) -> (DVec3, f64) {
    let xi = pos[i];
    let (mut acc, mut pot) = (DVec3::ZERO, 0.0);
    for j in 0..pos.len() {
        if j != i {
            p2p(xi - pos[j], mass[j], k.eps2, &mut acc, &mut pot);
        }
    }
    (acc * -k.g, pot * -k.g)
}

/// The field at every particle, by direct summation. `parallel` splits the
/// targets into fixed chunks; the numbers are the same either way.
pub fn direct(
    pos: &[DVec3],
    mass: &[f64],
    k: Kernel,
    parallel: bool,
) -> Result<Field, GravityError> {
    if mass.len() != pos.len() {
        return Err(GravityError::Length {
            what: "masses",
            expected: pos.len(),
            found: mass.len(),
        });
    }
    let mut f = Field::zeros(pos.len());
    let eval = |c: usize, acc: &mut [DVec3], pot: &mut [f64]| {
        for q in 0..acc.len() {
            (acc[q], pot[q]) = direct_one(pos, mass, k, c * TARGET_CHUNK + q);
        }
    };
    if parallel {
        f.acc
            .par_chunks_mut(TARGET_CHUNK)
            .zip(f.pot.par_chunks_mut(TARGET_CHUNK))
            .enumerate()
            .for_each(|(c, (a, p))| eval(c, a, p));
    } else {
        for (c, (a, p)) in f
            .acc
            .chunks_mut(TARGET_CHUNK)
            .zip(f.pot.chunks_mut(TARGET_CHUNK))
            .enumerate()
        {
            eval(c, a, p);
        }
    }
    Ok(f)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_masses_attract_by_newton_s_law_and_share_the_potential() {
        let pos = [DVec3::ZERO, DVec3::new(2.0, 0.0, 0.0)];
        let mass = [3.0, 5.0];
        let f = direct(&pos, &mass, Kernel::new(1.0, 0.0), false).unwrap();
        assert_eq!(f.acc[0], DVec3::new(5.0 / 4.0, 0.0, 0.0));
        assert_eq!(f.acc[1], DVec3::new(-3.0 / 4.0, 0.0, 0.0));
        // W = −G m₁ m₂ / r, counted once.
        assert_eq!(f.potential_energy(&mass), -7.5);
        // Plummer softening: −G m / √(r² + ε²).
        let s = direct(&pos, &mass, Kernel::new(1.0, 1.5), false).unwrap();
        assert!((s.potential_energy(&mass) + 15.0 / 2.5).abs() < 1e-15);
        assert!((s.acc[0].x - 5.0 * 2.0 / 2.5f64.powi(3)).abs() < 1e-15);
    }

    #[test]
    fn momentum_is_conserved_and_parallel_is_bit_identical() {
        let n = 300;
        let pos: Vec<DVec3> = (0..n)
            .map(|i| {
                let t = i as f64;
                DVec3::new((t * 0.37).sin(), (t * 0.91).cos(), (t * 0.13).sin() * 0.5)
            })
            .collect();
        let mass: Vec<f64> = (0..n).map(|i| 1.0 + (i % 7) as f64).collect();
        let k = Kernel::new(2.0, 0.01);
        let a = direct(&pos, &mass, k, false).unwrap();
        let b = direct(&pos, &mass, k, true).unwrap();
        assert_eq!(a, b);
        let p: DVec3 = a.acc.iter().zip(&mass).map(|(a, m)| *a * *m).sum();
        let scale: f64 = a.acc.iter().zip(&mass).map(|(a, m)| a.length() * m).sum();
        assert!(p.length() < 1e-12 * scale, "{p:?}");
        assert!(matches!(
            direct(&pos, &mass[1..], k, false),
            Err(GravityError::Length { .. })
        ));
    }
}
