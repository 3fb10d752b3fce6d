//! The regenerative bit–rock law of Richard, Germay & Detournay (J. Sound Vib. 305, 2007),
//! `rock.law = "rgd"`: a drag bit of n blades cuts the rock the blade ahead left one blade
//! passage ago, so the depth of cut is set by the bit's own past — a state-dependent delay.
//!
//! - Depth of cut per revolution d = n·(D(t) − D(t − t_n)), with t_n the time the bit took
//!   to turn the last 2π/n: φ(t) − φ(t − t_n) = 2π/n, and D the drilled depth: the face
//!   the cutters are on. The simulation keeps D and φ as a history ([`BitLaw::with_cut`]).
//! - Cutting: W_c = a ζ ε d, T_c = ½ a² ε d = (a / 2ζ) W_c (RGD Eq. 3); a bit that is
//!   not pushed hard enough to cut that depth carries W_c = min(WOB, a ζ ε d).
//! - Wear flats: the rest of the WOB, W_f = WOB − W_c, bears on the flats, with the
//!   friction torque T_f = ½ μγ a W_f (RGD Eq. 4); backwards no cutter cuts and the whole
//!   WOB is friction.
//! - Advance: the face moves on while the WOB exceeds what the cut and the flats' contact
//!   strength carry, W_c + a ℓ σ; RGD's rigid-plastic advance is made viscoplastic with
//!   the rate (WOB − a ζ ε d − a ℓ σ) / c_p (c_p = `rgd_yield_damping_n_s_m`; the limit
//!   c_p → 0 is RGD's), which is drillsim's rate of penetration.
//!
//! In steady drilling d = 2π ROP / ω (Eq. 9 of the paper), so the steady cut follows from
//! the WOB: d_s = (WOB − a ℓ σ) / (a ζ ε + c_p ω / 2π). A steady evaluation (the equilibrium,
//! the linearisation) takes it; in a simulation the history gives d. Sticking is the
//! common Karnopp state of SPEC §4: a stuck bit holds up to T_c + T_f forwards and T_f
//! backwards (Coulomb friction has no velocity weakening: here the instability comes
//! through the delay).

use super::fit::{FitParameter, Fittable};
use super::{BitLaw, Tob};
use serde::Serialize;
use std::f64::consts::PI;

/// Parameters of the regenerative law, and the cut the history gives.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Rgd {
    /// Bit radius a (m).
    pub radius: f64,
    /// Number of blades n.
    pub blades: f64,
    /// Intrinsic specific energy ε (Pa).
    pub energy: f64,
    /// Ratio ζ of the cutting forces' axial to tangential components.
    pub zeta: f64,
    /// Contact strength σ of the wear flats (Pa).
    pub contact_strength: f64,
    /// Total length ℓ of the wear flats (m).
    pub wear_flat: f64,
    /// μγ: friction coefficient times the bit's geometry factor.
    pub mu_gamma: f64,
    /// c_p (N s/m): the viscous rate of the face's advance.
    pub yield_damping: f64,
    /// ω_stick (rad/s): half-width of the stick band.
    pub omega_stick: f64,
    /// Depth of cut per revolution from the history (m); NaN: the steady cut.
    #[serde(skip)]
    pub cut: f64,
}

impl Rgd {
    /// RGD's reference values on a 0.2 m bit (ε = 740 MPa, the scenario's default; c_p =
    /// 1.5e5 N s/m): for tests.
    #[cfg(test)]
    pub(crate) fn reference() -> Rgd {
        Rgd {
            radius: 0.1,
            blades: 4.0,
            energy: 740e6,
            zeta: 0.6,
            contact_strength: 60e6,
            wear_flat: 1.2e-3,
            mu_gamma: 0.6,
            yield_damping: 1.5e5,
            omega_stick: 0.05,
            cut: f64::NAN,
        }
    }

    /// The flats' bearing force a ℓ σ (N).
    pub fn flat_force(&self) -> f64 {
        self.radius * self.wear_flat * self.contact_strength
    }

