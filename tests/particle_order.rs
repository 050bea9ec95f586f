//! `neighbour.order`: particles sorted by cell sit
//! near their neighbours in memory, and nothing a user reads changes but
//! round-off: the outputs list particles and bonds by id either way.
//! (Thread-count determinism of sorted scenes: tests/determinism.rs, whose
//! 10⁴-particle beds sort under `Auto`; checkpoint/restart:
//! tests/checkpoint.rs `resumed_run_is_bit_identical_with_particles_sorted_by_cell`.)

mod common;
use sinter::io::output::{ParticleExtras, bonds_csv, particles_csv};

/// A bonded block hit by a projectile on a floor, under gravity, with
/// rolling and twisting: contacts, bonds, walls and breaks all in play.
fn block(order: &str) -> String {
    format!(
        r#"(
    run: (duration: Steps(1000000), dt: Auto(steps_per_collision: 50)),
    neighbour: (order: {order}),
    materials: {{
        "glass": (density: 2500.0, normal: Linear(k_n: 5.91e4), damping: Coefficient(1.16),
                  tangential: Spring(mu_s: 0.14, c_t: 1.3), rolling: ConstantTorque(mu_r: 0.1), twisting: ConstantTorque(mu_t: 0.05)),
        "hard": (density: 2500.0, normal: Linear(k_n: 3.5e6), damping: Restitution(0.4)),
    }},
    pairs: [(materials: ("glass", "hard"), normal: Linear(k_n: 3.5e6), damping: Restitution(0.4),
             tangential: Spring(mu_s: 0.14, c_t: 1.3))],
    effects: [Contact, WallContact, Cohesion, Gravity(g: (0.0, 0.0, -9.81)), FragmentLabel()],
    bodies: [(name: "block", material: "glass", contract: 0.1, bonds: (youngs: Gaussian(mean: 4e6, std: 1e6, min: 2e6, max: 6e6)),
              source: Lattice(radius: 2.4e-3, origin: (0.0, 0.0, 2.4e-3), counts: (7, 6, 4)))],
    walls: [(name: "floor", point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0), material: "glass")],
    projectiles: [(material: "hard", radius: 1.535e-3, speed: 60.0, target: "block", aim: (1e-3, -2e-3))],
)"#
    )
}

fn run(order: &str, steps: u64) -> sinter::engine::sim::Simulation {
    let mut s = common::sim(&block(order));
    s.prime().unwrap();
    for _ in 0..steps {
        s.step().unwrap();
    }
    s
}

/// Column `c` of a CSV's rows.
fn column(csv: &str, c: usize) -> Vec<String> {
    csv.lines()
        .skip(1)
        .map(|l| l.split(',').nth(c).unwrap().to_string())
        .collect()
}

#[test]
fn a_sorted_scene_lists_the_same_particles_and_bonds_as_in_id_order() {
    let steps = 400;
    let (a, b) = (run("Id", steps), run("Cells", steps));
    assert!(a.res.state.in_id_order());
    // The block's own particles, not just the projectile, must move.
    let st = &b.res.state;
    let block: Vec<u64> = (0..st.len())
        .filter(|&k| !st.projectile[k])
        .map(|k| st.id[k])
        .collect();
    assert!(
        block.windows(2).any(|w| w[0] > w[1]),
        "the block's slots must not be in id order"
    );
    assert!(
        !b.res.bonds.breaks.is_empty(),
        "the projectile must have broken bonds by now"
    );
    // The same particles, row by row, in id order.
    let (pa, pb) = (
        particles_csv(&a.res, &ParticleExtras::default()),
        particles_csv(&b.res, &ParticleExtras::default()),
    );
    assert_eq!(
        column(&pa, 0),
        column(&pb, 0),
        "rows must list the same ids"
    );
    let ids: Vec<u64> = column(&pa, 0).iter().map(|s| s.parse().unwrap()).collect();
    assert!(ids.windows(2).all(|w| w[0] < w[1]), "rows in id order");
    // Only round-off differs: each particle sums its contacts' forces in
    // rank order instead of id order (a few ulp a step), and over 400
    // steps of a bonded block hit at 60 m/s that stays far below a
    // nanometre on the block's centimetre.
    for c in 1..=3 {
        for (x, y) in column(&pa, c).iter().zip(column(&pb, c)) {
            let (x, y): (f64, f64) = (x.parse().unwrap(), y.parse().unwrap());
            assert!((x - y).abs() < 1e-9, "column {c}: {x} vs {y}");
        }
    }
    // Spins too: the constant-torque rolling and twisting impulses run as
    // one sweep in id order, whatever order the slots are in (in rank
    // order a stopping impulse would see other spins: a first-order change).
    for c in 7..=9 {
        for (x, y) in column(&pa, c).iter().zip(column(&pb, c)) {
            let (x, y): (f64, f64) = (x.parse().unwrap(), y.parse().unwrap());
            assert!(
                (x - y).abs() < 1e-7 * x.abs().max(1.0),
                "column {c}: {x} vs {y}"
            );
        }
    }
    // The same bonds, in the same rows, lower id first, with the same fates.
    let (ba, bb) = (bonds_csv(&a.res), bonds_csv(&b.res));
    for c in [0, 1, 10] {
        assert_eq!(column(&ba, c), column(&bb, c), "bonds.csv column {c}");
    }
    let breaks = |s: &sinter::engine::sim::Simulation| {
        let mut v: Vec<(u64, u64, u64)> = s
            .res
            .bonds
            .breaks
            .iter()
            .map(|e| (e.step, e.id_a, e.id_b))
            .collect();
        v.sort_unstable();
        v
    };
    assert_eq!(
        breaks(&a),
        breaks(&b),
        "the same bonds break at the same steps"
    );
    assert!(
        breaks(&b).iter().all(|e| e.1 < e.2),
        "break events name the lower id first"
    );
    let frag = |s: &sinter::engine::sim::Simulation| {
        sinter::systems::fragment_label::label(&s.res, sinter::systems::fragment_label::Link::Bonds)
            .list
            .len()
    };
    assert_eq!(frag(&a), frag(&b));
}

