//! From a scenario's `[drive]` to a [`Drive`]: gains, tuning rules and the reference
//! values of steady drilling.

use super::{lqr, Drive, LqrLaw, MotorTorqueLaw};
use crate::linalg::care::CareError;
use crate::model::{Drillstring, InitialState, ModelError, SteadyDrilling};
use crate::scenario::{DriveSpec, InitialKind, ScenarioError};

/// Builds the drive a scenario asks for, referred to its steady drilling state.
pub fn drive_for(model: &Drillstring, init: &InitialState) -> Result<Drive, CareError> {
    drive_of(model, &model.scenario().drive, &init.steady)
}

/// Builds the drive `spec` for `model`, referred to the steady drilling state `sd` at the
/// scenario's operating point (the design point of every drive).
pub fn drive_of(
    model: &Drillstring,
    spec: &DriveSpec,
    sd: &SteadyDrilling,
) -> Result<Drive, CareError> {
    let s = model.params();
    let omega = s.operation.rotary_speed_rad_s;
    Ok(match spec {
        DriveSpec::Conventional => Drive::Conventional {
            v_ref: sd.voltage_v,
            omega_d: omega,
        },
        DriveSpec::Strs { .. } => Drive::Strs,
        DriveSpec::StrsMotor {
            stiffness_n_m_rad,
            damping_n_m_s_rad,
            current_loop_rad_s,
        } => motor_torque(
            model,
            sd,
            *stiffness_n_m_rad,
            *damping_n_m_s_rad,
            *current_loop_rad_s,
        ),
        DriveSpec::SoftSpeed { current_loop_rad_s } => {
            let (p, i) = soft_speed_gains(s);
            motor_torque(model, sd, i, p, *current_loop_rad_s)
        }
        DriveSpec::Lqr {
            switch_on_s,
            gains,
            feedback,
            model: reduced,
        } => {
            // T_ss: the bit torque at ω_d plus every mud torque (SPEC §5).
            let mud: f64 = model.segments().iter().map(|g| g.mud_torque).sum::<f64>() * omega;
            let (gains, twist, two_mode) = match reduced {
                crate::scenario::LqrModel::OneMode => {
                    let gains: [f64; 5] = if gains.len() == 5 {
                        [gains[0], gains[1], gains[2], gains[3], gains[4]]
                    } else {
                        lqr::design(s, &lqr::Weights::default())?.gains
                    };
                    let p = lqr::reduced_params(s);
                    (gains, (sd.tob_n_m + mud) / p.stiffness, None)
                }
                crate::scenario::LqrModel::TwoMode => {
                    let k = if gains.len() == 7 {
                        gains.clone()
                    } else {
                        lqr::two_mode_design(s)?.0
                    };
                    let p = lqr::two_mode_params(s);
                    // The lower spring carries the bit's torque and the bottom's mud torque;
                    // the upper one all of it.
                    let lower = (sd.tob_n_m + p.bottom_damping * omega) / p.lower_stiffness;
                    let terms = crate::controllers::TwoModeTerms {
                        upper_twist_gain: k[3],
                        middle_speed_gain: k[4],
                        upper_twist: (sd.tob_n_m + mud) / p.upper_stiffness,
                    };
                    ([k[0], k[1], k[2], k[5], k[6]], lower, Some(terms))
                }
            };
            let law = LqrLaw {
                gains,
                v_ref: sd.voltage_v,
                current: sd.current_a,
                twist,
                omega_d: omega,
                switch_on_s: *switch_on_s,
                on: *switch_on_s <= 0.0,
                observer_feedback: *feedback == crate::scenario::Feedback::Observer,
                two_mode,
            };
            Drive::Lqr { law }
        }
    })
}

/// Checks the drive limits against steady drilling at the scenario's operating point and
/// at the set points each schedule entry brings in force: a limit the steady load needs more
/// than is an error naming the entry (the drive could never hold that set point).
pub fn check_limits(model: &Drillstring) -> Result<(), ModelError> {
    let s = model.params();
    let mo = &s.motor;
    if !s.drive.uses_motor() || (mo.current_limit_a <= 0.0 && mo.voltage_limit_v <= 0.0) {
        return Ok(());
    }
    let mut omega = s.operation.rotary_speed_rad_s;
    let mut wob = if s.autodriller.enabled && s.autodriller.wob_n > 0.0 {
        s.autodriller.wob_n
    } else {
        s.operation.wob_n
    };
    let mut points = vec![("operation".to_string(), omega, wob)];
    for (k, e) in s.schedule.iter().enumerate() {
        if e.rotary_speed_rad_s.is_none() && e.wob_n.is_none() {
            continue;
        }
        omega = e.rotary_speed_rad_s.unwrap_or(omega);
        wob = e.wob_n.unwrap_or(wob);
        points.push((format!("schedule[{k}]"), omega, wob));
    }
    for (at, omega, wob) in points {
        let mut p = s.scenario().clone();
        p.schedule.clear();
        p.rock.layer.clear();
        p.autodriller.enabled = false;
        p.initial.state = InitialKind::Steady;
        p.operation.rotary_speed_rad_s = omega;
        p.operation.wob_n = wob;
        p.drive = DriveSpec::Conventional;
        let sd = Drillstring::new(&p)?.initial_state()?.steady;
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
        if mo.current_limit_a > 0.0 && mo.current_limit_a <= sd.current_a {
            return Err(invalid(
                "motor.current_limit_a",
                mo.current_limit_a,
                format!(
                    "must exceed the current {:.1} A (table torque {:.2} kN m) of {point}",
                    sd.current_a,
                    sd.current_a * mo.gear_ratio * mo.torque_constant_n_m_a * 1e-3
                ),
            ));
        }
        if mo.voltage_limit_v > 0.0 && mo.voltage_limit_v <= sd.voltage_v {
            return Err(invalid(
                "motor.voltage_limit_v",
                mo.voltage_limit_v,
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
    let p = &s.string.pipe;
    let jp =
        std::f64::consts::PI / 32.0 * (p.outer_diameter_m.powi(4) - p.inner_diameter_m.powi(4));
    let impedance = jp * (s.material.shear_modulus_pa * s.material.density_kg_m3).sqrt();
    let r = lqr::reduced_params(s);
    let omega_s2 = r.stiffness / r.bottom_inertia;
    (impedance, omega_s2 * r.top_inertia)
}

fn motor_torque(
    model: &Drillstring,
    sd: &SteadyDrilling,
    k: f64,
    c: f64,
    current_loop: f64,
) -> Drive {
    let mo = &model.scenario().motor;
    let nk = mo.gear_ratio * mo.torque_constant_n_m_a;
    Drive::MotorTorque(MotorTorqueLaw {
        stiffness: k,
        damping: c,
        wind_up: nk * sd.current_a / k,
        current_loop,
        torque_per_amp: nk,
        resistance: mo.resistance_ohm,
        inductance: mo.inductance_h,
    })
}