    /// a ζ ε (N/m): cutting force per metre of depth per revolution.
    pub fn cutting_stiffness(&self) -> f64 {
        self.radius * self.zeta * self.energy
    }

    /// Steady depth of cut per revolution at WOB `wob`, speed `w` (m).
    pub fn steady_cut(&self, wob: f64, w: f64) -> f64 {
        if w > 0.0 {
            (wob - self.flat_force()).max(0.0)
                / (self.cutting_stiffness() + self.yield_damping * w / (2.0 * PI))
        } else {
            0.0
        }
    }

    /// The depth of cut per revolution in force: the history's, or the steady one.
    #[inline]
    fn cut_at(&self, wob: f64, w: f64) -> f64 {
        if self.cut.is_nan() {
            self.steady_cut(wob, w)
        } else {
            self.cut
        }
    }

    /// The cutting force the bit carries, W_c = min(WOB, a ζ ε d) (N).
    #[inline]
    fn cutting_force(&self, wob: f64, w: f64) -> f64 {
        (self.cutting_stiffness() * self.cut_at(wob, w)).min(wob.max(0.0))
    }
}

/// RGD's parameters the torque of a slipping bit depends on, by their scenario names. The
/// observer evaluates the law at its steady cut (it knows no cut history), where the
/// torque is nearly (a / 2ζ)(WOB − a ℓ σ) + ½ μγ a² ℓ σ: ζ sets the slope in the WOB and is
/// the default set; μγ's share is a few hundred N m of some 14 kN m, and ε enters only
/// through c_p ω / (2π a ζ ε), about 10⁻³: listed, for a fit that names them, but not
/// identifiable on the RGD run (measured, docs/observer.md).
const FIT: &[FitParameter] = &[
    FitParameter {
        name: "rock.rgd_cutting_ratio",
        default_fit: true,
        range: (0.05, 5.0),
    },
    FitParameter {
        name: "rock.rgd_friction_mu_gamma",
        default_fit: false,
        range: (0.01, 5.0),
    },
    FitParameter {
        name: "rock.rgd_intrinsic_energy_pa",
        default_fit: false,
        range: (1e6, 1e11),
    },
    FitParameter {
        name: "rock.rgd_contact_strength_pa",
        default_fit: false,
        range: (1e5, 1e11),
    },
];

impl Fittable for Rgd {
    const FIT_PARAMETERS: &'static [FitParameter] = FIT;
    fn fit_parameter(&self, i: usize) -> f64 {
        match i {
            0 => self.zeta,
            1 => self.mu_gamma,
            2 => self.energy,
            3 => self.contact_strength,
            _ => f64::NAN,
        }
    }
    fn set_fit_parameter(&mut self, i: usize, value: f64) {
        match i {
            0 => self.zeta = value,
            1 => self.mu_gamma = value,
            2 => self.energy = value,
            3 => self.contact_strength = value,
            _ => {}
        }
    }
}

impl BitLaw for Rgd {
    fn radius(&self) -> f64 {
        self.radius
    }

    fn threshold_force(&self) -> f64 {
        self.flat_force()
    }

    fn blades(&self) -> Option<f64> {
        Some(self.blades)
    }

    #[inline]
    fn with_cut(mut self, live: f64, depth: f64, surface: f64) -> Self {
        self.cut = if live > 0.5 {
            self.blades * (depth - surface).max(0.0)
        } else {
            f64::NAN
        };
        self
    }

    fn sliding(&self, wob: f64, w: f64) -> Tob {
        let wob = wob.max(0.0);
        let half_mu = 0.5 * self.mu_gamma * self.radius;
        if w > 0.0 {
            let wc = self.cutting_force(wob, w);
            let cutting = self.radius / (2.0 * self.zeta) * wc;
            let friction = half_mu * (wob - wc);
            Tob {
                total: cutting + friction,
                friction,
                cutting,
            }
        } else {
            let friction = -half_mu * wob;
            Tob {
                total: friction,
                friction,
                cutting: 0.0,
            }
        }
    }

    fn band(&self, _wob: f64) -> f64 {
        self.omega_stick
    }

