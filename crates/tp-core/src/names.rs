//! Option names: the one spelling of each setting's values.
//!
//! The CLI, the Python API and the error messages all spell an option's values the way its
//! [`OptionName`] implementation does: [`std::str::FromStr`] parses exactly those names and
//! [`std::fmt::Display`] prints them, so that a value printed by tpkit can be passed back to it.
//! An unknown value is an [`UnknownName`] error that lists the valid ones.
//!
//! ```
//! use tp_core::names::OptionName;
//! use tp_core::hull::HullKind;
//! let k: HullKind = "cno".parse().unwrap();
//! assert_eq!(k.name(), "cno");
//! let e = "cone".parse::<HullKind>().unwrap_err();
//! assert!(e.to_string().contains("snnn, ino, irno, cno"), "{e}");
//! ```

/// A value that is not one of an option's names.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown {what} `{got}`; expected one of: {}", .valid.join(", "))]
pub struct UnknownName {
    /// The option ("hull kind", "objective", …).
    pub what: &'static str,
    /// The value given.
    pub got: String,
    /// Every valid name.
    pub valid: &'static [&'static str],
}

/// An enum whose values have one name each (the Python API's strings).
pub trait OptionName: Sized {
    /// What the option is called in messages.
    const WHAT: &'static str;
    /// Every name, in declaration order.
    const NAMES: &'static [&'static str];
    /// This value's name.
    fn name(&self) -> &'static str;
    /// The value called `s`.
    ///
    /// # Errors
    /// [`UnknownName`] listing [`Self::NAMES`].
    fn from_name(s: &str) -> Result<Self, UnknownName>;
}

/// The [`UnknownName`] error of option `T` for the value `got`.
pub fn unknown<T: OptionName>(got: &str) -> UnknownName {
    UnknownName { what: T::WHAT, got: got.to_string(), valid: T::NAMES }
}

/// Implements [`OptionName`], `FromStr` and `Display` for an enum of unit variants from one table
/// of `"name" => Variant` pairs.
#[macro_export]
macro_rules! option_names {
    ($ty:ident, $what:literal, { $($name:literal => $variant:ident),+ $(,)? }) => {
        impl $crate::names::OptionName for $ty {
            const WHAT: &'static str = $what;
            const NAMES: &'static [&'static str] = &[$($name),+];
            fn name(&self) -> &'static str {
                match self {
                    $($ty::$variant => $name),+
                }
            }
            fn from_name(s: &str) -> ::std::result::Result<Self, $crate::names::UnknownName> {
                match s {
                    $($name => Ok($ty::$variant),)+
                    _ => Err($crate::names::unknown::<$ty>(s)),
                }
            }
        }
        impl ::std::str::FromStr for $ty {
            type Err = $crate::names::UnknownName;
            fn from_str(s: &str) -> ::std::result::Result<Self, Self::Err> {
                <$ty as $crate::names::OptionName>::from_name(s)
            }
        }
        impl ::std::fmt::Display for $ty {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str($crate::names::OptionName::name(self))
            }
        }
    };
}
