//! The real-time bit speed: a prediction across the wave's travel time
//! (docs/observer.md, "The bit now").
//!
//! The bottom-hole assembly (collars and bit, rigid: the collars' travel time is 60 ms and
//! their impedance 16 times the pipe's) hangs on the pipe's bottom, which a downgoing
//! wave α reaches one travel time after it left the surface. The wave arriving now is
//! known ([`super::lagged::Reconstruction::incoming`]); with the pipe's impedance Z the
//! torque the pipe gives a BHA turning at ω is Z (α − ω) (the upgoing wave it sends back
//! is what the surface sees later). So
//!
//!   J_bha ω̇ = Z (α − ω) − c_bha ω − TOB(ω, W),
//!
//! with the bit–rock law (SPEC §4, its stick state included) at the friction parameters
//! fitted on the lagged (TOB, ω_b) pairs. Only the bit's load is predicted; the radiation
//! damping Z / J_bha (≈ 30 1/s at 4200 m) forgets an error in ω within a tenth of a second.

use crate::bitlaws::BitLaw;

/// Substeps per observer period: the semi-implicit step below stays accurate through the
/// law's velocity weakening at 2.5 ms.
const SUBSTEPS: usize = 4;

/// The predictor of the BHA's speed.
#[derive(Clone, Debug)]
pub struct BitPredictor {
    inertia: f64,
    impedance: f64,
    ground: f64,
    /// The wall's friction torque on the BHA while it turns (N m, ≤ 0; 0 in a vertical
    /// well).
    wall: f64,
    dt: f64,
    /// Predicted bit speed (rad/s).
    pub omega: f64,
    /// Predicted stick state.
    pub stuck: bool,
    /// Predicted torque on bit (N m).
    pub tob: f64,
    /// When the predicted stick began (s).
    stuck_since: f64,
}

impl BitPredictor {
    /// A predictor of a BHA of inertia `inertia` and mud damping `ground` on a pipe of
    /// impedance `impedance`, updated every `period` seconds, starting at `omega`.
    pub fn new(inertia: f64, ground: f64, impedance: f64, period: f64, omega: f64) -> Self {
        BitPredictor {
            inertia,
            impedance,
            ground,
            wall: 0.0,
            dt: period / SUBSTEPS as f64,
            omega,
            stuck: false,
            tob: 0.0,
            stuck_since: f64::INFINITY,
        }
    }

    /// The predictor with the wall's friction torque `wall` (N m, ≤ 0) on the turning BHA
    /// (an inclined well): it adds to the drive while the BHA turns and holds it back, up
    /// to its size, at rest.
    pub fn with_wall(mut self, wall: f64) -> Self {
        self.wall = wall;
        self
    }

    /// The lagged estimate corrects the predicted stick state: a stick predicted since
    /// before `lagged_time` while the bit was then slipping (`lagged_stuck` false) is
    /// false, and the bit slips on at the lagged speed. Without this, a predicted stick is
    /// kept by any drive below the capacity, which holds in steady drilling too (the stuck
    /// bit and the sliding one are both equilibria of the law).
    pub fn correct(&mut self, lagged_time: f64, lagged_stuck: bool, lagged_speed: f64) {
        if self.stuck && self.stuck_since < lagged_time && !lagged_stuck {
            self.stuck = false;
            self.stuck_since = f64::INFINITY;
            self.omega = lagged_speed;
        }
    }

    /// One period ending at `t` with the incoming wave `alpha` (rad/s) and WOB `wob` (N)
    /// held, on the law `law`.
    pub fn step<L: BitLaw>(&mut self, t: f64, alpha: f64, wob: f64, law: &L) {
        let wob = wob.max(0.0);
        let z = self.impedance;
        // The torque the pipe gives a BHA at rest.
        let drive = z * alpha;
        let capacity = law.capacity(wob, drive);
        let band = law.band(wob);
        let m = self.inertia / self.dt;
        for _ in 0..SUBSTEPS {
            if self.stuck {
                if drive.abs() > capacity - self.wall {
                    self.stuck = false;
                    self.stuck_since = f64::INFINITY;
                } else {
                    self.omega = 0.0;
                    self.tob = drive;
                    continue;
                }
            }
            let t_str = z * (alpha - self.omega);
            let tob = law.slipping(wob, self.omega, t_str).total;
            // Implicit in the linear terms, explicit in the law (and in the wall's torque).
            let driven = if self.wall == 0.0 {
                drive
            } else {
                drive + self.wall
            };
            let next = (m * self.omega + driven - tob) / (m + z + self.ground);
            self.tob = tob;
            let crossed = next * self.omega <= 0.0 || next.abs() < band;
            if crossed && drive.abs() <= capacity - self.wall && wob > 0.0 {
                self.stuck = true;
                self.stuck_since = t;
                self.omega = 0.0;
                self.tob = drive;
            } else {
                self.omega = next;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law() -> crate::bitlaws::BitRock {
        let s = crate::scenario::Scenario::default();
        crate::model::bit_rock_of(&s.rock, &s.bit)
    }

    #[test]
    fn a_steady_wave_settles_the_bha_where_the_pipe_torque_meets_the_law() {
        // α constant: ω* solves Z (α − ω) = c ω + TOB(ω).
        let law = law();
        let (z, c, wob) = (4000.0, 50.0, 1e5);
        let mut p = BitPredictor::new(130.0, c, z, 0.01, 15.0);
        let alpha = 15.0 + (c * 15.0 + law.sliding(wob, 15.0).total) / z;
        for _ in 0..500 {
            p.step(0.0, alpha, wob, &law);
        }
        assert!((p.omega - 15.0).abs() < 1e-6, "{}", p.omega);
        assert!(!p.stuck);
    }

    #[test]
    fn a_weak_wave_sticks_the_bit_and_a_strong_one_frees_it() {
        let law = law();
        let (z, wob) = (4000.0, 1e5);
        let mut p = BitPredictor::new(130.0, 0.0, z, 0.01, 1.0);
        let cap = law.capacity(wob, 1.0);
        for _ in 0..200 {
            p.step(0.0, 0.5 * cap / z, wob, &law);
        }
        assert!(p.stuck && p.omega == 0.0);
        assert!((p.tob - 0.5 * cap).abs() < 1e-9);
        p.step(0.0, 1.1 * cap / z, wob, &law);
        assert!(!p.stuck && p.omega > 0.0);
    }

    #[test]
    fn a_false_predicted_stick_is_released_by_the_lagged_estimate() {
        // A drive below the capacity holds a predicted stick for ever; the lagged estimate
        // saying the bit was slipping after the stick began releases it.
        let law = law();
        let (z, wob) = (4000.0, 1e5);
        let mut p = BitPredictor::new(130.0, 0.0, z, 0.01, 0.0);
        let cap = law.capacity(wob, 1.0);
        for k in 0..100 {
            p.step(k as f64 * 0.01, 0.5 * cap / z, wob, &law);
        }
        assert!(p.stuck);
        p.correct(0.5, true, 0.0);
        assert!(p.stuck, "the lagged bit was stuck too");
        p.correct(0.5, false, 12.0);
        assert!(!p.stuck && p.omega == 12.0);
    }
}
