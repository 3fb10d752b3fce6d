//! The drillstring's nonlinear constitutive laws, plugged into the bond-graph core.

use crate::bitlaws::{BitLaw, BitRock};
use crate::bondgraph::Law;

/// Input slots set from outside the graph before each evaluation.
pub mod external {
    /// Drive command: motor voltage (V), or the STRS speed set point (rad/s).
    pub const DRIVE: usize = 0;
    /// 1 while the bit is in the stick state, else 0.
    pub const STICK: usize = 1;
    /// 1 in simulation; 0 holds the rock profile still (the profile-averaged equilibrium).
    pub const PROFILE: usize = 2;
    /// Index of the formation layer the bit is in (0 = the scenario's `[rock]`).
    pub const LAYER: usize = 3;
    /// Hook velocity (m/s, down positive): relative to the hole bottom while the hook is
    /// held (`HOOK_FREE` = 0), in the ground frame while it is free (`HOOK_FREE` = 1).
    pub const HOOK_RATE: usize = 4;
    /// 1 while the hook is free (`HOOK_RATE` in the ground frame), 0 while held.
    pub const HOOK_FREE: usize = 5;
    /// Mean mud flow Q_m(t) (m³/s), a set point of the schedule.
    pub const FLOW: usize = 6;
    /// Rate of the drive's reference angle (rad/s): ω_set, less the anti-windup correction.
    pub const REFERENCE_RATE: usize = 7;
    /// Rate of the autodriller's integral term (m/s²).
    pub const AUTODRILLER_RATE: usize = 8;
    /// Rates of the drive's filter states: this slot and the next
    /// `drives::MAX_FILTERS − 1`.
    pub const DRIVE_FILTER_RATE: usize = 9;
    /// The drilled depth one blade passage ago (m), from the run's history: the rock
    /// surface a bit–rock law with memory cuts (`bitlaws::rgd`); 0 for a memoryless law.
    pub const CUT_SURFACE: usize = DRIVE_FILTER_RATE + crate::drives::MAX_FILTERS;
    /// Number of external slots.
    pub const COUNT: usize = CUT_SURFACE + 1;
}

/// Per-layer parameters of a law, chosen by the `LAYER` input. The layers are known when
/// the graph is built, so a layer change is an input switch, not a recompilation.
#[derive(Clone, Debug)]
pub struct Layered<T>(pub Vec<T>);

impl<T> Layered<T> {
    #[inline]
    /// The parameters of layer `index` (clamped to the layers there are).
    pub fn at(&self, index: f64) -> &T {
        // The index is a small whole number carried as f64; clamp so a bad input cannot
        // read out of bounds.
        let k = (index.max(0.0) as usize).min(self.0.len() - 1);
        &self.0[k]
    }
}

