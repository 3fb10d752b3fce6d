//! Range checks of every scenario field. The first violation is returned, naming the
//! field, its value and the allowed range.

use super::{DriveSpec, Scenario, ScenarioError};

struct Checker(Vec<ScenarioError>);

/// A number as a person writes it: 0.01, 200, 1e-12.
fn short(x: f64) -> String {
    if x != 0.0 && (x.abs() < 1e-3 || x.abs() >= 1e6) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

impl Checker {
    fn fail(&mut self, field: &str, value: impl ToString, rule: &str) {
        self.0.push(ScenarioError::Invalid {
            field: field.into(),
            value: value.to_string(),
            rule: rule.into(),
        });
    }
    fn positive(&mut self, field: &str, v: f64) {
        if !(v.is_finite() && v > 0.0) {
            self.fail(field, v, "must be a finite number > 0");
        }
    }
    fn non_negative(&mut self, field: &str, v: f64) {
        if !(v.is_finite() && v >= 0.0) {
            self.fail(field, v, "must be a finite number >= 0");
        }
    }
    fn finite(&mut self, field: &str, v: f64) {
        if !v.is_finite() {
            self.fail(field, v, "must be a finite number");
        }
    }
    fn range(&mut self, field: &str, v: f64, lo: f64, hi: f64) {
        if !(v.is_finite() && v >= lo && v <= hi) {
            self.fail(
                field,
                v,
                &format!("must lie in [{}, {}]", short(lo), short(hi)),
            );
        }
    }
    fn segments(&mut self, field: &str, n: u32) {
        if !(1..=2000).contains(&n) {
            self.fail(field, n, "must be a whole number from 1 to 2000");
        }
    }
    fn tube(&mut self, name: &str, od: f64, id: f64) {
        self.positive(&format!("{name}.outer_diameter_m"), od);
        self.non_negative(&format!("{name}.inner_diameter_m"), id);
        if od.is_finite() && id.is_finite() && id >= od {
            self.fail(
                &format!("{name}.inner_diameter_m"),
                id,
                &format!("must be less than {name}.outer_diameter_m ({od})"),
            );
        }
    }
}

/// Checks every field of `s`; returns the first problem found.
pub fn validate(s: &Scenario) -> Result<(), ScenarioError> {
    let mut c = Checker(vec![]);
    let st = &s.string;
    c.positive("string.kelly.length_m", st.kelly.length_m);
    c.positive("string.collar.length_m", st.collar.length_m);
    c.positive("string.depth_m", st.depth_m);
    if st.depth_m.is_finite() && st.collar.length_m.is_finite() && st.depth_m <= st.collar.length_m
    {
        c.fail(
            "string.depth_m",
            st.depth_m,
            &format!(
                "must exceed string.collar.length_m ({}): the pipe length is depth − collar length",
                st.collar.length_m
            ),
        );
    }
    c.tube(
        "string.kelly",
        st.kelly.outer_diameter_m,
        st.kelly.inner_diameter_m,
    );
    c.tube(
        "string.pipe",
        st.pipe.outer_diameter_m,
        st.pipe.inner_diameter_m,
    );
    c.tube(
        "string.collar",
        st.collar.outer_diameter_m,
        st.collar.inner_diameter_m,
    );
    c.segments("string.kelly.segments", st.kelly.segments);
    c.segments("string.pipe.segments", st.pipe.segments);
    c.segments("string.collar.segments", st.collar.segments);
    let dw = s.well.wellbore_diameter_m;
    c.positive("well.wellbore_diameter_m", dw);
    for (name, od) in [
        ("string.pipe", st.pipe.outer_diameter_m),
        ("string.collar", st.collar.outer_diameter_m),
    ] {
        if od.is_finite() && dw.is_finite() && od >= dw {
            c.fail(
                &format!("{name}.outer_diameter_m"),
                od,
                &format!(
                    "must be less than well.wellbore_diameter_m ({dw}): the annulus must be open"
                ),
            );
        }
    }
    c.non_negative("well.gravity_m_s2", s.well.gravity_m_s2);
    c.positive("material.youngs_modulus_pa", s.material.youngs_modulus_pa);
    c.positive("material.shear_modulus_pa", s.material.shear_modulus_pa);
    c.positive("material.density_kg_m3", s.material.density_kg_m3);
    c.range(
        "material.damping_ratio",
        s.material.damping_ratio,
        0.0,
        10.0,
    );
    c.positive("rig.derrick_stiffness_n_m", s.rig.derrick_stiffness_n_m);
    c.non_negative("rig.swivel_mass_kg", s.rig.swivel_mass_kg);
    c.positive("bit.diameter_m", s.bit.diameter_m);
    c.positive("bit.mass_kg", s.bit.mass_kg);
    c.non_negative("bit.polar_inertia_kg_m2", s.bit.polar_inertia_kg_m2);
    c.non_negative("bit.mud_torque_n_m_s", s.bit.mud_torque_n_m_s);
    let r = &s.rock;
    c.positive("rock.contact_stiffness_n_m", r.contact_stiffness_n_m);
    c.non_negative("rock.contact_damping_n_s_m", r.contact_damping_n_s_m);
    c.non_negative("rock.surface_amplitude_m", r.surface_amplitude_m);
    c.finite("rock.bit_factor", r.bit_factor);
    c.non_negative("rock.threshold_force_n", r.threshold_force_n);
    c.non_negative("rock.friction_mu0", r.friction_mu0);
    c.finite("rock.friction_alpha", r.friction_alpha);
    c.non_negative("rock.friction_beta", r.friction_beta);
    c.positive("rock.friction_gamma", r.friction_gamma);
    c.finite("rock.friction_nu", r.friction_nu);
    c.non_negative("rock.cutting_xi", r.cutting_xi);
    c.positive("rock.rop_c1", r.rop_c1);
    if !(r.rop_c2.is_finite() && r.rop_c2 < 0.0) {
        c.fail(
            "rock.rop_c2",
            r.rop_c2,
            "must be a finite number < 0 (the ROP threshold of Eq. 10)",
        );
    }
    c.positive("rock.stick_speed_rad_s", r.stick_speed_rad_s);
    let m = &s.mud;
    c.non_negative("mud.density_kg_m3", m.density_kg_m3);
    if m.density_kg_m3.is_finite()
        && s.material.density_kg_m3.is_finite()
        && m.density_kg_m3 >= s.material.density_kg_m3
    {
        c.fail(
            "mud.density_kg_m3",
            m.density_kg_m3,
            "must be less than material.density_kg_m3 (the string would float)",
        );
    }
    c.non_negative("mud.flow_mean_m3_s", m.flow_mean_m3_s);
    c.non_negative("mud.flow_amplitude_m3_s", m.flow_amplitude_m3_s);
    c.non_negative("mud.flow_frequency_rad_s", m.flow_frequency_rad_s);
    c.non_negative("mud.viscosity_pa_s", m.viscosity_pa_s);
    c.non_negative("mud.friction_factor_annulus", m.friction_factor_annulus);
    c.non_negative("mud.friction_factor_bore", m.friction_factor_bore);
    let mo = &s.motor;
    c.positive("motor.inductance_h", mo.inductance_h);
    c.non_negative("motor.resistance_ohm", mo.resistance_ohm);
    c.positive("motor.torque_constant_n_m_a", mo.torque_constant_n_m_a);
    c.positive("motor.gear_ratio", mo.gear_ratio);
    c.non_negative("motor.rotor_inertia_kg_m2", mo.rotor_inertia_kg_m2);
    c.positive("motor.table_inertia_kg_m2", mo.table_inertia_kg_m2);
    c.non_negative("motor.table_damping_n_m_s", mo.table_damping_n_m_s);
    let w = s.operation.rotary_speed_rad_s;
    if !(w.is_finite() && w > 0.0 && w <= 200.0) {
        c.fail(
            "operation.rotary_speed_rad_s",
            w,
            "must lie in (0, 200]: steady drilling needs a positive rotary speed",
        );
    }
    c.positive("operation.wob_n", s.operation.wob_n);
    match &s.drive {
        DriveSpec::Conventional => {}
        DriveSpec::Strs {
            stiffness_n_m_rad,
            damping_n_m_s_rad,
        } => {
            c.positive("drive.stiffness_n_m_rad", *stiffness_n_m_rad);
            c.non_negative("drive.damping_n_m_s_rad", *damping_n_m_s_rad);
        }
        DriveSpec::StrsMotor {
            stiffness_n_m_rad,
            damping_n_m_s_rad,
            current_loop_rad_s,
        } => {
            c.positive("drive.stiffness_n_m_rad", *stiffness_n_m_rad);
            c.non_negative("drive.damping_n_m_s_rad", *damping_n_m_s_rad);
            c.positive("drive.current_loop_rad_s", *current_loop_rad_s);
        }
        DriveSpec::SoftSpeed { current_loop_rad_s } => {
            c.positive("drive.current_loop_rad_s", *current_loop_rad_s)
        }
        DriveSpec::Lqr { switch_on_s, gains } => {
            c.non_negative("drive.switch_on_s", *switch_on_s);
            if !(gains.is_empty() || gains.len() == 5) {
                c.fail(
                    "drive.gains",
                    format!("{gains:?}"),
                    "must be empty (designed) or hold the five gains K1..K5",
                );
            }
            for (k, g) in gains.iter().enumerate() {
                c.finite(&format!("drive.gains[{k}]"), *g);
            }
        }
    }
    let ms = &s.measurement;
    c.range("measurement.drive_rate_hz", ms.drive_rate_hz, 0.0, 1e5);
    for (name, ch) in super::CHANNELS.iter().zip(ms.channels()) {
        c.non_negative(&format!("measurement.{name}.noise"), ch.noise);
        c.range(
            &format!("measurement.{name}.sample_rate_hz"),
            ch.sample_rate_hz,
            0.0,
            1e5,
        );
        if ch.noise > 0.0 && ch.sample_rate_hz <= 0.0 && ms.drive_rate_hz <= 0.0 {
            c.fail(
                &format!("measurement.{name}.sample_rate_hz"),
                ch.sample_rate_hz,
                "must be > 0 when the channel has noise, unless measurement.drive_rate_hz > 0 (noise is drawn once per sample)",
            );
        }
    }
    c.non_negative("initial.ramp_s", s.initial.ramp_s);
    let sim = &s.simulation;
    c.positive("simulation.duration_s", sim.duration_s);
    c.positive("simulation.output_interval_s", sim.output_interval_s);
    c.range("simulation.rtol", sim.rtol, 1e-12, 1e-2);
    c.range("simulation.atol", sim.atol, 1e-14, 1e-1);
    c.positive("simulation.max_step_s", sim.max_step_s);
    c.positive("simulation.metrics_window_s", sim.metrics_window_s);
    if sim.output_interval_s.is_finite()
        && sim.duration_s.is_finite()
        && sim.duration_s / sim.output_interval_s > 2e7
    {
        c.fail(
            "simulation.output_interval_s",
            sim.output_interval_s,
            "gives more than 2e7 output rows; use a longer interval",
        );
    }
    match c.0.into_iter().next() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}
