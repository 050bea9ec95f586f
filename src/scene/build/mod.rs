//! From a validated scene to plain particle, bond and wall records:
//! generators, body files, contraction, bonding, projectile aiming.
//! Everything random is drawn from generators keyed by the scene seed and a
//! stable key (body index, or the pair's ids), never by call order.
//!
//! Body files are `bodies.rs`, placement checks `checks.rs`, random packing
//! `packing.rs`, bonding `bonds.rs`.

use std::collections::BTreeMap;
use std::path::Path;

use glam::{DQuat, DVec3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::schema::*;
use super::{Locator, SceneSource};
use crate::engine::components::{Motion, TensileLimit};
use crate::engine::error::{SceneError, SceneIssue};
use crate::engine::walls::WallShape;
use crate::laws::materials::MaterialTable;

mod bodies;
mod bonds;
mod checks;
mod packing;
mod state_csv;

pub use bodies::{BodySummary, check_body_file};
use bodies::{body_issues, check_memory, load_body_file};
pub use bonds::make_bonds;
use checks::check_built;
use packing::pack;
pub use packing::sphere_mass;

/// A particle ready to spawn.
#[derive(Debug, Clone, PartialEq)]
pub struct BuiltParticle {
    pub id: u64,
    pub position: DVec3,
    pub velocity: DVec3,
    pub angular_velocity: DVec3,
    pub radius: f64,
    pub mass: f64,
    pub material: u16,
    pub motion: Motion,
    pub projectile: bool,
    pub body: u32,
}

/// A bond ready to spawn (ids are scene ids).
#[derive(Debug, Clone, PartialEq)]
pub struct BuiltBond {
    pub a: u64,
    pub b: u64,
    pub z: f64,
    pub rho0: f64,
    pub youngs: f64,
    pub area: f64,
    pub damping: f64,
    pub limit: TensileLimit,
    pub repulsive: bool,
    pub intact: bool,
}

#[derive(Debug, Clone, PartialEq)]
pub struct BuiltWall {
    pub name: String,
    /// A plane's point, or the primitive's anchor (rotation centre).
    pub point: DVec3,
    /// A plane's normal, or the primitive's axis or face normal.
    pub normal: DVec3,
    pub velocity: DVec3,
    pub material: u16,
    /// Geometry relative to `point` (`WallShape::Plane` for a plane).
    pub shape: WallShape,
    /// Angular velocity about `point` \[rad/s\].
    pub spin: DVec3,
}

/// The scene as plain records.
#[derive(Debug, Clone)]
pub struct Built {
    pub materials: MaterialTable,
    pub particles: Vec<BuiltParticle>,
    pub bonds: Vec<BuiltBond>,
    pub walls: Vec<BuiltWall>,
    /// Body names by body index.
    pub body_names: Vec<String>,
}

pub use super::memory::BYTES_PER_PARTICLE;

/// SplitMix64: decorrelates (seed, key) combinations into generator seeds.
pub fn mix(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// Generator for a (seed, purpose, key) triple.
pub fn keyed_rng(seed: u64, purpose: u64, key: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(mix(mix(seed ^ mix(purpose)) ^ key))
}

/// A draw from `d` (a truncated Gaussian by rejection; validation has
/// ensured the interval holds a usable share of the mass).
pub fn draw(d: &Dist, rng: &mut ChaCha8Rng) -> f64 {
    match *d {
        Dist::Fixed(v) => v,
        Dist::Gaussian {
            mean,
            std,
            min,
            max,
        } => {
            if std == 0.0 {
                return mean.clamp(min, max);
            }
            let normal = rand_distr::Normal::new(mean, std).expect("validated std ≥ 0");
            for _ in 0..1_000_000 {
                let x: f64 = rng.sample(normal);
                if (min..=max).contains(&x) {
                    return x;
                }
            }
            mean.clamp(min, max)
        }
    }
}

struct Raw {
    position: DVec3,
    velocity: DVec3,
    angular_velocity: DVec3,
    radius: f64,
    mass: Option<f64>,
    material: u16,
    motion: Motion,
    /// Local id for body-file bonds.
    local: Option<u64>,
}

fn motion_of(m: &MotionSpec) -> Motion {
    match *m {
        MotionSpec::Free => Motion::Free,
        MotionSpec::Fixed { spin_free } => Motion::Fixed { spin_free },
        MotionSpec::Prescribed { velocity, spin } => Motion::Prescribed { velocity, spin },
    }
}

pub fn build(s: &Scene, src: &SceneSource, loc: &Locator) -> Result<Built, SceneError> {
    let mats: Vec<(String, MaterialSpec)> = s
        .materials
        .iter()
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    let materials = MaterialTable::resolve(&mats, &s.pairs).map_err(|errs| SceneError {
        issues: errs.into_iter().map(|(p, m)| loc.issue(&p, m)).collect(),
    })?;
    let mat_id = |name: &str| materials.id(name).expect("validated material name");
    let dir = src.path.parent().unwrap_or(Path::new(".")).to_path_buf();

    // The whole scene must fit, not each body on its own: count what the
    // generators will make before making any of it.
    let declared = s
        .bodies
        .iter()
        .map(|b| match &b.source {
            BodySource::Spheres(list) => list.len() as u64,
            BodySource::Lattice(l) => l
                .counts
                .0
                .checked_mul(l.counts.1)
                .and_then(|v| v.checked_mul(l.counts.2))
                .unwrap_or(u64::MAX),
            BodySource::RandomPacking(pk) => pk.count,
            BodySource::File(_) | BodySource::Csv(_) => 0,
        })
        .fold(s.projectiles.len() as u64, u64::saturating_add);
    if s.bodies.len() > 1 {
        check_memory(declared, loc, "bodies")?;
    }
    // Body files add to it as they load.
    let mut file_total_cell = declared;
    let file_total = &mut file_total_cell;

    let mut particles: Vec<BuiltParticle> = Vec::new();
    let mut bonds: Vec<BuiltBond> = Vec::new();
    let mut body_names = Vec::new();
    let mut issues: Vec<SceneIssue> = Vec::new();
    let mut next_id = 0u64;

    for (bi, b) in s.bodies.iter().enumerate() {
        let p = format!("bodies[{bi}]");
        body_names.push(b.name.clone().unwrap_or_else(|| format!("body{bi}")));
        let default_mat = b.material.as_deref().map(mat_id);
        let motion = motion_of(&b.motion);
        let mut raw: Vec<Raw> = Vec::new();
        let mut file_bonds: Vec<(u64, u64, super::body_file::BodyBond)> = Vec::new();
        match &b.source {
            BodySource::Spheres(list) => {
                for sph in list {
                    raw.push(Raw {
                        position: sph.position,
                        velocity: sph.velocity,
                        angular_velocity: sph.angular_velocity,
                        radius: sph.radius,
                        mass: sph.mass,
                        material: sph
                            .material
                            .as_deref()
                            .map(mat_id)
                            .or(default_mat)
                            .expect("validated"),
                        motion: sph.motion.as_ref().map(motion_of).unwrap_or(motion),
                        local: None,
                    });
                }
            }
            BodySource::Lattice(l) => {
                let count = l
                    .counts
                    .0
                    .checked_mul(l.counts.1)
                    .and_then(|v| v.checked_mul(l.counts.2))
                    .unwrap_or(u64::MAX);
                check_memory(count, loc, &format!("{p}.source.counts"))?;
                let a = l.spacing.unwrap_or(2.0 * l.radius);
                let mut rng = keyed_rng(s.run.seed, 1, bi as u64);
                for z in 0..l.counts.2 {
                    for y in 0..l.counts.1 {
                        for x in 0..l.counts.0 {
                            let mut pos = l.origin + DVec3::new(x as f64, y as f64, z as f64) * a;
                            if l.jitter > 0.0 {
                                let j = DVec3::new(
                                    rng.random_range(-1.0..1.0),
                                    rng.random_range(-1.0..1.0),
                                    rng.random_range(-1.0..1.0),
                                );
                                pos += j * (l.jitter * l.radius);
                            }
                            raw.push(Raw {
                                position: pos,
                                velocity: DVec3::ZERO,
                                angular_velocity: DVec3::ZERO,
                                radius: l.radius,
                                mass: None,
                                material: default_mat.expect("validated"),
                                motion,
                                local: None,
                            });
                        }
                    }
                }
            }
            BodySource::RandomPacking(pk) => {
                check_memory(pk.count, loc, &format!("{p}.source.count"))?;
                match pack(pk, s.run.seed, bi as u64) {
                    Ok(list) => {
                        for (pos, r, v) in list {
                            raw.push(Raw {
                                position: pos,
                                velocity: v,
                                angular_velocity: DVec3::ZERO,
                                radius: r,
                                mass: None,
                                material: default_mat.expect("validated"),
                                motion,
                                local: None,
                            });
                        }
                    }
                    Err(e) => issues.push(loc.issue(&format!("{p}.source"), e.to_string())),
                }
            }
            BodySource::Csv(f) => {
                let path = dir.join(f);
                let names = materials.names.join(", ");
                let by_name = |n: &str| materials.id(n);
                match state_csv::read(&path, &by_name, &names, default_mat.is_some()) {
                    Ok(list) => {
                        *file_total += list.len() as u64;
                        check_memory(*file_total, loc, &format!("{p}.source"))?;
                        raw.extend(list.into_iter().map(|q| Raw {
                            position: q.position,
                            velocity: q.velocity,
                            angular_velocity: q.angular_velocity,
                            radius: q.radius,
                            mass: q.mass,
                            material: q.material.or(default_mat).expect("checked by the reader"),
                            motion,
                            local: None,
                        }));
                    }
                    Err(found) => {
                        issues.extend(found);
                        continue;
                    }
                }
            }
            BodySource::File(f) => {
                let path = dir.join(f);
                let mut files = Vec::new();
                if let Err(e) = load_body_file(&path, &mut Vec::new(), &mut files) {
                    issues.push(loc.issue(
                        &format!("{p}.source"),
                        e.to_string().trim_start_matches("error: ").to_string(),
                    ));
                    continue;
                }
                // Local ids are unique per file; include files get an offset so they stay distinct.
                let mut offset = 0u64;
                for (bf, bpath) in &files {
                    let bloc =
                        Locator::for_text(bpath, &super::read_text(bpath).unwrap_or_default());
                    if bf.particles.is_empty() && bf.include.is_empty() {
                        issues.push(bloc.issue("particles", "an empty body: no particles"));
                    }
                    let found = body_issues(bf, &bloc);
                    let valid = found.is_empty();
                    issues.extend(found);
                    let max_local = bf.particles.iter().map(|q| q.id).max().unwrap_or(0);
                    *file_total += bf.particles.len() as u64;
                    check_memory(*file_total, loc, &format!("{p}.source"))?;
                    for (k, q) in bf.particles.iter().enumerate() {
                        let qp = format!("particles[{k}]");
                        let mat = match (&q.material, default_mat) {
                            (Some(name), _) => match materials.id(name) {
                                Some(m) => m,
                                None => {
                                    issues.push(bloc.issue(&format!("{qp}.material"), format!("unknown material \"{name}\"; the scene's materials are: {}", materials.names.join(", "))));
                                    continue;
                                }
                            },
                            (None, Some(m)) => m,
                            (None, None) => {
                                issues.push(bloc.issue(
                                    &format!("{qp}.material"),
                                    "no material here and the scene's body gives none",
                                ));
                                continue;
                            }
                        };
                        raw.push(Raw {
                            position: q.position,
                            velocity: q.velocity,
                            angular_velocity: q.angular_velocity,
                            radius: q.radius,
                            mass: q.mass,
                            material: mat,
                            motion,
                            local: Some(q.id + offset),
                        });
                    }
                    if valid {
                        for bb in &bf.bonds {
                            file_bonds.push((bb.a + offset, bb.b + offset, bb.clone()));
                        }
                    }
                    offset += max_local + 1;
                }
            }
        }
        if raw.is_empty() && issues.is_empty() {
            issues.push(loc.issue(&format!("{p}.source"), "an empty body: no particles"));
        }
        // Body transform: rotation about the centre, contraction, offset.
        let masses: Vec<f64> = raw
            .iter()
            .map(|r| {
                r.mass.unwrap_or_else(|| {
                    sphere_mass(materials.density[r.material as usize], r.radius)
                })
            })
            .collect();
        let pos: Vec<DVec3> = raw.iter().map(|r| r.position).collect();
        let centre = crate::engine::geom::centre_of_mass(&pos, &masses);
        let rot = b
            .rotate
            .map(|(axis, angle)| DQuat::from_axis_angle(axis.normalize(), angle));
        let first_id = next_id;
        let mut local_to_id = BTreeMap::new();
        for (k, r) in raw.iter().enumerate() {
            let mut x = r.position - centre;
            if let Some(q) = rot {
                x = q * x;
            }
            x *= 1.0 - b.contract;
            let pos = centre + x + b.offset;
            let m = masses[k] * b.mass_scale;
            let mut vel = r.velocity + b.velocity;
            let mut spin = r.angular_velocity + b.angular_velocity;
            if let Some(q) = rot {
                vel = q * r.velocity + b.velocity;
                spin = q * r.angular_velocity + b.angular_velocity;
            }
            let motion = match r.motion {
                Motion::Fixed { .. } => {
                    vel = DVec3::ZERO;
                    r.motion
                }
                Motion::Prescribed { velocity, spin: s } => {
                    vel = velocity;
                    spin = s;
                    r.motion
                }
                Motion::Free => Motion::Free,
            };
            if let Some(l) = r.local {
                local_to_id.insert(l, next_id);
            }
            particles.push(BuiltParticle {
                id: next_id,
                position: pos,
                velocity: vel,
                angular_velocity: spin,
                radius: r.radius,
                mass: m,
                material: r.material,
                motion,
                projectile: false,
                body: bi as u32,
            });
            next_id += 1;
        }
        for (a, bb_, fb) in file_bonds {
            let (ia, ib) = (local_to_id[&a], local_to_id[&bb_]);
            let (lo, hi) = if ia < ib { (ia, ib) } else { (ib, ia) };
            bonds.push(BuiltBond {
                a: lo,
                b: hi,
                z: fb.z * (1.0 - b.contract),
                rho0: fb.rho0 * (1.0 - b.contract),
                youngs: fb.youngs,
                area: fb.area,
                damping: fb.damping,
                limit: fb.limit,
                repulsive: fb.repulsive,
                intact: fb.intact,
            });
        }
        if let Some(spec) = &b.bonds {
            match make_bonds(
                spec,
                &particles[first_id as usize..],
                &materials,
                s.run.seed,
            ) {
                Ok(mut v) => {
                    // A bond spec replaces any bonds the body file carried for the same pairs.
                    let keys: std::collections::BTreeSet<(u64, u64)> =
                        v.iter().map(|b| (b.a, b.b)).collect();
                    bonds.retain(|b| !keys.contains(&(b.a, b.b)));
                    bonds.append(&mut v);
                }
                Err(e) => issues.push(loc.issue(&format!("{p}.bonds"), e.to_string())),
            }
        }
    }
    bonds.sort_by_key(|b| (b.a, b.b));
    bonds.dedup_by_key(|b| (b.a, b.b));

    let mut walls = Vec::new();
    for (i, w) in s.walls.iter().enumerate() {
        match super::wall_shape::resolve(w, &format!("walls[{i}]"), &dir) {
            Ok((point, normal, shape)) => walls.push(BuiltWall {
                name: w.name.clone().unwrap_or_else(|| format!("wall{i}")),
                point,
                normal,
                velocity: w.velocity,
                material: mat_id(&w.material),
                shape,
                spin: w.angular_velocity,
            }),
            Err((path, msg)) => issues.push(loc.issue(&path, msg)),
        }
    }
    {
        let mut names: Vec<&String> = walls.iter().map(|w| &w.name).collect();
        names.sort();
        if names.windows(2).any(|w| w[0] == w[1]) {
            issues.push(loc.issue("walls", "wall names must be unique"));
        }
    }
    // Particles behind a wall (centre on the wrong side of a plane or of a
    // one-sided face it straddles) are a set-up error.
    for (i, w) in walls.iter().enumerate() {
        let behind = |pt: &&BuiltParticle| match &w.shape {
            WallShape::Plane => (pt.position - w.point).dot(w.normal) < 0.0,
            shape => {
                let h = shape.nearest(pt.position - w.point, w.normal);
                h.one_sided && h.dist < 0.0 && h.within(pt.radius)
            }
        };
        if let Some(pt) = particles.iter().find(behind) {
            issues.push(loc.issue(
                &format!("walls[{i}]"),
                format!(
                    "particle {} (body \"{}\") has its centre behind wall \"{}\": walls push particles towards their normal (a cylinder or cone towards its `side`); move the wall or flip its normal",
                    pt.id, body_names[pt.body as usize], w.name
                ),
            ));
        }
    }

    for (i, pr) in s.projectiles.iter().enumerate() {
        let p = format!("projectiles[{i}]");
        let Some(bi) = body_names.iter().position(|n| *n == pr.target) else {
            continue;
        };
        let members: Vec<&BuiltParticle> = particles
            .iter()
            .filter(|q| q.body == bi as u32 && !q.projectile)
            .collect();
        if members.is_empty() {
            continue;
        }
        let pos: Vec<DVec3> = members.iter().map(|q| q.position).collect();
        let ms: Vec<f64> = members.iter().map(|q| q.mass).collect();
        let centre = crate::engine::geom::centre_of_mass(&pos, &ms);
        let (ex, ey, d) = crate::engine::geom::aim_frame(pr.direction, pr.x_axis);
        let aim = centre + ex * pr.aim.0 + ey * pr.aim.1;
        // Entry parameter along the line of flight for each member.
        let mut first: Option<f64> = None;
        for q in &members {
            let rr = q.radius + pr.radius;
            let a = aim - q.position;
            let bq = d.dot(a);
            let cq = a.length_squared() - rr * rr;
            let disc = bq * bq - cq;
            if disc >= 0.0 {
                let s_in = -bq - disc.sqrt();
                first = Some(first.map_or(s_in, |f: f64| f.min(s_in)));
            }
        }
        let Some(s_in) = first else {
            // Say which aims would hit: the body's extent in the aim frame.
            let (mut xr, mut yr) = (
                (f64::INFINITY, f64::NEG_INFINITY),
                (f64::INFINITY, f64::NEG_INFINITY),
            );
            for q in &members {
                let rel = q.position - centre;
                let (x, y) = (rel.dot(ex), rel.dot(ey));
                let rr = q.radius + pr.radius;
                xr = (xr.0.min(x - rr), xr.1.max(x + rr));
                yr = (yr.0.min(y - rr), yr.1.max(y + rr));
            }
            issues.push(loc.issue(
                &format!("{p}.aim"),
                format!(
                    "the line of flight through aim ({}, {}) m misses body \"{}\"; aims that can hit lie within X ∈ [{:.4e}, {:.4e}] m, Y ∈ [{:.4e}, {:.4e}] m of its centre of mass",
                    pr.aim.0, pr.aim.1, pr.target, xr.0, xr.1, yr.0, yr.1
                ),
            ));
            continue;
        };
        let gap = pr.gap.unwrap_or(0.05 * pr.radius);
        let start = aim + d * (s_in - gap);
        let mat = mat_id(&pr.material);
        particles.push(BuiltParticle {
            id: next_id,
            position: start,
            velocity: d * pr.speed,
            angular_velocity: DVec3::ZERO,
            radius: pr.radius,
            mass: pr
                .mass
                .unwrap_or_else(|| sphere_mass(materials.density[mat as usize], pr.radius)),
            material: mat,
            motion: Motion::Free,
            projectile: true,
            body: u32::MAX,
        });
        next_id += 1;
    }
    if issues.is_empty() {
        check_built(s, &particles, &bonds, &body_names, loc, &mut issues);
    }
    if !issues.is_empty() {
        return Err(SceneError { issues });
    }
    Ok(Built {
        materials,
        particles,
        bonds,
        walls,
        body_names,
    })
}