    fn capacity(&self, wob: f64, t_str: f64) -> f64 {
        if wob <= 0.0 {
            0.0
        } else if t_str < 0.0 {
            0.5 * self.mu_gamma * self.radius * wob
        } else {
            // The cut the bit stopped in (the history's, or the steady one at the band's edge).
            self.sliding(wob, self.omega_stick).total
        }
    }

    #[inline]
    fn rop(&self, wob: f64, w: f64) -> f64 {
        if w > 0.0 {
            let excess = wob - self.cutting_stiffness() * self.cut_at(wob, w) - self.flat_force();
            excess.max(0.0) / self.yield_damping
        } else {
            0.0
        }
    }

    /// The excess force that advances the face: the ROP leaves 0 where it changes sign.
    fn advance_switch(&self, wob: f64, w: f64) -> f64 {
        if w > 0.0 {
            wob - self.cutting_stiffness() * self.cut_at(wob, w) - self.flat_force()
        } else {
            -self.flat_force().max(1.0)
        }
    }

    fn depth_of_cut(&self, wob: f64, w: f64) -> f64 {
        if w > 0.0 {
            self.cutting_force(wob, w) / self.cutting_stiffness()
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law() -> Rgd {
        Rgd::reference()
    }

    #[test]
    fn the_steady_cut_is_eq_9s_depth_of_its_own_rate_of_penetration() {
        let l = law();
        for (wob, w) in [(50e3, 5.0), (175e3, 15.0), (250e3, 30.0)] {
            let d = l.steady_cut(wob, w);
            assert!(d > 0.0);
            let rop = l.rop(wob, w);
            assert!(
                (2.0 * PI * rop / w - d).abs() < 1e-12 * d.max(1e-3),
                "{wob} {w}"
            );
            // The forces add up: cutting + flats' strength + the viscous advance.
            let balance = l.cutting_stiffness() * d + l.flat_force() + l.yield_damping * rop;
            assert!((balance - wob).abs() < 1e-6 * wob);
        }
    }

    #[test]
    fn torques_follow_the_cutting_ratio_and_the_flats_friction() {
        let l = law().with_cut(1.0, 0.010, 0.009); // d = 4 mm per revolution
        let (wob, w) = (200e3, 10.0);
        let wc = l.cutting_stiffness() * 0.004;
        let t = l.sliding(wob, w);
        assert!((t.cutting - 0.5 * 0.1 * 0.1 * 740e6 * 0.004).abs() < 1e-6);
        assert!((t.cutting - 0.1 / (2.0 * 0.6) * wc).abs() < 1e-6);
        assert!((t.friction - 0.5 * 0.6 * 0.1 * (wob - wc)).abs() < 1e-6);
        // Not pushed hard enough for that cut, the bit carries only its WOB.
        let weak = l.sliding(0.5 * wc, w);
        assert!((weak.cutting - 0.1 / 1.2 * 0.5 * wc).abs() < 1e-6 && weak.friction == 0.0);
        // Backwards: friction only; no advance.
        assert_eq!(l.sliding(wob, -1.0).cutting, 0.0);
        assert_eq!(l.rop(wob, -1.0), 0.0);
        // The face advances only while the WOB exceeds what the cut and the flats carry.
        assert_eq!(l.rop(wc, w), 0.0);
        let excess = 10e3;
        let rop = l.rop(wc + l.flat_force() + excess, w);
        assert!((rop - excess / 1.5e5).abs() < 1e-12);
    }

    #[test]
    fn a_stuck_bit_holds_the_cutting_and_friction_torque_forwards_and_friction_backwards() {
        let l = law().with_cut(1.0, 0.010, 0.009);
        let wob = 200e3;
        assert_eq!(l.capacity(wob, 1.0), l.sliding(wob, 0.05).total);
        assert!((l.capacity(wob, -1.0) - 0.5 * 0.6 * 0.1 * wob).abs() < 1e-9);
        assert_eq!(l.capacity(0.0, 1.0), 0.0);
    }
}
