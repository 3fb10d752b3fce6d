//! Bit–rock laws as plug-ins. A law is one file of this folder: its parameters, and the
//! [`BitLaw`] calls the model and the simulation make (the sliding torque, the stick band
//! and the torque a stuck bit holds, the rate of penetration). The Karnopp stick state of
//! SPEC §4 is common to every law and written once, as the trait's provided methods.
//!
//! [`registry`] lists the laws, one line each, and makes from that list the [`BitRock`]
//! enum the model evaluates and the [`LawName`] that `rock.law` reads: the integration loop
//! dispatches by `match`, never through a trait object.
//!
//! A law with memory (the regenerative law, [`rgd`]) cuts the rock the bit itself left one
//! blade passage ago: the simulation keeps that history and hands the law the drilled depth
//! then ([`BitLaw::with_cut`]); a memoryless law ignores it.
//!
//! This module sits below the scenario and the model (`docs/architecture.md`).

pub mod fit;
pub mod registry;
pub mod rgd;
pub mod user;
pub mod yigit_christoforou;

pub use fit::{FitParameter, FitSet, Fittable};
pub use registry::{BitRock, LawName};
pub use rgd::Rgd;
pub use user::{User, UserBitLaw};
pub use yigit_christoforou::YigitChristoforou;

/// The stick state's hysteresis η, relative to the capacity: a slipping bit sticks with the
/// string torque at rest below (1 − η) × capacity and is released above it (plus 10⁻⁹).
/// Far below any torque a rig resolves; see [`BitLaw::entry_switch`].
pub const RESTICK_MARGIN: f64 = 1e-6;

/// Torque on bit split into its parts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Tob {
    /// Total torque on bit (N m).
    pub total: f64,
    /// Its friction part (N m).
    pub friction: f64,
    /// Its cutting part (N m).
    pub cutting: f64,
}

/// What a bit–rock law gives the model: torques in N m, speeds in rad/s, forces in N.
/// `wob` is the contact force (≥ 0 on bottom), `w` the bit speed, `t_str` the torque the
/// string applies to the bit node (its direction decides a stuck bit's release).
pub trait BitLaw: Copy {
    /// Bit radius (m).
    fn radius(&self) -> f64;
    /// The sliding law at bit speed `w ≠ 0`.
    fn sliding(&self, wob: f64, w: f64) -> Tob;
    /// Half-width of the stick band (rad/s) at WOB `wob`: inside it the bit sticks when
    /// the rock can hold it.
    fn band(&self, wob: f64) -> f64;
    /// Torque the rock can hold a stuck bit against, in the direction of `t_str` (N m).
    fn capacity(&self, wob: f64, t_str: f64) -> f64;
    /// Rate of penetration (m/s), ≥ 0.
    fn rop(&self, wob: f64, w: f64) -> f64;
    /// Depth of cut per revolution (m).
    fn depth_of_cut(&self, wob: f64, w: f64) -> f64;
    /// WOB below which the bit does not cut (N).
    fn threshold_force(&self) -> f64 {
        0.0
    }
    /// Blades of a law with memory: the history it needs is one passage of 2π/n. `None`:
    /// the law is memoryless.
    fn blades(&self) -> Option<f64> {
        None
    }
    /// Event function of a kink in the law the integrator should not step across (it
    /// changes sign there); 1 for a law without one.
    fn advance_switch(&self, _wob: f64, _w: f64) -> f64 {
        1.0
    }
    /// The law with the cut the bit's history gives (`live` = 1 in a simulation; 0 in a
    /// steady evaluation, where a law with memory takes its steady cut): `depth` the
    /// drilled depth now, `surface` the drilled depth one blade passage ago (m).
    #[inline]
    fn with_cut(self, _live: f64, _depth: f64, _surface: f64) -> Self {
        self
    }

    /// Torque on bit while slipping: the sliding law, evaluated at ±ω_band inside the band
    /// (in the direction of the string torque, so the bit leaves the band without chatter).
    #[inline]
    fn slipping(&self, wob: f64, w: f64, t_str: f64) -> Tob {
        if wob <= 0.0 {
            return Tob::default();
        }
        let band = self.band(wob);
        if w.abs() >= band {
            self.sliding(wob, w)
        } else if t_str >= 0.0 {
            self.sliding(wob, band)
        } else {
            self.sliding(wob, -band)
        }
    }

    /// Torque on bit in either state: a stuck bit takes the string torque.
    #[inline]
    fn torque(&self, wob: f64, w: f64, t_str: f64, stuck: bool) -> Tob {
        if stuck {
            Tob {
                total: t_str,
                friction: t_str,
                cutting: 0.0,
            }
        } else {
            self.slipping(wob, w, t_str)
        }
    }

    /// Event function of the stick state: crosses from positive to negative at a transition.
    /// Stuck: capacity − |T_str| + δ. Slipping: (|ω| − ω_band)·1e4 N m s while outside the
    /// band (T_str unused); inside it [`entry_switch`](Self::entry_switch). The margin
    /// δ = 1e-9·capacity: an event is located just past its zero, and without it round-off
    /// could leave the new state's function on the wrong side of zero, never to cross.
    /// Off bottom (WOB ≤ 0) nothing holds the bit: stuck, the function is −1 (release);
    /// slipping, the caller keeps it positive.
    fn stick_switch(&self, wob: f64, w: f64, t_str: f64, stuck: bool) -> f64 {
        if stuck && wob <= 0.0 {
            -1.0
        } else if stuck {
            let cap = self.capacity(wob, t_str);
            cap - t_str.abs() + 1e-9 * cap.max(1.0)
        } else {
            (w.abs() - self.band(wob.max(0.0))) * 1e4
        }
    }

    /// Event function of the stick state of a slipping bit inside the band, `t_rest` the
    /// string torque on the bit were it stopped now (its momentum reset, as a stick event
    /// does): max(speed part, −(capacity − |t_rest| − η·capacity)), η = [`RESTICK_MARGIN`].
    /// It sticks only with the string torque at rest a fraction η below what releases it: a
    /// bit released with the string torque at the capacity, whose sliding torque at the band
    /// edge balances it, would otherwise stick and slip again every few microseconds while
    /// the collars' ringing carries the torque across the capacity (a run of a million
    /// events, measured in docs/model.md).
    fn entry_switch(&self, wob: f64, w: f64, t_rest: f64) -> f64 {
        let cap = self.capacity(wob, t_rest);
        let excess = self.stick_switch(wob, 0.0, t_rest, true) - RESTICK_MARGIN * cap;
        self.stick_switch(wob, w, 0.0, false).max(-excess)
    }
}
