//! Force laws: the contact-model slots, the material-pair table and the
//! pair-law plumbing.

pub mod contact;
pub mod frame;
pub mod gravity;
pub mod materials;
pub mod pair_force;
pub mod rolling;
