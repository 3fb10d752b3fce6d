//! A drive of a user's own with a filter state: Z-Torque written outside the library as a
//! sampled `Controller` (1 kHz), beside the built-in `z-torque` drive (drives/z_torque.rs,
//! continuous), both from steady drilling on Fig. 10's case (15 rad/s, where the conventional
//! drive stick-slips). Prints each run's metrics, the largest bit-speed difference and each
//! run's time.
//! `cargo run --release --example user_z_torque`.

use drillsim::controllers::{Controller, DriveInput, Measurements};
use drillsim::model::Drillstring;
use drillsim::scenario::Scenario;
use drillsim::sim::{column, Stepper};
use std::time::Instant;

/// ω_ref = ω_set − (T_s − T_lf)/Z, a PI on ω_ref − ω_rt made by the motor through its current
/// loop; T_lf follows T_s with the time constant t_hp (the low-frequency correction).
struct UserZTorque {
    impedance: f64,
    kp: f64,
    ki: f64,
    high_pass_s: f64,
    torque_per_amp: f64,
    resistance: f64,
    inductance: f64,
    current_loop: f64,
    period: f64,
    /// The filter state T_lf (N m), None until the first update.
    slow_torque: Option<f64>,
    /// ∫(ω_ref − ω_rt) dt (rad), started so the first command carries the torque now.
    angle_error: f64,
}

impl Controller for UserZTorque {
    fn period_s(&self) -> f64 {
        self.period
    }
    fn command(&mut self, m: &Measurements, input: &DriveInput) -> Result<f64, String> {
        let slow = *self.slow_torque.get_or_insert_with(|| {
            // Bumpless: take over with the motor's torque now in the integral.
            self.angle_error = self.torque_per_amp * m.current / self.ki;
            m.surface_torque
        });
        let omega_ref = input.omega_set - (m.surface_torque - slow) / self.impedance;
        let torque = self.ki * self.angle_error + self.kp * (omega_ref - m.table_speed);
        self.angle_error += (omega_ref - m.table_speed) * self.period;
        self.slow_torque = Some(slow + (m.surface_torque - slow) * self.period / self.high_pass_s);
        let i_cmd = torque / self.torque_per_amp;
        Ok(self.resistance * i_cmd
            + self.torque_per_amp * m.table_speed
            + self.inductance * self.current_loop * (i_cmd - m.current))
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut builtin_scenario = Scenario::default();
    builtin_scenario.set("drive.kind=\"z-torque\"")?;
    let model = Drillstring::new(&builtin_scenario)?;
    let start = Instant::now();
    let builtin = drillsim::sim::run(&model, |_| {})?;
    let builtin_s = start.elapsed().as_secs_f64();

    // The user's drive on the same string, in place of the conventional drive from t = 0.
    let plain = Scenario::default();
    let model = Drillstring::new(&plain)?;
    let p = model.params();
    let z = drillsim::controllers::setup::pipe_impedance(p);
    let user = UserZTorque {
        impedance: z,
        kp: 100.0 * z,
        ki: 5.0 * model.top_inertia(),
        high_pass_s: 10.0,
        torque_per_amp: p.motor().gear_ratio * p.motor().torque_constant_n_m_a,
        resistance: p.motor().resistance_ohm,
        inductance: p.motor().inductance_h,
        current_loop: 200.0,
        period: 1e-3,
        slow_torque: None,
        angle_error: 0.0,
    };
    let start = Instant::now();
    let mut stepper = Stepper::new(&model)?;
    stepper.set_controller(Box::new(user))?;
    stepper.advance_to(plain.simulation.duration_s, |_| {})?;
    let mine = stepper.finish();
    let user_s = start.elapsed().as_secs_f64();

    let (t, b) = (column("time_s"), column("bit_speed_rad_s"));
    // Row by row at the same times (the step API may write a row twice where it stopped).
    let mut largest: f64 = 0.0;
    let mut other = mine.rows.iter().peekable();
    for x in &builtin.rows {
        while other.next_if(|y| y[t] < x[t] - 1e-9).is_some() {}
        if let Some(y) = other.peek().filter(|y| (y[t] - x[t]).abs() < 1e-9) {
            largest = largest.max((x[b] - y[b]).abs());
        }
    }
    for (name, r, secs) in [
        ("z-torque (built in, continuous)", &builtin, builtin_s),
        ("z-torque (this example, 1 kHz)", &mine, user_s),
    ] {
        let m = &r.metrics;
        println!(
            "{name:32}: SSI {:.3}, bit speed {:.2}…{:.2} rad/s over {:.0}–{:.0} s, run {:.2} s",
            m.ssi,
            m.bit_speed_min_rad_s,
            m.bit_speed_max_rad_s,
            m.window_start_s,
            m.window_end_s,
            secs
        );
    }
    println!("largest bit-speed difference: {largest:.4} rad/s");
    Ok(())
}
