//! The slot registry macro: one line per law.
//!
//! A slot (normal, damping, tangential, rolling, twisting) is a list of laws,
//! each a module with
//! - `Spec`: the law's RON parameters for one material (serde,
//!   `deny_unknown_fields`, every field documented with its unit),
//! - `Law`: the law as resolved for one material pair,
//! - `fn mix(a: &Spec, b: &Spec, ctx: &MixCtx) -> Result<Law, MixError>`: the
//!   mixing rule for unlike materials (like pairs call it with `a == b`),
//! - `fn pair(s: &Spec, ctx: &MixCtx) -> Result<Law, MixError>`: the law of an
//!   explicit `pairs` entry,
//! - `fn problems(s: &Spec) -> Vec<(&'static str, String)>`: parameter
//!   validation, as (field relative to the slot, message) so the loader can
//!   locate each error at its line:column,
//! - an `impl` of the slot's trait on `Law` (its force, stored energy, the
//!   normal force a cap reads, its stiffness and time scale, …).
//!
//! [`slot!`] turns the list into the RON enum users write (`Spec` enum, the
//! variant name is the keyword), the resolved enum the kernel matches on (no
//! virtual call per pair: each arm is a direct, inlinable call), and the
//! dispatch of every trait method. Adding a law is its file plus one line in
//! the slot's `slot!` list.

/// Why a slot gives no law for a material pair (the material table puts
/// the slot's path in front of the message).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MixError {
    /// The two materials name different laws in the slot (or, in a strict
    /// slot, one names none).
    #[error(
        "the two materials use different laws ({a} and {b}); add a `pairs` entry that gives this slot"
    )]
    DifferentLaws { a: &'static str, b: &'static str },
    /// The law cannot be formed for this pair: it needs a law another slot
    /// does not give, or the materials set one of its options differently.
    #[error("{0}")]
    Law(std::borrow::Cow<'static, str>),
}

impl From<&'static str> for MixError {
    fn from(m: &'static str) -> MixError {
        MixError::Law(m.into())
    }
}

impl From<String> for MixError {
    fn from(m: String) -> MixError {
        MixError::Law(m.into())
    }
}

/// Per-slot context for mixing: the two materials' full specs (a law may
/// read another slot's parameters, e.g. Mindlin reads Hertz's moduli) and the
/// pair's already-resolved normal law (a tangential spring defaults to 2/7
/// of its stiffness).
pub struct MixCtx<'a> {
    pub a: &'a crate::laws::materials::MaterialSpec,
    pub b: &'a crate::laws::materials::MaterialSpec,
    /// The specs the pair's normal law came from: the two materials', or an
    /// explicit `pairs` entry's twice.
    pub normal_specs: (
        &'a crate::laws::normal::NormalSpec,
        &'a crate::laws::normal::NormalSpec,
    ),
    /// The pair's resolved normal law (None while the normal slot itself is mixed).
    pub normal: Option<&'a crate::laws::normal::Normal>,
    /// The pair's resolved tangential law (for the twisting laws that scale with it).
    pub tangential: Option<&'a crate::laws::tangential::Tangential>,
}

