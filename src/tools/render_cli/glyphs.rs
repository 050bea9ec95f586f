//! What a frame shows: particles coloured by bonds, fragment or material,
//! bonds as sticks, walls as squares, and the box the camera frames, which
//! follows the target rather than a projectile flying off.

use std::collections::{BTreeMap, BTreeSet};

use glam::DVec3;

use super::files::Particles;
use super::{ColorArg, ViewArg};
use crate::tools::render::{self, LineGlyph, PlaneGlyph, SphereGlyph};

/// Projectiles: charcoal, a colour none of the particle palettes uses.
pub(super) const PROJECTILE: [u8; 3] = [52, 56, 66];
const STICK: [u8; 3] = [92, 94, 100];
const WALL: [u8; 3] = [118, 134, 160];
pub(super) const BACKGROUND: [u8; 3] = [255, 255, 255];
/// Okabe–Ito colours (black left out: it is too close to the projectile's),
/// distinguishable with the common colour-vision deficiencies.
const MATERIAL: [[u8; 3]; 7] = [
    [0, 114, 178],
    [230, 159, 0],
    [0, 158, 115],
    [213, 94, 0],
    [86, 180, 233],
    [204, 121, 167],
    [240, 228, 66],
];
/// Empty border around the scene, as a fraction of the image: roomy enough
/// for the time label above and the scale bar below.
pub(super) const MARGIN: f64 = 0.07;
/// Bead radius as a fraction of the true radius when bonds are drawn.
const BALL: f64 = 0.5;
/// Bond stick radius as a fraction of the smaller bead's radius.
const STICK_RADIUS: f64 = 0.16;

/// Fragment labels per particle: the file's, or, where the snapshot was not
/// labelled, the connected components of its intact bonds (the paper's
/// definition, as `sinter analyze` computes them).
fn fragment_labels(p: &Particles, bonds: Option<&[(usize, usize)]>) -> Vec<u64> {
    if p.fragment.iter().all(|&f| f >= 0) && !p.fragment.is_empty() {
        return p.fragment.iter().map(|&f| f as u64).collect();
    }
    let mut uf = crate::analysis::UnionFind::new(p.id.clone());
    for &(i, j) in bonds.unwrap_or(&[]) {
        let _ = uf.union(i, j);
    }
    uf.labels()
}

/// Per fragment label of the target (projectiles left out): its mass.
/// Returned with the largest first, ties to the smaller label, as the
/// engine ranks fragments.
fn rank_fragments(p: &Particles, labels: &[u64]) -> Vec<(u64, f64)> {
    let mut mass: BTreeMap<u64, f64> = BTreeMap::new();
    for (k, &l) in labels.iter().enumerate() {
        if !p.projectile[k] {
            *mass.entry(l).or_default() += p.mass[k];
        }
    }
    let mut v: Vec<(u64, f64)> = mass.into_iter().collect();
    v.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    v
}

/// What the legend column shows.
pub(super) enum LegendSpec {
    Bonds,
    Entries {
        title: String,
        entries: Vec<([u8; 3], String)>,
    },
}

/// Everything drawn for one frame.
pub(super) struct FrameGlyphs {
    pub(super) spheres: Vec<SphereGlyph>,
    pub(super) lines: Vec<LineGlyph>,
    pub(super) legend: LegendSpec,
    pub(super) projectiles: bool,
}

/// Materials of the target (projectiles have their own colour), sorted:
/// their order picks their colours.
pub(super) fn target_materials(p: &Particles) -> BTreeSet<String> {
    (0..p.id.len())
        .filter(|&k| !p.projectile[k])
        .map(|k| p.material[k].clone())
        .collect()
}

/// Glyphs and legend of one frame. `materials` is the sorted list that
/// assigns material colours: the frame's own, or every frame's for an
/// animation, so a colour never changes meaning between frames.
pub(super) fn build_glyphs(
    p: &Particles,
    bonds: Option<&[(usize, usize)]>,
    color: ColorArg,
    sticks: bool,
    materials: &[String],
) -> FrameGlyphs {
    let n = p.id.len();
    let projectiles = p.projectile.iter().any(|&b| b);
    let (colors, legend): (Vec<[u8; 3]>, LegendSpec) = match color {
        ColorArg::Bonds => (
            (0..n)
                .map(|k| render::bond_count_color(p.bonds[k]))
                .collect(),
            LegendSpec::Bonds,
        ),
        ColorArg::Fragment => {
            let labels = fragment_labels(p, bonds);
            let ranked = rank_fragments(p, &labels);
            let largest = ranked.first().map(|r| r.0);
            let total: f64 = ranked.iter().map(|r| r.1).sum();
            let cols = labels
                .iter()
                .map(|&l| render::fragment_color(l, Some(l) == largest))
                .collect();
            let mut entries = Vec::new();
            if let Some(&(l, m)) = ranked.first() {
                let pct = if total > 0.0 { 100.0 * m / total } else { 0.0 };
                entries.push((
                    render::fragment_color(l, true),
                    format!("largest {pct:.1}%"),
                ));
            }
            if let Some(&(l, _)) = ranked.get(1) {
                entries.push((
                    render::fragment_color(l, false),
                    format!("{} others", ranked.len() - 1),
                ));
            }
            let title = match ranked.len() {
                1 => "1 fragment".to_string(),
                k => format!("{k} fragments"),
            };
            (cols, LegendSpec::Entries { title, entries })
        }
        ColorArg::Material => {
            let col = |m: &String| {
                let k = materials.binary_search(m).unwrap_or(0);
                MATERIAL[k % MATERIAL.len()]
            };
            let entries = materials.iter().map(|m| (col(m), m.clone())).collect();
            (
                p.material.iter().map(col).collect(),
                LegendSpec::Entries {
                    title: "material".into(),
                    entries,
                },
            )
        }
    };
    let shrink = if sticks { BALL } else { 1.0 };
    let spheres = (0..n)
        .map(|k| SphereGlyph {
            center: p.pos[k],
            radius: p.radius[k] * shrink,
            color: if p.projectile[k] {
                PROJECTILE
            } else {
                colors[k]
            },
        })
        .collect();
    let lines = match (sticks, bonds) {
        (true, Some(b)) => b
            .iter()
            .map(|&(i, j)| LineGlyph {
                a: p.pos[i],
                b: p.pos[j],
                radius: STICK_RADIUS * p.radius[i].min(p.radius[j]),
                color: STICK,
            })
            .collect(),
        _ => Vec::new(),
    };
    FrameGlyphs {
        spheres,
        lines,
        legend,
        projectiles,
    }
}