#[derive(Clone, Debug)]
/// The drillstring's nonlinear laws, evaluated by the compiled plan.
pub enum DrillLaw {
    /// Mud pump flow Q(t) = Q_m(t) (1 + r sin(ω_Q t)) + a sin(ω_Q t) (App. B): the
    /// pulsation scales with the mean flow (r = Q_a/Q_m) unless the scenario's mean is 0
    /// (then a = Q_a); signals (t, Q_m).
    PumpFlow {
        /// r = Q_a / Q_m.
        ratio: f64,
        /// a = Q_a when the mean flow is 0 (m³/s).
        amplitude: f64,
        /// ω_Q (rad/s).
        omega: f64,
    },
    /// Rate of the rock surface under the bit, ṡ = s_0 b cos(b φ_b) φ̇_b (Eq. 2);
    /// signals (φ_b, φ̇_b, profile gate, layer), parameters (s_0, b) per layer.
    SurfaceRate(Layered<(f64, f64)>),
    /// Damper of the rock contact (Eq. 1): active only in contact, and never pulling the
    /// total contact force below zero; input ḋ, signals (d, layer); damping per layer.
    ContactDamper {
        /// c_c per layer (N s/m).
        damping: Layered<f64>,
        /// k_c (N/m).
        stiffness: f64,
    },
    /// Torque on bit (Eqs. 3–10 with the stick state, or the law in force); input φ̇_b,
    /// signals [WOB, collar torque, bit mud torque, stick flag, layer, profile gate,
    /// drilled depth, cut surface].
    BitTorque(Layered<BitRock>),
    /// Rate of penetration (Eq. 10, or the law in force); signals [WOB, φ̇_b, layer,
    /// profile gate, drilled depth, cut surface].
    Rop(Layered<BitRock>),
    /// The moving frame's rate under a law with memory: the law's steady-cut rate of
    /// penetration at the contact spring's force; signals [spring compression, φ̇_b, layer].
    FrameRate {
        /// The laws per layer.
        laws: Layered<BitRock>,
        /// k_c (N/m).
        stiffness: f64,
    },
    /// Rate of the rock face relative to the frame under a law with memory: the face's
    /// advance (the law's ROP with the history's cut) less the frame's rate, plus the
    /// imposed profile's rate of a memoryless layer (Eq. 2); signals [spring compression,
    /// φ̇_b, profile gate, layer, face offset, cut surface (relative to the frame), frame
    /// rate, φ_b].
    FaceRate {
        /// The laws per layer.
        laws: Layered<BitRock>,
        /// (s_0, b) per layer; s_0 = 0 where the law has memory.
        profile: Layered<(f64, f64)>,
        /// k_c (N/m).
        stiffness: f64,
    },
    /// Hook velocity relative to the hole bottom: the commanded rate, less the rate of
    /// penetration while the hook is free; signals [rate, free, ROP].
    HookRate,
    /// The wall friction of a segment in a curved or inclined hole, a block of two
    /// outputs: the torque on the node, F ω r_c², and the axial drag, F v, with the
    /// factor F = μ N / √(|u|² + v_ε²) computed once for both; signals [the node's axial
    /// velocity v in the frame, its ω, its spring's compression]. Two Rs
    /// (`RLaw::Signal`) take the outputs as their efforts.
    WallFriction(WallContact),
}

/// Soft-string wall contact of one segment (Johancsik et al. 1984, vector form;
/// docs/model.md "Along-string friction"). The normal force is
/// N = |T κ + w⊥| dx with the tension T = −k q read from the segment's spring, so
/// N² = a q² + b q + c with the path's curvature κ and the weight's part w⊥ across the
/// hole fixed by the geometry. The friction μ N opposes the contact point's sliding
/// velocity (v_axial, ω r_c), regularised below `regularisation`:
/// f = μ(|v|) N v / √(|v|² + v_ε²), μ(|v|) = μ_k + (μ_s − μ_k) e^{−|v|/v_s}.
#[derive(Clone, Debug)]
pub struct WallContact {
    /// a = (k |κ| dx)² (N²/m²).
    pub a: f64,
    /// b = −2 k (κ·w⊥) dx² (N²/m).
    pub b: f64,
    /// c = (|w⊥| dx)² (N²).
    pub c: f64,
    /// Contact radius r_c (m).
    pub radius: f64,
    /// Dynamic friction factor μ_k.
    pub kinetic: f64,
    /// Static less dynamic friction factor μ_s − μ_k.
    pub excess: f64,
    /// Stribeck velocity v_s (m/s).
    pub stribeck: f64,
    /// Regularisation velocity v_ε (m/s).
    pub regularisation: f64,
}

impl WallContact {
    /// Normal force N (N) at spring compression `q`.
    #[inline]
    pub fn normal_force(&self, q: f64) -> f64 {
        (self.a * q * q + self.b * q + self.c).max(0.0).sqrt()
    }

