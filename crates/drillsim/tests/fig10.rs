//! The paper's Fig. 10 case: stick-slip with bit-bounce, and the convergence of its
//! metrics with the solver tolerance and the stick band.

use drillsim::model::Drillstring;
use drillsim::scenario::Scenario;
use drillsim::sim::metrics::Metrics;

fn metrics(sets: &[&str]) -> Metrics {
    let mut s = Scenario::default();
    for a in sets {
        s.set(a).unwrap();
    }
    drillsim::scenario::validate(&s).unwrap();
    let m = Drillstring::new(&s).unwrap();
    drillsim::sim::run(&m, |_| {}).unwrap().metrics
}

fn close(a: &Metrics, b: &Metrics, what: &str) {
    assert_eq!(a.stick_slip, b.stick_slip, "{what}: stick-slip flag");
    assert_eq!(a.bit_bounce, b.bit_bounce, "{what}: bit-bounce flag");
    for (name, x, y) in [
        ("ssi", a.ssi, b.ssi),
        (
            "bit_speed_mean",
            a.bit_speed_mean_rad_s,
            b.bit_speed_mean_rad_s,
        ),
        (
            "bit_speed_max",
            a.bit_speed_max_rad_s,
            b.bit_speed_max_rad_s,
        ),
        ("mean_rop", a.mean_rop_m_s, b.mean_rop_m_s),
        ("stuck_fraction", a.stuck_fraction, b.stuck_fraction),
    ] {
        assert!(
            (x - y).abs() <= 0.005 * x.abs(),
            "{what}: {name} moved from {x} to {y} (> 0.5 %, the band README.md and docs/solver.md state)"
        );
    }
}

#[test]
fn fig10_sticks_slips_and_bounces_and_converges() {
    let base = metrics(&[]);
    assert!(base.stick_slip, "Fig. 10 must show stick-slip: {base:?}");
    assert!(base.bit_bounce, "Fig. 10 must show bit-bounce: {base:?}");
    assert!(
        base.lift_offs > 0
            && base.bit_speed_min_rad_s <= 0.0
            && base.bit_speed_max_rad_s > 3.0 * 15.0
    );
    let tight = metrics(&["simulation.rtol=1e-6", "simulation.atol=1e-6"]);
    close(&base, &tight, "tolerance / 10");
    let band = metrics(&["rock.stick_speed_rad_s=0.025"]);
    close(&base, &band, "omega_stick / 2");
}

#[test]
fn the_readme_fig10_metrics_hold_to_their_printed_digits() {
    // README.md, "The Fig. 10 case": each number to half a unit of its last printed digit.
    let m = metrics(&[]);
    let near = |name: &str, got: f64, want: f64, half_unit: f64| {
        assert!(
            (got - want).abs() <= half_unit,
            "{name}: {got}, README says {want}"
        );
    };
    near("SSI", m.ssi, 1.874, 5e-4);
    near("stuck fraction", m.stuck_fraction, 0.447, 5e-4);
    assert_eq!(m.lift_offs, 8);
    near("off bottom %", 100.0 * m.off_bottom_fraction, 1.35, 5e-3);
    near("bit speed min", m.bit_speed_min_rad_s, -6.84, 5e-3);
    near("bit speed max", m.bit_speed_max_rad_s, 73.33, 5e-3);
    near("bit speed mean", m.bit_speed_mean_rad_s, 21.39, 5e-3);
    near("mean ROP m/h", m.mean_rop_m_h, 25.4, 0.05);
}

#[test]
fn static_start_spins_up_from_rest() {
    let m = metrics(&[
        "initial.state=\"static\"",
        "simulation.duration_s=20",
        "simulation.metrics_window_s=5",
    ]);
    assert!(m.bit_speed_max_rad_s > 1.0, "{m:?}");
    assert!(m.mean_rop_m_s > 0.0);
}
