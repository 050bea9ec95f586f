//! The energy ledger: what is stored, what came in, what went out.
//!
//! Stored: kinetic (translational, rotational) and elastic energy of every
//! spring kind at the current state. In: the work of moving walls, driven
//! particles and gravity. Out: the dissipation of every damping and friction
//! term, the stored energy that vanished with broken bonds and the energy
//! a JKR neck held when it snapped off. The powers
//! are integrated by the trapezoid rule over force evaluations (`kick`), the
//! constant-torque impulses are booked exactly, so the residual
//! (stored − initial) − in + out is the integrator's own error: O(h²) and
//! bounded for conservative runs.
//!
//! History springs (tangential, β rolling/twisting) book their dissipation as
//! the work done on them minus the change of their stored energy; a spring
//! reset by a break is counted once, as released energy. That work is
//! summed per step along each spring's own increment, ½ k (S_old + S_new)·ΔS
//! while it sticks (exactly the change of ½ k |S|², so a stuck spring books
//! no slip) and F_cap·ΔS while it slides, not integrated as a power: the
//! trapezoid of F·u over predicted velocities drifts by O(h³) per unit time
//! and books that drift as (possibly negative) slip.

use crate::engine::resources::{EnergyLedger, Resources};

/// Energy that vanished with broken bonds, per stored-energy kind, so the
/// history-spring dissipation does not count it a second time.
#[derive(Debug, Default, Clone, Copy, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct Removed {
    pub tangential: f64,
    pub rolling: f64,
    pub twisting: f64,
}

/// Kinetic energies (translational, rotational) of the synchronised state,
/// summed in slot order.
pub fn kinetic(res: &Resources) -> (f64, f64) {
    let st = &res.state;
    let mut t = 0.0;
    let mut r = 0.0;
    for k in 0..st.len() {
        let d = &st.dy[k];
        t += 0.5 * st.mass[k] * d.vel.length_squared();
        r += 0.5 * st.inertia[k] * d.omega.length_squared();
    }
    (t, r)
}

/// Build the ledger for the current (synchronised) state.
pub fn report(res: &mut Resources) -> EnergyLedger {
    let (kt, kr) = kinetic(res);
    let l = &mut res.energy.ledger;
    let el = res.energy.elastic;
    let e0 = l.initial_elastic;
    let int = l.int;
    let rm = l.removed;
    let mut out = EnergyLedger {
        kinetic_translational: kt,
        kinetic_rotational: kr,
        elastic_normal: el.normal,
        elastic_tangential: el.tangential,
        elastic_rolling: el.rolling,
        elastic_twisting: el.twisting,
        elastic_bond: el.bond,
        elastic_other: el.other,
        potential_gravity: el.gravity,
        work_walls: int.walls,
        work_prescribed: int.prescribed,
        work_gravity: int.gravity,
        work_external: int.external,
        dissipated_normal_damping: int.normal_damping,
        dissipated_tangential_damping: int.tangential_damping,
        dissipated_sliding: int.spring_work - (el.tangential - e0.tangential) - rm.tangential,
        dissipated_rolling: int.rolling_damping + int.rolling_spring_work
            - (el.rolling - e0.rolling)
            - rm.rolling
            + l.rolling_impulse,
        dissipated_twisting: int.twisting_damping + int.twisting_spring_work
            - (el.twisting - e0.twisting)
            - rm.twisting
            + l.twisting_impulse,
        dissipated_bond_damping: int.bond_damping,
        dissipated_other: int.other_total,
        released_at_breaks: l.released_at_breaks,
        dissipated_snap_off: l.snap_off,
        initial_total: l.initial_total,
        ..Default::default()
    };
    let total = out.total();
    l.max_kinetic = l.max_kinetic.max(kt + kr);
    out.residual = total - out.initial_total - out.work() + out.dissipated();
    out.scale = out
        .initial_total
        .abs()
        .max(l.max_kinetic)
        .max(
            out.work_walls.abs()
                + out.work_prescribed.abs()
                + out.work_gravity.abs()
                + out.work_external.abs(),
        )
        .max(out.dissipated().abs());
    out.relative_residual = if out.scale > 0.0 {
        out.residual / out.scale
    } else {
        0.0
    };
    out.energy_in_play =
        l.max_kinetic + out.work_walls.abs() + out.work_prescribed.abs() + out.work_gravity.abs();
    out.residual_in_play = if out.energy_in_play > 0.0 {
        out.residual / out.energy_in_play
    } else {
        0.0
    };
    out
}

/// Record the initial state after the priming pass.
pub fn initialise(res: &mut Resources) {
    let (kt, kr) = kinetic(res);
    let el = res.energy.elastic;
    res.energy.ledger.initial_elastic = el;
    res.energy.ledger.initial_total = kt
        + kr
        + el.normal
        + el.tangential
        + el.rolling
        + el.twisting
        + el.bond
        + el.other
        + el.gravity;
    res.energy.ledger.max_kinetic = kt + kr;
}
