//! A bit–rock law of the user's, from Rust or Python (`rock.law = "user"`, `rock.user_law =
//! "<name>"`): registered by name with [`register`] before the scenario is checked, then run
//! like a built-in law — the common stick state, events, outputs — through a trait object.
//! The built-in laws keep their static dispatch; a user's law costs one virtual call per
//! evaluation (measured in docs/model.md).
//!
//! A registered law lives for the rest of the process (the model holds it by a `'static`
//! reference, so the law stays `Copy` like the built-in ones); registering a name again
//! replaces the law for models built afterwards.

use super::{BitLaw, Tob};
use std::sync::RwLock;

/// What a user's bit–rock law provides: the same calls as [`BitLaw`]'s required ones, for
/// a type that is shared between threads (a sweep runs cases in parallel).
pub trait UserBitLaw: Send + Sync {
    /// Bit radius (m).
    fn radius(&self) -> f64;
    /// The sliding law at bit speed `w ≠ 0` and WOB `wob` ≥ 0: friction and cutting parts.
    fn sliding(&self, wob: f64, w: f64) -> Tob;
    /// Half-width of the stick band (rad/s).
    fn band(&self, wob: f64) -> f64;
    /// Torque the rock can hold a stuck bit against, in the direction of `t_str` (N m).
    fn capacity(&self, wob: f64, t_str: f64) -> f64;
    /// Rate of penetration (m/s), ≥ 0.
    fn rop(&self, wob: f64, w: f64) -> f64;
    /// Depth of cut per revolution (m); by default 2π ROP / ω.
    fn depth_of_cut(&self, wob: f64, w: f64) -> f64 {
        if w > 0.0 {
            2.0 * std::f64::consts::PI * self.rop(wob, w) / w
        } else {
            0.0
        }
    }
    /// A failure the law met since the run began (a Python exception, a value out of its
    /// domain): the run stops with it at the next step. The calls above must still return
    /// a finite number after a failure.
    fn failure(&self) -> Option<String> {
        None
    }
    /// Forgets a failure: called as a run starts (a registered law serves many runs).
    fn reset(&self) {}
}

/// A registered user's law: its name and the law.
#[derive(Clone, Copy)]
pub struct User {
    name: &'static str,
    law: &'static dyn UserBitLaw,
}

impl User {
    /// The name it was registered under.
    pub fn name(&self) -> &'static str {
        self.name
    }
    /// The failure the law reports, if any.
    pub fn failure(&self) -> Option<String> {
        self.law.failure()
    }
    /// Forgets the law's failure (a run's start).
    pub fn reset(&self) {
        self.law.reset()
    }
}

impl std::fmt::Debug for User {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "User({:?})", self.name)
    }
}

impl PartialEq for User {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name && std::ptr::addr_eq(self.law, other.law)
    }
}

impl serde::Serialize for User {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut st = s.serialize_struct("User", 1)?;
        st.serialize_field("name", self.name)?;
        st.end()
    }
}

static REGISTERED: RwLock<Vec<User>> = RwLock::new(Vec::new());

/// Registers `law` under `name` (a name of letters, digits, `-` and `_`), replacing a law
/// registered under it before.
pub fn register(name: &str, law: Box<dyn UserBitLaw>) -> Result<(), String> {
    let ok = !name.is_empty()
        && name.len() <= 64
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if !ok {
        return Err(format!(
            "bit law name '{name}': use 1 to 64 letters, digits, '-' or '_'"
        ));
    }
    let user = User {
        name: Box::leak(name.to_string().into_boxed_str()),
        law: Box::leak(law),
    };
    let mut all = REGISTERED.write().unwrap_or_else(|e| e.into_inner());
    all.retain(|u| u.name != name);
    all.push(user);
    Ok(())
}

/// The law registered under `name`.
pub fn find(name: &str) -> Option<User> {
    let all = REGISTERED.read().unwrap_or_else(|e| e.into_inner());
    all.iter().find(|u| u.name == name).copied()
}

/// The registered laws' names, in the order of registration.
pub fn names() -> Vec<&'static str> {
    let all = REGISTERED.read().unwrap_or_else(|e| e.into_inner());
    all.iter().map(|u| u.name).collect()
}

/// A user's law names no parameters: the observer runs on it as given and fits nothing.
impl super::fit::Fittable for User {}

impl BitLaw for User {
    fn radius(&self) -> f64 {
        self.law.radius()
    }
    fn sliding(&self, wob: f64, w: f64) -> Tob {
        self.law.sliding(wob, w)
    }
    fn band(&self, wob: f64) -> f64 {
        self.law.band(wob)
    }
    fn capacity(&self, wob: f64, t_str: f64) -> f64 {
        self.law.capacity(wob, t_str)
    }
    fn rop(&self, wob: f64, w: f64) -> f64 {
        self.law.rop(wob, w)
    }
    fn depth_of_cut(&self, wob: f64, w: f64) -> f64 {
        self.law.depth_of_cut(wob, w)
    }
}
