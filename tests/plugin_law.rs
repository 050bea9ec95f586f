//! The law of docs/architecture.md's walkthrough, `Dmt`, run as a user
//! would: a scene names it in a material's normal slot, and two beads pulled
//! apart obey its closed forms (docs/physics.md §9).
//!
//! DMT: F = (4/3) E* √R* δ^{3/2} − 2π w R* while the spheres overlap. Two
//! beads start at the overlap δ₀ where the two terms cancel, moving apart
//! at v₀ with no damping. Leaving the contact costs the work
//! W = ∫₀^δ₀ (2π w R* − (4/3) E* √R* δ^{3/2}) dδ = 0.6 × 2π w R* δ₀, so the
//! pair leaves at v = √(v₀² − 2W/μ), and the largest pull it feels is
//! 2π w R*, reached at the moment they separate.

mod common;
use common::*;

const E: f64 = 1.0e7;
const NU: f64 = 0.3;
const W: f64 = 0.05;

#[test]
fn the_walkthrough_law_pulls_off_at_2_pi_w_r_and_books_the_adhesion_work() {
    let r_star = R / 2.0;
    let e_star = 1.0 / (2.0 * (1.0 - NU * NU) / E);
    let pull_off = 2.0 * std::f64::consts::PI * W * r_star;
    // (4/3) E* √R* δ₀^{3/2} = pull-off.
    let d0 = (pull_off / (4.0 / 3.0 * e_star * r_star.sqrt())).powf(2.0 / 3.0);
    let mu = bead_mass() / 2.0;
    let work = 0.6 * pull_off * d0;
    // Fast enough to escape: twice the speed that would just stop at touching.
    let v_escape = (2.0 * work / mu).sqrt();
    let v0 = 2.0 * v_escape;
    let x0 = R - 0.5 * d0;
    // About 2000 steps across δ₀, so the last sampled overlap is tiny.
    let h = d0 / v0 / 2000.0;
    let text = format!(
        r#"(
        run: (duration: Steps(10000000), dt: Fixed({h}), energy_ledger: true),
        materials: {{ "bead": (density: {RHO}, normal: Dmt(youngs: {E}, poisson: {NU}, work_of_adhesion: {W}), damping: Undamped) }},
        effects: [Contact],
        bodies: [(material: "bead", source: Spheres([
            (position: (-{x0}, 0.0, 0.0), radius: {R}, velocity: ({vl}, 0.0, 0.0)),
            (position: ({x0}, 0.0, 0.0), radius: {R}, velocity: ({vr}, 0.0, 0.0)),
        ]))],
    )"#,
        vl = -0.5 * v0,
        vr = 0.5 * v0,
    );
    let mut s = sim(&text);
    s.prime().unwrap();
    let overlap = |s: &sinter::engine::sim::Simulation| {
        2.0 * R - (s.res.state.dy[1].pos - s.res.state.dy[0].pos).length()
    };
    let mut max_pull = 0.0f64;
    let mut steps = 0;
    while overlap(&s) > 0.0 {
        s.step().unwrap();
        max_pull = max_pull.max(-s.res.state.dy[1].force.x);
        steps += 1;
        assert!(steps < 100_000, "the beads never separated");
    }
    s.step().unwrap();
    let v = s.res.state.dy[1].vel.x - s.res.state.dy[0].vel.x;
    let v_expected = (v0 * v0 - 2.0 * work / mu).sqrt();
    // The sampled pull misses the last Hertz term at the smallest sampled
    // overlap (δ₀/2000 ⇒ (1/2000)^{3/2} of the pull-off) and the leapfrog's
    // O(h²) error: 0.1 % is loose for both and far tighter than any
    // plausible mistake (a LAMMPS-style 4πγR with γ = w would be 2×).
    assert!(
        (max_pull / pull_off - 1.0).abs() < 1e-3,
        "largest pull {max_pull:e} N vs 2πwR* = {pull_off:e} N"
    );
    assert!(
        (v / v_expected - 1.0).abs() < 1e-3,
        "leaves at {v} m/s, expected {v_expected} (v0 {v0}, adhesion work {work:e} J)"
    );
    // The ledger closes: the adhesion work went into the contact's stored
    // energy and came back out as the pair left, so nothing is unaccounted.
    // Measured: 2.4e-6 of the initial kinetic energy, the leapfrog's error
    // with ~2000 steps across the contact (a booking mistake would be of
    // the order of the adhesion work, 1/4 of it).
    let l = sinter::engine::ledger::report(&mut s.res);
    assert!(
        l.residual.abs() < 1e-5 * 0.5 * mu * v0 * v0,
        "ledger residual {:e} J",
        l.residual
    );
}

/// A scene naming the law with a field it does not have is refused with the
/// field named, as for every slot.
#[test]
fn the_walkthrough_law_refuses_a_bad_parameter_at_its_line() {
    let text = r#"(
        run: (duration: Steps(10), dt: Fixed(1e-6)),
        materials: { "bead": (density: 2500.0,
            normal: Dmt(youngs: 1e7, poisson: 0.7, work_of_adhesion: 0.05)) },
        effects: [Contact],
        bodies: [(material: "bead", source: Spheres([(position: (0.0, 0.0, 0.0), radius: 1e-3)]))],
    )"#;
    let e = match sinter::scene::load_str(std::path::Path::new("bad.ron"), text, &[]) {
        Ok(_) => panic!("a Poisson ratio of 0.7 was accepted"),
        Err(e) => e.to_string(),
    };
    assert!(
        e.contains("bad.ron:4:") && e.contains("poisson"),
        "error does not locate the field: {e}"
    );
}