/// Generate a slot's enums and dispatch. Syntax:
///
/// ```ignore
/// slot! {
///     /// docs of the RON enum
///     spec NormalSpec, law Normal, none: (), strict: false, // `none: (Frictionless)` for a law-less variant
///     laws {
///         Linear => linear,
///         Hertz => hertz,
///     }
///     dispatch {
///         fn force(g: &Geom) -> NormalForce = (g);   // `&self` is implied
///     }
/// }
/// ```
/// Each `Variant => module` line makes `Variant(module::Spec)` in the RON
/// enum (written `Variant(field: value, …)`) and `Variant(module::Law)` in
/// the resolved one. `none` names an optional parameterless variant (`None`,
/// `Frictionless`, `Undamped`) that resolves to `Option::None`.
#[macro_export]
macro_rules! slot {
    (
        $(#[$meta:meta])*
        spec $Spec:ident, law $Law:ident, none: ( $($none:ident)? ), strict: $strict:literal,
        laws { $( $(#[$vmeta:meta])* $variant:ident => $module:ident ),* $(,)? }
        dispatch { $($methods:tt)* }
    ) => {
        $( pub mod $module; )*

        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, serde::Serialize)]
        pub enum $Spec {
            $( $none, )?
            $( $(#[$vmeta])* $variant($module::Spec), )*
        }

        $crate::slot!(@default $Spec $($none)?);

        /// The law of one material pair, as the kernel evaluates it.
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub enum $Law {
            $( $variant($module::Law), )*
        }

        impl $Spec {
            /// The RON keyword of this variant.
            pub fn name(&self) -> &'static str {
                match self {
                    $( $Spec::$none => stringify!($none), )?
                    $( $Spec::$variant(_) => stringify!($variant), )*
                }
            }

            /// Every keyword of the slot.
            pub fn all_names() -> &'static [&'static str] {
                &[ $( stringify!($none), )? $( stringify!($variant), )* ]
            }

            /// Field-relative parameter problems.
            pub fn problems(&self) -> Vec<(&'static str, String)> {
                match self {
                    $( $Spec::$none => Vec::new(), )?
                    $( $Spec::$variant(s) => $module::problems(s), )*
                }
            }

            /// Whether this is the law-less variant.
            #[allow(unreachable_patterns)]
            pub fn is_none(&self) -> bool {
                match self {
                    $( $Spec::$none => true, )?
                    _ => false,
                }
            }

            /// The pair law of two materials' specs: the same law mixed by its
            /// own rule, or an error. A law-less side makes the pair law-less
            /// (a frictionless side, a side without rolling resistance) unless
            /// the slot is `strict` (damping: undamped with damped is an error).
            #[allow(unreachable_patterns)]
            pub fn mix(a: &$Spec, b: &$Spec, ctx: &$crate::laws::slot::MixCtx) -> Result<Option<$Law>, $crate::laws::slot::MixError> {
                let (an, bn) = (a.is_none(), b.is_none());
                if an || bn {
                    return if (an && bn) || !$strict {
                        Ok(None)
                    } else {
                        Err($crate::laws::slot::MixError::DifferentLaws { a: a.name(), b: b.name() })
                    };
                }
                match (a, b) {
                    $( ($Spec::$variant(x), $Spec::$variant(y)) => $module::mix(x, y, ctx).map(|l| Some($Law::$variant(l))), )*
                    _ => Err($crate::laws::slot::MixError::DifferentLaws { a: a.name(), b: b.name() }),
                }
            }

            /// The law of an explicit `pairs` entry.
            pub fn pair(&self, ctx: &$crate::laws::slot::MixCtx) -> Result<Option<$Law>, $crate::laws::slot::MixError> {
                match self {
                    $( $Spec::$none => Ok(None), )?
                    $( $Spec::$variant(s) => $module::pair(s, ctx).map(|l| Some($Law::$variant(l))), )*
                }
            }
        }

        $crate::slot!(@methods $Law [$($variant)*] $($methods)*);
    };

    (@default $Spec:ident $none:ident) => {
        impl Default for $Spec {
            fn default() -> Self {
                $Spec::$none
            }
        }
    };
    (@default $Spec:ident) => {};

    (@methods $Law:ident [$($variant:ident)*]) => {};
    (@methods $Law:ident [$($variant:ident)*]
        $(#[$m:meta])* fn $name:ident ( $($p:tt)* ) -> $ret:ty = $call:tt; $($rest:tt)*
    ) => {
        impl $Law {
            $(#[$m])*
            #[inline(always)]
            pub fn $name(&self, $($p)*) -> $ret {
                match self {
                    $( $Law::$variant(l) => l.$name $call, )*
                }
            }
        }
        $crate::slot!(@methods $Law [$($variant)*] $($rest)*);
    };
}
