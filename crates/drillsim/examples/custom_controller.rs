//! A controller of your own on the Fig. 10 string: a PI speed loop on the table speed,
//! V = V_ref + P (ω_set − ω_rt) + I ∫(ω_set − ω_rt) dt at 100 Hz, written against
//! `drillsim::controllers::Controller` and run with the step API beside the built-in
//! constant-voltage drive. `cargo run --release --example custom_controller`.

use drillsim::controllers::{Controller, DriveInput, Measurements};
use drillsim::model::Drillstring;
use drillsim::scenario::Scenario;
use drillsim::sim::Stepper;

struct SpeedPi {
    v_ref: f64,
    p: f64,
    i: f64,
    integral: f64,
    period: f64,
}

impl Controller for SpeedPi {
    fn period_s(&self) -> f64 {
        self.period
    }
    fn command(&mut self, m: &Measurements, input: &DriveInput) -> Result<f64, String> {
        let e = input.omega_set - m.table_speed;
        self.integral += e * self.period;
        Ok(self.v_ref + self.p * e + self.i * self.integral)
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let s = Scenario::default();
    let model = Drillstring::new(&s)?;
    let builtin = drillsim::sim::run(&model, |_| {})?;
    let v_ref = model.initial_state()?.steady.voltage_v;
    let mut stepper = Stepper::new(&model)?;
    stepper.set_controller(Box::new(SpeedPi {
        v_ref,
        p: 20.0,
        i: 20.0,
        integral: 0.0,
        period: 0.01,
    }))?;
    // Step through the run in 10 s pieces, as a co-simulation would.
    for k in 1..=10 {
        stepper.advance_to(10.0 * k as f64, |_| {})?;
        let m = stepper.measurements();
        println!(
            "t = {:5.1} s: table {:6.2} rad/s, bit {:6.2} rad/s, current {:6.1} A",
            stepper.time(),
            m.table_speed,
            m.bit_speed,
            m.current
        );
    }
    let pi = stepper.finish();
    for (name, r) in [
        ("constant voltage (built in)", &builtin),
        ("speed PI (this example)", &pi),
    ] {
        let m = &r.metrics;
        println!(
            "{name:28}: stick-slip {}, SSI {:.2}, bit speed {:.1}…{:.1} rad/s over {:.0}–{:.0} s",
            m.stick_slip,
            m.ssi,
            m.bit_speed_min_rad_s,
            m.bit_speed_max_rad_s,
            m.window_start_s,
            m.window_end_s
        );
    }
    Ok(())
}
