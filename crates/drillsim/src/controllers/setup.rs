//! From a scenario's `[drive]` to a [`Drive`]: the string as the drives' design sees it
//! ([`DesignContext`] on the model), the tuning rules, and the limits' check.

use super::{lqr, Drive};
use crate::drives::lqr::LqrModel;
use crate::drives::{DesignContext, LqrDesign, MotorConstants, SteadyPoint};
use crate::linalg::care::CareError;
use crate::model::{Drillstring, InitialState, ModelError, MotorLimits, SteadyDrilling};
use crate::scenario::{DriveSpec, ScenarioError};

/// Builds the drive a scenario asks for, referred to its steady drilling state.
pub fn drive_for(model: &Drillstring, init: &InitialState) -> Result<Drive, CareError> {
    drive_of(model, model.params().drive(), &init.steady)
}

/// Builds the drive `spec` for `model`, referred to the steady drilling state `sd` at the
/// scenario's operating point (the design point of every drive).
pub fn drive_of(
    model: &Drillstring,
    spec: &DriveSpec,
    sd: &SteadyDrilling,
) -> Result<Drive, CareError> {
    spec.design(&StringContext { model, steady: sd })
}

/// The model and its steady drilling state, as the drives' design reads them.
struct StringContext<'a> {
    model: &'a Drillstring,
    steady: &'a SteadyDrilling,
}

impl DesignContext for StringContext<'_> {
    fn steady(&self) -> SteadyPoint {
        let s = self.model.params();
        let omega = s.operation().rotary_speed_rad_s;
        let nk = s.motor().gear_ratio * s.motor().torque_constant_n_m_a;
        SteadyPoint {
            omega_d: omega,
            voltage_v: self.steady.voltage_v,
            current_a: self.steady.current_a,
            tob_n_m: self.steady.tob_n_m,
            // The table's balance: the motor's torque less the table's damping.
            surface_torque_n_m: nk * self.steady.current_a - s.motor().table_damping_n_m_s * omega,
        }
    }

    fn motor(&self) -> MotorConstants {
        let mo = &self.model.params().motor();
        MotorConstants {
            torque_per_amp: mo.gear_ratio * mo.torque_constant_n_m_a,
            resistance: mo.resistance_ohm,
            inductance: mo.inductance_h,
            top_inertia: self.model.top_inertia(),
        }
    }

    fn pipe_impedance(&self) -> f64 {
        pipe_impedance(self.model.params())
    }

    fn mud_torque_per_speed(&self) -> f64 {
        self.model
            .segments()
            .iter()
            .map(|g| g.mud_torque)
            .sum::<f64>()
    }

    fn soft_speed_gains(&self) -> (f64, f64) {
        soft_speed_gains(self.model.params())
    }

    fn lqr_design(&self, model: LqrModel) -> Result<LqrDesign, CareError> {
        let s = self.model.params();
        let gains = match model {
            LqrModel::OneMode => lqr::design(s, &lqr::Weights::default())?.gains.to_vec(),
            LqrModel::TwoMode => lqr::two_mode_design(s)?.0,
        };
        Ok(LqrDesign {
            gains,
            ..self.lqr_model(model)
        })
    }

    fn lqr_model(&self, model: LqrModel) -> LqrDesign {
        let s = self.model.params();
        match model {
            LqrModel::OneMode => LqrDesign {
                gains: vec![],
                stiffness: lqr::reduced_params(s).stiffness,
                upper_stiffness: 0.0,
                bottom_damping: 0.0,
            },
            LqrModel::TwoMode => {
                let p = lqr::two_mode_params(s);
                LqrDesign {
                    gains: vec![],
                    stiffness: p.lower_stiffness,
                    upper_stiffness: p.upper_stiffness,
                    bottom_damping: p.bottom_damping,
                }
            }
        }
    }
}

/// Checks the drive limits against steady drilling at the scenario's operating point and
/// at the set points each schedule entry brings in force: a limit the steady load needs more
/// than is an error naming the entry (the drive could never hold that set point).
pub fn check_limits(model: &Drillstring) -> Result<(), ModelError> {
    let s = model.params();
    let mo = s.motor();
    let limits = s.motor_limits();
    if !s.drive().uses_motor() || limits == MotorLimits::default() {
        return Ok(());
    }
    let mut omega = s.operation().rotary_speed_rad_s;
    let mut wob = match s.autodriller_wob_n() {
        Some(w) if s.autodriller().enabled => w,
        _ => s.operation().wob_n,
    };
    let mut points = vec![("operation".to_string(), omega, wob)];
    for (k, e) in s.schedule().iter().enumerate() {
        if e.rotary_speed_rad_s.is_none() && e.wob_n.is_none() {
            continue;
        }
        omega = e.rotary_speed_rad_s.unwrap_or(omega);
        wob = e.wob_n.unwrap_or(wob);
        points.push((format!("schedule[{k}]"), omega, wob));
    }
    for (at, omega, wob) in points {
        // On this model's plan: the motor's steady current and voltage do not depend on
        // which motor drive holds them, nor on the schedule or the layers below.
        let sd = model.steady_at(omega, wob)?;
        let invalid = |field: &str, value: f64, rule: String| {
            ModelError::Scenario(ScenarioError::Invalid {
                field: field.into(),
                value: value.to_string(),
                rule,
            })
        };
        let point = format!(
            "steady drilling at {at} (ω = {omega} rad/s, WOB = {} kN)",
            wob * 1e-3
        );
        if let Some(limit) = limits.current_a.filter(|&a| a <= sd.current_a) {
            return Err(invalid(
                "motor.current_limit_a",
                limit,
                format!(
                    "must exceed the current {:.1} A (table torque {:.2} kN m) of {point}",
                    sd.current_a,
                    sd.current_a * mo.gear_ratio * mo.torque_constant_n_m_a * 1e-3
                ),
            ));
        }
        if let Some(limit) = limits.voltage_v.filter(|&v| v <= sd.voltage_v) {
            return Err(invalid(
                "motor.voltage_limit_v",
                limit,
                format!("must exceed the voltage {:.1} V of {point}", sd.voltage_v),
            ));
        }
    }
    Ok(())
}

/// SoftSpeed tuning (Kyllingstad & Nessjøen, SPE/IADC 119660, 2009): P = the drill pipe's
/// torsional characteristic impedance J_p √(G ρ), I = ω_s² J_top with ω_s = √(K_t / J), the
/// stick-slip frequency of the reduced model of Sec. III. Returns (P, I).
pub fn soft_speed_gains(s: &crate::model::Params) -> (f64, f64) {
    let impedance = pipe_impedance(s);
    let r = lqr::reduced_params(s);
    let omega_s2 = r.stiffness / r.bottom_inertia;
    (impedance, omega_s2 * r.top_inertia)
}

/// The drill pipe's torsional characteristic impedance J_p √(G ρ) (N m s/rad): the top
/// pipe section's, the line the surface drives.
pub fn pipe_impedance(s: &crate::model::Params) -> f64 {
    let top = s
        .segments()
        .iter()
        .find(|g| g.section == crate::model::geometry::SectionKind::Pipe)
        .expect("a validated string has a pipe section");
    top.polar_moment_m4 * (top.shear_modulus_pa * top.density_kg_m3).sqrt()
}
