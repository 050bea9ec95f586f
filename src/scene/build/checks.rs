//! Checks on the placed particles.

use glam::DVec3;

use super::super::schema::Scene;
use super::{BuiltBond, BuiltParticle, Locator};
use crate::engine::error::SceneIssue;

/// Where a built particle came from, for error messages: (scene path, words).
/// Projectiles follow all body particles, in scene order.
fn origin(p: &BuiltParticle, ps: &[BuiltParticle], names: &[String]) -> (String, String) {
    if p.projectile {
        let k = ps.iter().filter(|q| q.projectile && q.id < p.id).count();
        (format!("projectiles[{k}]"), format!("projectile {k}"))
    } else {
        (
            format!("bodies[{}]", p.body),
            format!("body \"{}\"", names[p.body as usize]),
        )
    }
}

/// Checks on the placed particles: every number finite after the body
/// transforms, and no two unbonded particles overlapping beyond the stop guard
/// (they would be stopped at the first step anyway; this says so up front).
pub(super) fn check_built(
    s: &Scene,
    ps: &[BuiltParticle],
    bonds: &[BuiltBond],
    names: &[String],
    loc: &Locator,
    issues: &mut Vec<SceneIssue>,
) {
    for p in ps {
        let ok = p.position.is_finite()
            && p.velocity.is_finite()
            && p.angular_velocity.is_finite()
            && p.mass.is_finite()
            && p.mass > 0.0
            && (p.radius * p.radius * p.radius).is_finite()
            && (p.position.abs().max_element() + p.radius).is_finite();
        if !ok {
            let (path, what) = origin(p, ps, names);
            issues.push(loc.issue(
                &path,
                format!(
                    "particle {} ({what}) ends up with a non-finite or overflowing position, velocity, radius or mass after placement (position ({:e}, {:e}, {:e}), radius {:e}, mass {:e}); keep coordinates and sizes well inside the floating-point range",
                    p.id, p.position.x, p.position.y, p.position.z, p.radius, p.mass
                ),
            ));
            return;
        }
    }
    // The neighbour grid needs a finite extent.
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for p in ps {
        lo = lo.min(p.position);
        hi = hi.max(p.position);
    }
    let span = (hi - lo).max_element();
    if !(span.is_finite() && span <= super::super::validate::MAX_LENGTH) {
        let far = ps
            .iter()
            .max_by(|a, b| {
                a.position
                    .abs()
                    .max_element()
                    .total_cmp(&b.position.abs().max_element())
            })
            .expect("non-empty");
        let (path, what) = origin(far, ps, names);
        issues.push(loc.issue(
            &path,
            format!(
                "the particles span {span:e} m (particle {} of {what} is at ({:e}, {:e}, {:e})): too large, the extent must be finite and at most {:e} m",
                far.id, far.position.x, far.position.y, far.position.z, super::super::validate::MAX_LENGTH
            ),
        ));
        return;
    }
    let pos: Vec<DVec3> = ps.iter().map(|p| p.position).collect();
    let rad: Vec<f64> = ps.iter().map(|p| p.radius).collect();
    let bound = super::super::memory::pair_bound(&pos, &rad, 0.0);
    if let Err(m) = super::super::memory::fits(
        bound * super::super::memory::BYTES_PER_OVERLAP as u128,
        &format!(
            "the {} particles are packed so close together (up to {bound} overlapping pairs: are bodies placed on top of each other?) that listing the overlaps",
            ps.len()
        ),
    ) {
        issues.push(loc.issue("bodies", m.to_string()));
        return;
    }
    let bonded: std::collections::BTreeSet<(u64, u64)> = bonds.iter().map(|b| (b.a, b.b)).collect();
    for (i, j) in crate::engine::geom::pairs_within(&pos, &rad, 0.0) {
        let (a, b) = (&ps[i], &ps[j]);
        if bonded.contains(&(a.id.min(b.id), a.id.max(b.id))) {
            continue;
        }
        let x = a.radius + b.radius - (a.position - b.position).length();
        let frac = x / a.radius.min(b.radius);
        if frac > s.guards.stop {
            let (path, what) = origin(a, ps, names);
            let (_, what_b) = origin(b, ps, names);
            issues.push(loc.issue(
                &path,
                format!(
                    "particles {} ({what}) and {} ({what_b}) start with an overlap of {:.0} % of the smaller radius, beyond the stop guard ({:.0} %): the run would stop at its first step. Separate them, bond them, or raise `guards.stop`",
                    a.id, b.id, 100.0 * frac, 100.0 * s.guards.stop
                ),
            ));
            return;
        }
    }
}