/// Every rebuild carries each contact's history over by key, walls' too
/// (by rank and wall): so a smaller skin, with many more rebuilds, changes
/// nothing, also when slots are not in id order. A falling bed of 2000
/// beads with friction, sorted by cell, on its floor and side walls.
#[test]
fn a_sorted_scene_keeps_every_contact_history_across_rebuilds() {
    let bed = |skin: &str| {
        let mut s = common::sim_with(
            &sinter::tools::bench::bed_scene(2000, false),
            &["bodies[0].source.speed=2.0", "neighbour.order=Cells", skin],
        );
        s.prime().unwrap();
        for _ in 0..600 {
            s.step().unwrap();
        }
        assert!(!s.res.state.in_id_order());
        s
    };
    let (a, b) = (bed("neighbour.skin=0.3"), bed("neighbour.skin=0.02"));
    assert!(
        b.res.diag.neighbour_rebuilds > 3 * a.res.diag.neighbour_rebuilds.max(1),
        "{} against {} rebuilds",
        b.res.diag.neighbour_rebuilds,
        a.res.diag.neighbour_rebuilds
    );
    let walls = b
        .res
        .contacts
        .wall_pairs
        .hist
        .iter()
        .filter(|h| h.active)
        .count();
    let pairs = b
        .res
        .contacts
        .pairs
        .hist
        .iter()
        .filter(|h| h.active)
        .count();
    assert!(
        walls > 20 && pairs > 100,
        "{walls} wall and {pairs} particle contacts"
    );
    let csv =
        |s: &sinter::engine::sim::Simulation| particles_csv(&s.res, &ParticleExtras::default());
    assert!(csv(&a) == csv(&b), "particles.csv depends on the skin");
}

/// What the order is for: on particles listed in random order, the pairs
/// the kernels read are close together in memory once sorted, and far
/// apart in id order. Mean slot distance |i − j| of the listed pairs.
#[test]
fn sorting_brings_the_pairs_of_a_shuffled_state_close_in_memory() {
    let dir = std::env::temp_dir().join(format!("sinter-order-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let side = 12usize;
    let mut rows: Vec<String> = Vec::new();
    for x in 0..side {
        for y in 0..side {
            for z in 0..side {
                let p = [x, y, z].map(|c| c as f64 * 4.78e-3);
                rows.push(format!("{},{},{},0.0024", p[0], p[1], p[2]));
            }
        }
    }
    // A fixed shuffle (an LCG's Fisher–Yates): the rows in random order.
    let mut r = 12345u64;
    for i in (1..rows.len()).rev() {
        r = r
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        rows.swap(i, (r >> 33) as usize % (i + 1));
    }
    let csv = dir.join("state.csv");
    std::fs::write(&csv, format!("x,y,z,radius\n{}\n", rows.join("\n"))).unwrap();
    let spread = |order: &str| {
        let text = format!(
            r#"(
    run: (duration: Steps(10), dt: Auto(steps_per_collision: 50)),
    neighbour: (order: {order}),
    materials: {{ "glass": (density: 2500.0, normal: Linear(k_n: 5.91e4), damping: Coefficient(1.16)) }},
    effects: [Contact],
    bodies: [(name: "block", material: "glass", source: Csv("{}"))],
)"#,
            csv.display()
        );
        let mut s = common::sim(&text);
        s.prime().unwrap();
        let pl = &s.res.contacts.pairs;
        assert!(pl.len() > 3 * side * side * side / 2, "pairs {}", pl.len());
        assert!(
            pl.key.windows(2).all(|w| w[0] < w[1]),
            "pairs sorted by key"
        );
        let d: f64 =
            pl.i.iter()
                .zip(&pl.j)
                .map(|(&i, &j)| (j as f64 - i as f64).abs())
                .sum();
        d / pl.len() as f64
    };
    let (id, sorted) = (spread("Id"), spread("Cells"));
    // In id order a partner is anywhere (~n/3 away on average); sorted,
    // partners sit in the same, the next row or the next layer of cells.
    assert!(id > 300.0, "id order: mean slot distance {id}");
    assert!(
        sorted < id / 4.0,
        "sorted: {sorted} against {id} in id order"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
