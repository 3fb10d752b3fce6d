//! The list of bit–rock laws: one line each. From it, [`LawName`] (what `rock.law` reads)
//! and [`BitRock`] (the law the model evaluates, its parameters resolved), both enums with a
//! variant per law, so the integrator's hot path is a `match`, not a trait object.
//!
//! To add a law: write its file beside the others (its parameters, its [`BitLaw`] and its
//! [`super::Fittable`], which names what the observer may fit; empty: nothing), add
//! `pub mod` for it in `bitlaws/mod.rs` and its line below, its fields in the scenario's
//! `[rock]` (`scenario::Rock` and `model::bit_rock_of`), and document it in docs/model.md.

use super::{BitLaw, Tob};

macro_rules! registry {
    ($($(#[$doc:meta])* $variant:ident = $name:literal => $law:ty),* $(,)?) => {
        /// The bit–rock law in force, as `rock.law` names it.
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
        #[non_exhaustive]
        pub enum LawName {
            #[default]
            $($(#[$doc])* #[serde(rename = $name)] $variant,)*
        }

        impl LawName {
            /// Every law's name, in the registry's order.
            pub const NAMES: &'static [&'static str] = &[$($name),*];

            /// The law's name as the scenario spells it.
            pub fn name(self) -> &'static str {
                match self { $(LawName::$variant => $name,)* }
            }

            /// The law's fittable parameters (what `observer.fit_parameters` may name).
            pub fn fit_parameters(self) -> &'static [super::FitParameter] {
                match self {
                    $(LawName::$variant => <$law as super::Fittable>::FIT_PARAMETERS,)*
                }
            }
        }

        /// A bit–rock law with its parameters.
        #[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
        #[serde(tag = "law")]
        #[non_exhaustive]
        pub enum BitRock {
            $($(#[$doc])* #[serde(rename = $name)] $variant($law),)*
        }

        impl BitRock {
            /// The law's name.
            pub fn name(&self) -> LawName {
                match self { $(BitRock::$variant(_) => LawName::$variant,)* }
            }
        }

        // The enum answers for the law it holds (its own FIT_PARAMETERS stays empty).
        impl super::Fittable for BitRock {
            fn fit_parameters(&self) -> &'static [super::FitParameter] {
                match self { $(BitRock::$variant(l) => l.fit_parameters(),)* }
            }
            #[inline]
            fn fit_parameter(&self, i: usize) -> f64 {
                match self { $(BitRock::$variant(l) => l.fit_parameter(i),)* }
            }
            #[inline]
            fn set_fit_parameter(&mut self, i: usize, value: f64) {
                match self { $(BitRock::$variant(l) => l.set_fit_parameter(i, value),)* }
            }
        }

        impl BitLaw for BitRock {
            #[inline]
            fn radius(&self) -> f64 {
                match self { $(BitRock::$variant(l) => l.radius(),)* }
            }
            #[inline]
            fn sliding(&self, wob: f64, w: f64) -> Tob {
                match self { $(BitRock::$variant(l) => l.sliding(wob, w),)* }
            }
            #[inline]
            fn band(&self, wob: f64) -> f64 {
                match self { $(BitRock::$variant(l) => l.band(wob),)* }
            }
            #[inline]
            fn capacity(&self, wob: f64, t_str: f64) -> f64 {
                match self { $(BitRock::$variant(l) => l.capacity(wob, t_str),)* }
            }
            #[inline]
            fn rop(&self, wob: f64, w: f64) -> f64 {
                match self { $(BitRock::$variant(l) => l.rop(wob, w),)* }
            }
            #[inline]
            fn depth_of_cut(&self, wob: f64, w: f64) -> f64 {
                match self { $(BitRock::$variant(l) => l.depth_of_cut(wob, w),)* }
            }
            #[inline]
            fn threshold_force(&self) -> f64 {
                match self { $(BitRock::$variant(l) => l.threshold_force(),)* }
            }
            #[inline]
            fn blades(&self) -> Option<f64> {
                match self { $(BitRock::$variant(l) => l.blades(),)* }
            }
            #[inline]
            fn advance_switch(&self, wob: f64, w: f64) -> f64 {
                match self { $(BitRock::$variant(l) => l.advance_switch(wob, w),)* }
            }
            #[inline]
            fn with_cut(self, live: f64, depth: f64, surface: f64) -> Self {
                match self {
                    $(BitRock::$variant(l) => BitRock::$variant(l.with_cut(live, depth, surface)),)*
                }
            }
            // The Karnopp state's methods call the law's own (a law may override them).
            #[inline]
            fn slipping(&self, wob: f64, w: f64, t_str: f64) -> Tob {
                match self { $(BitRock::$variant(l) => l.slipping(wob, w, t_str),)* }
            }
            #[inline]
            fn torque(&self, wob: f64, w: f64, t_str: f64, stuck: bool) -> Tob {
                match self { $(BitRock::$variant(l) => l.torque(wob, w, t_str, stuck),)* }
            }
            fn stick_switch(&self, wob: f64, w: f64, t_str: f64, stuck: bool) -> f64 {
                match self { $(BitRock::$variant(l) => l.stick_switch(wob, w, t_str, stuck),)* }
            }
            fn entry_switch(&self, wob: f64, w: f64, t_rest: f64) -> f64 {
                match self { $(BitRock::$variant(l) => l.entry_switch(wob, w, t_rest),)* }
            }
        }
    };
}

registry! {
    /// The paper's law (Eqs. 3–10): velocity-weakening friction, cutting from an empirical ROP.
    YigitChristoforou = "yigit-christoforou" => super::YigitChristoforou,
    /// Richard, Germay & Detournay (2007): the depth of cut from the bit's own history.
    Rgd = "rgd" => super::Rgd,
    /// A law of the user's, registered by name (`rock.user_law`).
    User = "user" => super::user::User,
}

impl BitRock {
    /// The paper's law, if it is the one in force.
    pub fn yigit_christoforou(&self) -> Option<&super::YigitChristoforou> {
        match self {
            BitRock::YigitChristoforou(l) => Some(l),
            _ => None,
        }
    }
}
