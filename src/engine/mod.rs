//! The engine: components, the dense state and the resources systems
//! share, the ordered schedule, the simulation loop, checkpoints and the
//! energy ledger.

pub mod bonds;
pub mod checkpoint;
pub mod components;
pub mod error;
pub mod geom;
pub mod guards;
pub mod ledger;
pub mod order;
pub mod par;
pub mod particles;
pub mod resources;
pub mod schedule;
pub mod signals;
pub mod sim;
pub mod sync;
pub mod testkit;
pub mod threads;
pub mod timestep;
pub mod walls;
