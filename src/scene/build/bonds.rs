//! Bonding a body's particles.

use glam::DVec3;

use super::super::schema::*;
use super::{BuiltBond, BuiltParticle, draw, keyed_rng};
use crate::engine::components::TensileLimit;
use crate::laws::materials::MaterialTable;

/// Bond a body's particles by `spec` (docs/physics.md §5).
pub fn make_bonds(
    spec: &BondSpec,
    members: &[BuiltParticle],
    materials: &MaterialTable,
    seed: u64,
) -> Result<Vec<BuiltBond>, crate::scene::memory::TooLarge> {
    let gap = match spec.rule {
        BondRule::Overlapping => 0.0,
        BondRule::WithinGap(g) => g,
    };
    let pos: Vec<DVec3> = members.iter().map(|p| p.position).collect();
    let rad: Vec<f64> = members.iter().map(|p| p.radius).collect();
    // A gap as wide as the body, or particles piled on each other, bond
    // every pair with every other: count before listing them.
    let bound = super::super::memory::pair_bound(&pos, &rad, gap);
    super::super::memory::fits(
        bound * super::super::memory::BYTES_PER_BOND as u128,
        &format!(
            "this bonding rule could bond up to {bound} pairs of the body's {} particles, which",
            members.len()
        ),
    )?;
    let mut out = Vec::new();
    for (i, j) in crate::engine::geom::pairs_within(&pos, &rad, gap) {
        let (a, b) = (&members[i], &members[j]);
        let key = crate::engine::resources::pair_key(a.id, b.id);
        let mut rng = keyed_rng(seed, 3, key);
        let youngs = draw(&spec.youngs, &mut rng);
        let s_eff = 0.5 * (a.radius + b.radius);
        let area = std::f64::consts::PI * s_eff * s_eff;
        let rho0 = (b.position - a.position).length();
        let sum = a.radius + b.radius;
        // Equilibrium (paper Eq. 4): the bond's pull Y A_eff (ρ₀/z − 1)
        // cancels the contact's push F_n(x₀); for the linear law F_n = k_n x₀.
        let push = materials
            .params(a.material, b.material)
            .normal
            .elastic(sum - rho0, a.radius * b.radius / sum);
        let z = if rho0 < sum {
            rho0 * youngs * area / (push + youngs * area)
        } else {
            rho0
        };
        let limit = match &spec.limit {
            LimitSpec::DefaultStrain => TensileLimit::Strain(sum / z - 1.0),
            LimitSpec::Strain(d) => TensileLimit::Strain(draw(d, &mut rng)),
            LimitSpec::Stress(d) => TensileLimit::Stress(draw(d, &mut rng)),
        };
        let mu = a.mass * b.mass / (a.mass + b.mass);
        let damping = match spec.damping {
            BondDampingSpec::Coefficient(g) => g,
            BondDampingSpec::CriticalFraction(f) => f * (4.0 * mu * youngs * area / z).sqrt(),
        };
        out.push(BuiltBond {
            a: a.id.min(b.id),
            b: a.id.max(b.id),
            z,
            rho0,
            youngs,
            area,
            damping,
            limit,
            repulsive: spec.repulsive,
            intact: true,
        });
    }
    Ok(out)
}