/// The box to frame: the target's beads (spheres included), and the
/// projectiles only while they are near it, within half the target's size.
/// A rebounding projectile leaves at tens of m/s, and framing it would
/// shrink the target to a few pixels in every later frame. Also returns how
/// many projectiles are left out of the frame.
pub(super) fn frame_box(p: &Particles) -> (Option<(DVec3, DVec3)>, usize) {
    let sphere = |k: usize| {
        let (c, r) = (p.pos[k], p.radius[k]);
        (c.is_finite() && r.is_finite()).then(|| (c - DVec3::splat(r), c + DVec3::splat(r)))
    };
    let n = p.id.len();
    let target = (0..n)
        .filter(|&k| !p.projectile[k])
        .fold(None, |b, k| union(b, sphere(k)));
    let Some(t) = target else {
        return ((0..n).fold(None, |b, k| union(b, sphere(k))), 0);
    };
    let reach = 0.5 * (t.1 - t.0).max_element();
    let mut b = t;
    let mut left_out = 0;
    for k in (0..n).filter(|&k| p.projectile[k]) {
        let gap = (t.0 - p.pos[k])
            .max(p.pos[k] - t.1)
            .max(DVec3::ZERO)
            .length();
        match sphere(k) {
            Some(s) if gap <= reach => b = (b.0.min(s.0), b.1.max(s.1)),
            _ => left_out += 1,
        }
    }
    (Some(b), left_out)
}

pub(super) fn union(
    a: Option<(DVec3, DVec3)>,
    b: Option<(DVec3, DVec3)>,
) -> Option<(DVec3, DVec3)> {
    match (a, b) {
        (Some(x), Some(y)) => Some((x.0.min(y.0), x.1.max(y.1))),
        (x, None) => x,
        (None, y) => y,
    }
}

/// Wall squares framing `frame` (the box to frame) as the VTK output
/// sizes them: centred on the box centre's foot on each plane, 1.2 times
/// the box's footprint across along the square's edges.
pub(super) fn wall_glyphs(walls: &[(DVec3, DVec3)], frame: (DVec3, DVec3)) -> Vec<PlaneGlyph> {
    let centre = (frame.0 + frame.1) * 0.5;
    let e = frame.1 - frame.0;
    walls
        .iter()
        .filter_map(|&(point, normal)| {
            let n = normal.try_normalize()?;
            let (u, v) = render::plane_axes(n);
            let half = 0.6 * e.dot(u.abs()).max(e.dot(v.abs()));
            Some(PlaneGlyph {
                point: centre - n * n.dot(centre - point),
                normal: n,
                half_size: if half > 0.0 { half } else { 0.5 },
                color: WALL,
                alpha: 0.22,
            })
        })
        .collect()
}

/// A finite wall's outline as thin sticks in the wall colour, their
/// thickness a small fraction of the particles' box so they read at any scale.
pub(super) fn outline_glyphs(segments: &[[DVec3; 2]], frame: (DVec3, DVec3)) -> Vec<LineGlyph> {
    let radius = 0.002 * (frame.1 - frame.0).length().max(1e-12);
    segments
        .iter()
        .map(|&[a, b]| LineGlyph {
            a,
            b,
            radius,
            color: WALL,
        })
        .collect()
}

pub(super) fn plane_box(planes: &[PlaneGlyph]) -> Option<(DVec3, DVec3)> {
    let mut b = None;
    for p in planes {
        let (u, v) = render::plane_axes(p.normal);
        for (a, c) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            let q = p.point + (u * a + v * c) * p.half_size;
            b = union(b, Some((q, q)));
        }
    }
    b
}

/// Projected width and height of a world box in the view.
pub(super) fn screen_extent(b: (DVec3, DVec3), view: ViewArg) -> (f64, f64) {
    let (right, up) = view.screen_axes();
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for i in 0..8 {
        let c = DVec3::new(
            if i & 1 == 0 { b.0.x } else { b.1.x },
            if i & 2 == 0 { b.0.y } else { b.1.y },
            if i & 4 == 0 { b.0.z } else { b.1.z },
        );
        x0 = x0.min(c.dot(right));
        x1 = x1.max(c.dot(right));
        y0 = y0.min(c.dot(up));
        y1 = y1.max(c.dot(up));
    }
    let tiny = 1e-9 * (b.1 - b.0).max_element().max(1e-300);
    ((x1 - x0).max(tiny), (y1 - y0).max(tiny))
}
