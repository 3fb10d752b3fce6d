//! ROS34PW2 on the drillstring: the Fig. 10 metrics as BS3 gives them, a drive that switches
//! its law mid-run (the LQR of Fig. 11), the step count's independence of the segment
//! count, and what `auto` takes on a stiff model of few states.

use drillsim::model::Drillstring;
use drillsim::scenario::Scenario;
use drillsim::sim::{run, RunResult};

fn run_with(mut s: Scenario, method: &str) -> RunResult {
    s.set(&format!("simulation.method={method}")).unwrap();
    run(&Drillstring::new(&s).unwrap(), |_| {}).unwrap()
}

fn fig(name: &str) -> Scenario {
    let path = format!("{}/../../scenarios/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    Scenario::from_file(std::path::Path::new(&path)).unwrap()
}

/// The metrics of the convergence band within 0.5 % of each other (docs/solver.md).
fn assert_same_metrics(a: &RunResult, b: &RunResult) {
    let (ma, mb) = (&a.metrics, &b.metrics);
    assert_eq!(ma.stick_slip, mb.stick_slip);
    assert_eq!(ma.bit_bounce, mb.bit_bounce);
    for (name, x, y) in [
        ("ssi", ma.ssi, mb.ssi),
        ("stuck fraction", ma.stuck_fraction, mb.stuck_fraction),
        (
            "bit speed min",
            ma.bit_speed_min_rad_s,
            mb.bit_speed_min_rad_s,
        ),
        (
            "bit speed max",
            ma.bit_speed_max_rad_s,
            mb.bit_speed_max_rad_s,
        ),
        (
            "bit speed mean",
            ma.bit_speed_mean_rad_s,
            mb.bit_speed_mean_rad_s,
        ),
        ("mean ROP", ma.mean_rop_m_h, mb.mean_rop_m_h),
    ] {
        assert!(
            (x - y).abs() <= 5e-3 * x.abs(),
            "{name}: {} {x} vs {} {y}",
            a.solver.method,
            b.solver.method
        );
    }
}

/// Every metric of the convergence band within 0.5 % of BS3's (docs/solver.md).
#[test]
fn fig10_metrics_match_bs3() {
    let (a, b) = (
        run_with(Scenario::default(), "bs3"),
        run_with(Scenario::default(), "ros34pw2"),
    );
    assert_same_metrics(&a, &b);
    // The work is the stability limit's, not the method's: far fewer steps.
    assert!(
        b.solver.steps * 3 < a.solver.steps,
        "{} vs {}",
        b.solver.steps,
        a.solver.steps
    );
}

/// The LQR switched on at 40 s reads states the conventional drive did not: the pattern is
/// found anew at the switch, else the new feedback is explicit and the step collapses
/// (685 337 steps before this was done, against BS3's 182 760).
#[test]
fn a_drive_switching_its_law_keeps_the_step() {
    let (a, b) = (
        run_with(fig("fig11"), "bs3"),
        run_with(fig("fig11"), "ros34pw2"),
    );
    assert!(
        b.solver.steps < a.solver.steps / 3,
        "{} vs {}",
        b.solver.steps,
        a.solver.steps
    );
    assert!(!b.metrics.stick_slip && !b.metrics.bit_bounce);
    assert!((a.metrics.ssi - b.metrics.ssi).abs() < 0.02 * a.metrics.ssi);
}

/// At 1/50/50 BS3's step shrinks with the segments; ROS34PW2's does not.
#[test]
fn the_step_count_does_not_grow_with_the_segments() {
    let at = |segments: u32, method: &str| {
        let mut s = Scenario::default();
        s.string.pipe.segments = segments;
        s.string.collar.segments = segments;
        s.simulation.duration_s = 20.0;
        s.simulation.metrics_window_s = 5.0;
        run_with(s, method).solver.steps
    };
    let (r10, r50) = (at(10, "ros34pw2"), at(50, "ros34pw2"));
    assert!(
        r50 < r10 + r10 / 4,
        "ros34pw2: {r10} steps at 1/10/10, {r50} at 1/50/50"
    );
    let b50 = at(50, "bs3");
    assert!(
        b50 > 10 * r50,
        "bs3 {b50} vs ros34pw2 {r50} steps at 1/50/50"
    );
}

/// `auto` judges a small model by its fastest rate too: Fig. 10 at 1/10/10 (|λ| ≈ 4600 1/s,
/// docs/solver.md) stays on BS3, while the same 95 states over a 201 m well — a drill pipe
/// of about one metre in ten segments — take ROS34PW2, whose metrics there are BS3's.
#[test]
fn auto_takes_the_implicit_method_on_a_stiff_small_model() {
    let short = |extra: &[&str]| {
        let mut s = Scenario::default();
        for a in [
            "simulation.duration_s=0.3",
            "simulation.metrics_window_s=0.2",
        ]
        .iter()
        .chain(extra)
        {
            s.set(a).unwrap();
        }
        s
    };
    let fig10 = run_with(short(&[]), "auto");
    assert!(
        fig10.solver.method.starts_with("bs3"),
        "{}",
        fig10.solver.method
    );
    let stiff = short(&["string.depth_m=201"]);
    let auto = run_with(stiff.clone(), "auto");
    assert_eq!(auto.solver.states, fig10.solver.states);
    assert!(
        auto.solver.method.starts_with("ros34pw2"),
        "{}",
        auto.solver.method
    );
    let bs3 = run_with(stiff, "bs3");
    assert_same_metrics(&bs3, &auto);
    // BS3 is held to its stability limit there: hundreds of times the steps.
    assert!(
        auto.solver.steps * 100 < bs3.solver.steps,
        "{} vs {}",
        auto.solver.steps,
        bs3.solver.steps
    );
}

/// An explicit method forced on that stiff model is refused at once when its stability
/// alone needs more steps than the limit (300 s at ~1 µs a step), instead of running into
/// the limit after many minutes; the message names the rate and the way out.
#[test]
fn an_explicit_run_that_cannot_finish_is_refused_before_it_starts() {
    let mut s = Scenario::default();
    for a in [
        "string.depth_m=201",
        "simulation.duration_s=300",
        "simulation.method=bs3",
    ] {
        s.set(a).unwrap();
    }
    let started = std::time::Instant::now();
    let e = run(&Drillstring::new(&s).unwrap(), |_| {}).unwrap_err();
    let text = e.to_string();
    assert!(
        matches!(e, drillsim::sim::SimError::TooMuchWork { .. })
            && text.contains("fastest rate, 2.524e6 1/s")
            && text.contains("at least 3.0e8 steps")
            && text.contains("method = \"auto\""),
        "{text}"
    );
    assert!(
        started.elapsed().as_secs_f64() < 5.0,
        "refused only after {:?}",
        started.elapsed()
    );
    // The same run under auto is accepted (ROS34PW2); the refusal is the method's.
    s.set("simulation.method=auto").unwrap();
    assert!(drillsim::sim::Stepper::new(&Drillstring::new(&s).unwrap()).is_ok());
}

/// A layer reached at 20 s triples the contact's damping, a parameter of the stiff part:
/// the run with its kept matrices is BS3's within the band, and its switches take a kept
/// matrix far more often than a new Jacobian. (That the key moves with the layer is shown
/// on the bouncing mass in `implicit.rs`: a W-method stays accurate with a stale matrix, so
/// metrics alone cannot show it.)
#[test]
fn a_layer_that_stiffens_the_contact_keeps_ros34pw2_on_bs3() {
    let mut s = Scenario::from_toml(
        "[[rock.layer]]\nname = \"stiff contact\"\nat_s = 20.0\ncontact_damping_n_s_m = 4.5e5\n",
        "test",
    )
    .unwrap();
    drillsim::scenario::validate(&s).unwrap();
    let bs3 = run_with(s.clone(), "bs3");
    s.set("simulation.method=ros34pw2").unwrap();
    let ros = run(&Drillstring::new(&s).unwrap(), |_| {}).unwrap();
    assert!(ros.events.iter().any(|e| e.kind == "layer"));
    assert_same_metrics(&bs3, &ros);
    assert!(
        ros.solver.reused_matrices > ros.solver.events / 2,
        "{} of {} switches took a kept matrix",
        ros.solver.reused_matrices,
        ros.solver.events
    );
}
