//! From a scenario's `[drive]` to a [`Drive`]: gains, tuning rules and the reference
//! values of steady drilling.

use super::{lqr, Drive, LqrLaw, MotorTorqueLaw};
use crate::linalg::care::CareError;
use crate::model::{Drillstring, InitialState};
use crate::scenario::{DriveSpec, InitialKind};

/// Builds the drive a scenario asks for, referred to its steady drilling state.
pub fn drive_for(model: &Drillstring, init: &InitialState) -> Result<Drive, CareError> {
    let s = &model.scenario;
    let ramp_s = if s.initial.state == InitialKind::Static {
        s.initial.ramp_s
    } else {
        0.0
    };
    let sd = &init.steady;
    Ok(match &s.drive {
        DriveSpec::Conventional => Drive::Conventional {
            v_ref: sd.voltage_v,
            ramp_s,
        },
        DriveSpec::Strs { .. } => Drive::Strs {
            omega_d: s.operation.rotary_speed_rad_s,
            ramp_s,
        },
        DriveSpec::StrsMotor {
            stiffness_n_m_rad,
            damping_n_m_s_rad,
            current_loop_rad_s,
        } => motor_torque(
            model,
            init,
            *stiffness_n_m_rad,
            *damping_n_m_s_rad,
            *current_loop_rad_s,
            ramp_s,
        ),
        DriveSpec::SoftSpeed { current_loop_rad_s } => {
            let (p, i) = soft_speed_gains(s);
            motor_torque(model, init, i, p, *current_loop_rad_s, ramp_s)
        }
        DriveSpec::Lqr { switch_on_s, gains } => {
            let gains: [f64; 5] = if gains.len() == 5 {
                [gains[0], gains[1], gains[2], gains[3], gains[4]]
            } else {
                lqr::design(s, &lqr::Weights::default())?.gains
            };
            let p = lqr::reduced_params(s);
            let omega = s.operation.rotary_speed_rad_s;
            // T_ss: the bit torque at ω_d plus every mud torque (SPEC §5).
            let mud: f64 = model.segments.iter().map(|g| g.mud_torque).sum::<f64>() * omega;
            let law = LqrLaw {
                gains,
                v_ref: sd.voltage_v,
                current: sd.current_a,
                twist: (sd.tob_n_m + mud) / p.stiffness,
                omega_d: omega,
                switch_on_s: *switch_on_s,
                angle_on: (*switch_on_s <= 0.0).then_some(init.x[model.idx.table_angle]),
            };
            Drive::Lqr { law, ramp_s }
        }
    })
}

/// SoftSpeed tuning (Kyllingstad & Nessjøen, SPE/IADC 119660, 2009): P = the drill pipe's
/// torsional characteristic impedance J_p √(G ρ), I = ω_s² J_top with ω_s = √(K_t / J), the
/// stick-slip frequency of the reduced model of Sec. III. Returns (P, I).
pub fn soft_speed_gains(s: &crate::scenario::Scenario) -> (f64, f64) {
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
    init: &InitialState,
    k: f64,
    c: f64,
    current_loop: f64,
    ramp_s: f64,
) -> Drive {
    let s = &model.scenario;
    let mo = &s.motor;
    let nk = mo.gear_ratio * mo.torque_constant_n_m_a;
    Drive::MotorTorque(MotorTorqueLaw {
        stiffness: k,
        damping: c,
        omega_d: s.operation.rotary_speed_rad_s,
        ramp_s,
        wind_up: nk * init.steady.current_a / k,
        angle_0: init.x[model.idx.table_angle],
        current_loop,
        torque_per_amp: nk,
        resistance: mo.resistance_ohm,
        inductance: mo.inductance_h,
    })
}
