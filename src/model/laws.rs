//! The drillstring's nonlinear constitutive laws, plugged into the bond-graph core.

use super::bit_rock::BitRock;
use crate::bondgraph::Law;

/// Input slots set from outside the graph before each evaluation.
pub mod external {
    /// Drive command: motor voltage (V).
    pub const DRIVE: usize = 0;
    /// 1 while the bit is in the stick state, else 0.
    pub const STICK: usize = 1;
    /// 1 in simulation; 0 holds the rock profile still (the profile-averaged equilibrium).
    pub const PROFILE: usize = 2;
    pub const COUNT: usize = 3;
}

#[derive(Clone, Debug)]
pub enum DrillLaw {
    /// Mud pump flow Q(t) = Q_m + Q_a sin(ω_Q t) (App. B); signals (t).
    PumpFlow {
        mean: f64,
        amplitude: f64,
        omega: f64,
    },
    /// Rate of the rock surface under the bit, ṡ = s_0 b cos(b φ_b) φ̇_b (Eq. 2);
    /// signals (φ_b, φ̇_b, profile gate).
    SurfaceRate { s0: f64, b: f64 },
    /// Damper of the rock contact (Eq. 1): active only in contact, and never pulling the
    /// total contact force below zero; input ḋ, signals (d).
    ContactDamper { damping: f64, stiffness: f64 },
    /// Torque on bit (Eqs. 3–10 with the stick state); input φ̇_b, signals
    /// [WOB, collar torque, bit mud torque, stick flag].
    BitTorque(BitRock),
    /// Rate of penetration (Eq. 10); signals [WOB, φ̇_b].
    Rop(BitRock),
}

impl Law for DrillLaw {
    #[inline]
    fn eval(&self, input: f64, s: &[f64]) -> f64 {
        match self {
            DrillLaw::PumpFlow {
                mean,
                amplitude,
                omega,
            } => mean + amplitude * (omega * s[0]).sin(),
            DrillLaw::SurfaceRate { s0, b } => s[2] * s0 * b * (b * s[0]).cos() * s[1],
            DrillLaw::ContactDamper { damping, stiffness } => {
                let d = s[0];
                if d > 0.0 {
                    (damping * input).max(-stiffness * d)
                } else {
                    0.0
                }
            }
            DrillLaw::BitTorque(br) => {
                let t_str = s[1] - s[2];
                br.torque(s[0], input, t_str, s[3] > 0.5).total
            }
            DrillLaw::Rop(br) => br.rop(s[0], s[1]),
        }
    }
}
