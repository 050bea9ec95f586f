//! Scheduled systems, one file each; file stem == schedule name == timer label.
//!
//! The step, in order (see the crate docs for the why of each position):
//! 1. `drift` — gather entities into the dense arrays, first half-kick, drift, move walls;
//! 2. `neighbour_search` — cell grid + Verlet skin, rebuilt only when needed;
//! 3. force stage, in registry order below: `contact`, `wall_contact`,
//!    `cohesion`, `van_der_waals`, …, `gravity`;
//! 4. `bond_break` — apply the breaks the force stage decided;
//! 5. `kick` — second half-kick, constant-torque rolling/twisting impulses,
//!    numerical guards, write back to the entities;
//! 6. `fragment_label` (when asked for), then `output`.
//!
//! **Adding a force law** = one file here with `pub struct Spec` (its RON
//! parameters) and `pub fn build(&Spec, &BuildCtx) -> Result<Box<dyn System>, BuildError>`,
//! plus one line in `registry!` below. Nothing else is edited: the RON
//! variant, the schedule slot and the timer label all come from that line.
//! A law that makes particles collide (with each other or with walls) says
//! so on that line, `[Particles]` / `[Walls]`, so the time-step analysis
//! resolves its collision time.

// Engine systems, scheduled by the engine itself; and, not systems but
// what chooses them, the assembly and the time-step analysis it resolves
// the step with (both read the scene and ask the systems).
pub mod assemble;
pub mod bond_break;
pub mod drift;
pub mod kick;
pub mod neighbour_search;
pub mod output;
pub mod stop_when;
#[cfg(test)]
pub(crate) mod testkit;
pub mod timestep;

use crate::engine::schedule::System;

/// Why an effect of the scene cannot be built: the message names the
/// effect's field and what would be valid; the assembly puts the effect's
/// place (`effects[k]`) and the file's line:column in front. Callers only
/// report it, so it carries the sentence and nothing to match on.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{0}")]
pub struct BuildError(pub String);

impl From<String> for BuildError {
    fn from(m: String) -> BuildError {
        BuildError(m)
    }
}

impl From<&str> for BuildError {
    fn from(m: &str) -> BuildError {
        BuildError(m.to_owned())
    }
}

/// What a system builder may look at.
pub struct BuildCtx<'a> {
    pub scene: &'a crate::scene::schema::Scene,
    pub res: &'a crate::engine::resources::Resources,
    /// The resolved time step(s).
    pub dt: &'a crate::engine::timestep::DtAnalysis,
}

macro_rules! registry {
    ( $( $variant:ident $( ( $spec:ty ) )? => $module:ident $( [ $( $collides:ident ),* ] )? ),* $(,)? ) => {
        $( pub mod $module; )*

        /// The effects a scene can name (RON enum variants). Their order here
        /// is their order inside a stage.
        #[derive(Debug, Clone, serde::Deserialize, serde::Serialize)]
        pub enum Effect {
            $( $variant $( ($spec) )? ),*
        }

        impl Effect {
            /// Build the system for this effect.
            pub fn build(&self, ctx: &BuildCtx) -> Result<Box<dyn System>, BuildError> {
                let e = self;
                $( registry!(@try e, ctx, $variant, $module $(, $spec)?); )*
                unreachable!("every effect variant is registered")
            }

            /// Registry index (defines order within a stage).
            pub fn order(&self) -> usize {
                let e = self;
                let mut k = 0usize;
                $( if registry!(@is e, $variant $(, $spec)?) { return k; } k += 1; )*
                let _ = k;
                unreachable!("every effect variant is registered")
            }

            /// The contacts whose collision times this effect brings into
            /// play, which `Auto` and `Staged` steps must resolve: declared
            /// on the effect's registry line, so the step never depends on
            /// what a system is called.
            pub fn collides(&self) -> &'static [crate::engine::schedule::Collides] {
                let e = self;
                $( if registry!(@is e, $variant $(, $spec)?) {
                    return &[ $( $( crate::engine::schedule::Collides::$collides ),* )? ];
                } )*
                unreachable!("every effect variant is registered")
            }

            /// The RON name of every registered effect.
            pub fn all_names() -> &'static [&'static str] {
                &[ $( stringify!($variant) ),* ]
            }
        }
    };
    (@try $e:ident, $ctx:ident, $variant:ident, $module:ident, $spec:ty) => {
        if let Effect::$variant(p) = $e {
            return $module::build(p, $ctx);
        }
    };
    (@try $e:ident, $ctx:ident, $variant:ident, $module:ident) => {
        if let Effect::$variant = $e {
            return $module::build(&Default::default(), $ctx);
        }
    };
    (@is $e:ident, $variant:ident, $spec:ty) => { matches!($e, Effect::$variant(_)) };
    (@is $e:ident, $variant:ident) => { matches!($e, Effect::$variant) };
}

registry! {
    Contact => contact [Particles],
    WallContact => wall_contact [Walls],
    Cohesion => cohesion,
    VanDerWaals(van_der_waals::Spec) => van_der_waals,
    Tether(tether::Spec) => tether,
    Mould(mould::Spec) => mould,
    Gravity(gravity::Spec) => gravity,
    SelfGravity(self_gravity::Spec) => self_gravity,
    SpinUp(spin_up::Spec) => spin_up,
    FragmentLabel(fragment_label::Spec) => fragment_label,
}
