//! # sinter — soft-sphere DEM with cohesive bonds
//!
//! sinter simulates cohesive granular bodies: soft spheres in contact
//! (SSDEM, Schwartz, Richardson & Michel 2012), held together by breakable
//! bonds (Schwartz, Michel & Richardson 2013), hit by projectiles, squeezed
//! between walls, torn into fragments.
//!
//! ## The step pipeline
//! A scene (RON) names the effects it needs; each becomes a system, and only
//! those run. Every step runs, in this order:
//! 1. `drift` — gather entities into dense arrays; v ← v + (h/2)a; x ← x + h v;
//!    predicted velocity v + (h/2)a for the dashpots; walls move.
//! 2. `neighbour_search` — cell grid + Verlet skin; rebuilt only when something
//!    moved half a skin; contact history carried over by pair key.
//! 3. Force stage, in registry order: `contact`, `wall_contact`, `cohesion`,
//!    other pair laws, `gravity`.
//! 4. `bond_break` — breaks decided during the force stage take effect.
//! 5. `kick` — v ← v + (h/2)a; constant-torque rolling/twisting impulses;
//!    numerical guards; write back to the entities.
//! 6. `fragment_label` (when asked), `output`.
//!
//! ## The determinism promise
//! Same scene and seed ⇒ bit-identical results for any thread count and after
//! a checkpoint/restart. Particles sit in slots in rank order (`ParticleId`
//! order, or by cell through the initial state:
//! `neighbour.order`, `engine::order`); pair lists are sorted by pair key,
//! built from ranks; each pair is evaluated once and per-particle sums
//! always run over partners in ascending rank order (a serial scatter for
//! small scenes, a CSR gather for large ones — same numbers, same order);
//! chunk sizes are constants; random draws are keyed by (ids, seed).

pub mod analysis;
pub mod cli;
pub mod engine;
pub mod io;
pub mod laws;
pub mod scene;
pub mod tools;

// `systems/` is a top-level folder of the same crate: a separate crate would
// form a cycle (the CLI in src/ needs systems, systems need the core).
#[path = "../systems/mod.rs"]
pub mod systems;