    /// The friction force's factor μ(|v|) N / √(|v|² + v_ε²) at axial velocity `v`
    /// and spin `omega`: times a velocity component, that component's
    /// friction.
    #[inline]
    pub fn factor(&self, v: f64, omega: f64, q: f64) -> f64 {
        let vt = omega * self.radius;
        let speed2 = v * v + vt * vt;
        // One square root for N / √(|v|² + v_ε²); the Stribeck term only where static
        // and dynamic friction differ.
        let mu = if self.excess == 0.0 {
            self.kinetic
        } else {
            self.kinetic + self.excess * (-speed2.sqrt() / self.stribeck).exp()
        };
        let n2 = (self.a * q * q + self.b * q + self.c).max(0.0);
        mu * (n2 / (speed2 + self.regularisation * self.regularisation)).sqrt()
    }
}

impl Law for DrillLaw {
    /// The cheap laws (the hook's, and the wall friction's in
    /// [`eval_outputs`](Law::eval_outputs)) are evaluated inline in the plan's loop; the
    /// bit's laws and the others go through one out-of-line call, so the inlined part
    /// stays small. The arithmetic is the same either way.
    #[inline(always)]
    fn eval(&self, input: f64, s: &[f64]) -> f64 {
        match self {
            DrillLaw::HookRate => s[0] - s[1] * s[2],
            _ => self.eval_heavy(input, s),
        }
    }

    #[inline(always)]
    fn outputs(&self) -> usize {
        match self {
            DrillLaw::WallFriction(_) => 2,
            _ => 1,
        }
    }

    /// The wall friction's torque and drag (the only law of two outputs).
    #[inline(always)]
    fn eval_outputs(&self, input: f64, s: &[f64], out: &mut [f64]) {
        match self {
            DrillLaw::WallFriction(w) => {
                let (v, omega) = (s[0], s[1]);
                let f = w.factor(v, omega, s[2]);
                out[0] = f * omega * (w.radius * w.radius);
                out[1] = f * v;
            }
            _ => out[0] = self.eval(input, s),
        }
    }
}

impl DrillLaw {
    /// The laws [`Law::eval`] does not inline.
    #[inline(never)]
    fn eval_heavy(&self, input: f64, s: &[f64]) -> f64 {
        match self {
            DrillLaw::PumpFlow {
                ratio,
                amplitude,
                omega,
            } => {
                let sin = (omega * s[0]).sin();
                s[1] * (1.0 + ratio * sin) + amplitude * sin
            }
            DrillLaw::SurfaceRate(p) => {
                let (s0, b) = *p.at(s[3]);
                s[2] * s0 * b * (b * s[0]).cos() * s[1]
            }
            DrillLaw::ContactDamper { damping, stiffness } => {
                let d = s[0];
                if d > 0.0 {
                    (damping.at(s[1]) * input).max(-stiffness * d)
                } else {
                    0.0
                }
            }
            DrillLaw::BitTorque(br) => {
                let t_str = s[1] - s[2];
                // The profile gate is 0 in a steady evaluation: a law with memory then takes
                // its steady cut.
                br.at(s[4])
                    .with_cut(s[5], s[6], s[7])
                    .torque(s[0], input, t_str, s[3] > 0.5)
                    .total
            }
            DrillLaw::Rop(br) => br.at(s[2]).with_cut(s[3], s[4], s[5]).rop(s[0], s[1]),
            DrillLaw::FrameRate { laws, stiffness } => laws
                .at(s[2])
                .with_cut(0.0, 0.0, 0.0)
                .rop((stiffness * s[0]).max(0.0), s[1]),
            DrillLaw::FaceRate {
                laws,
                profile,
                stiffness,
            } => {
                let law = laws.at(s[3]).with_cut(s[2], s[4], s[5]);
                let (s0, b) = *profile.at(s[3]);
                law.rop((stiffness * s[0]).max(0.0), s[1]) - s[6]
                    + s[2] * s0 * b * (b * s[7]).cos() * s[1]
            }
            DrillLaw::HookRate => unreachable!("evaluated inline by Law::eval"),
            DrillLaw::WallFriction(_) => unreachable!("two outputs: Law::eval_outputs"),
        }
    }
}
