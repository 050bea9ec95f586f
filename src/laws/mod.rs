//! Force laws.
//!
//! A contact between two particles (or a particle and a wall) is one law
//! per slot, evaluated in this order by [`contact::evaluate`]:
//! normal → damping → tangential (frame, accumulate, Coulomb cap) → rolling
//! → twisting. Each slot is a folder whose `mod.rs` holds the slot's trait
//! (what every law of it must provide: force, stored energy, the normal
//! force a cap reads, stiffness and time scale, mixing, validation) and one
//! [`slot!`](crate::slot) line per law; each law is one file. Bonds add the
//! bond slot ([`bond_model`]) and the bond law (`systems/cohesion.rs`);
//! pairwise fields (van der Waals) are [`pair_force::PairLaw`]s.
//! `docs/architecture.md` walks through adding a law.

pub mod bond_model;
pub mod check;
pub mod contact;
pub mod damping;
pub mod frame;
pub mod gravity;
pub mod materials;
pub mod normal;
pub mod pair_force;
pub mod rolling;
pub mod rt;
pub mod slot;
pub mod tangential;
pub mod twisting;
