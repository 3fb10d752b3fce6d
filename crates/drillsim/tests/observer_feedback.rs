//! The LQR fed by the observer (docs/observer.md): the linearisations of plant + observer +
//! LQR (continuous, and sampled as it runs) against simulated growth, the Fig. 11 case, and
//! the runaway stop of an unstable loop.

use drillsim::analysis::stability::{sampled_loop, stability};
use drillsim::model::Drillstring;
use drillsim::scenario::{validate, Scenario};
use drillsim::sim::{column, SimError};
use drillsim::solver::SolveError;

fn file(name: &str) -> Scenario {
    let path = format!(
        "{}/scenarios/{name}.toml",
        concat!(env!("CARGO_MANIFEST_DIR"), "/../..")
    );
    let s = Scenario::from_file(std::path::Path::new(&path)).unwrap();
    validate(&s).unwrap();
    s
}

/// The Fig. 11 string with the observer-fed LQR on from the start, noise-free, and a fast
/// random walk on the torque on bit: a loop that is unstable, slowly enough to measure.
fn unstable_loop(rate_hz: f64) -> Scenario {
    let s = Scenario::from_toml(
        &format!(
            r#"
            [drive]
            kind = "lqr"
            switch_on_s = 0.0
            feedback = "observer"
            [initial]
            state = "steady"
            [simulation]
            duration_s = 4.6
            metrics_window_s = 1.0
            [observer]
            enabled = true
            rate_hz = {rate_hz}
            tob_rate_n_m_s = 3e4
            "#
        ),
        "test",
    )
    .unwrap();
    validate(&s).unwrap();
    s
}

#[test]
fn the_sampled_loop_predicts_the_simulated_growth_and_tends_to_the_continuous_one() {
    let s = unstable_loop(1000.0);
    let continuous = stability(&s).unwrap();
    assert_eq!(continuous.observer_states, 25);
    let map = sampled_loop(&s).unwrap().unwrap();
    assert!(!map.stable && map.max_growth_rate > continuous.max_growth_rate);
    // Simulated: the table-speed deviation's peak per period grows like exp(σ t).
    let r = drillsim::sim::run(&Drillstring::new(&s).unwrap(), |_| {}).unwrap();
    let (tc, wc) = (column("time_s"), column("table_speed_rad_s"));
    let period = std::f64::consts::TAU / map.dominant.im;
    let peak = |k: usize| {
        r.rows
            .iter()
            .filter(|x| x[tc] >= k as f64 * period && x[tc] < (k + 1) as f64 * period)
            .map(|x| (x[wc] - 15.0).abs())
            .fold(0.0, f64::max)
    };
    // From the second period (the start's transient past) to the seventh.
    let simulated = (peak(7) / peak(1)).ln() / (6.0 * period);
    assert!(
        (simulated - map.max_growth_rate).abs() < 0.15 * map.max_growth_rate,
        "simulated growth {simulated} 1/s, sampled map {} 1/s",
        map.max_growth_rate
    );
    // The continuous linearisation is the fast-sampling limit.
    let fast = sampled_loop(&unstable_loop(10_000.0)).unwrap().unwrap();
    assert!(
        (fast.max_growth_rate - continuous.max_growth_rate).abs()
            < 0.1 * continuous.max_growth_rate,
        "10 kHz map {} 1/s, continuous {} 1/s",
        fast.max_growth_rate,
        continuous.max_growth_rate
    );
    assert!(
        (fast.dominant.im - continuous.unstable[0].eigenvalue.im).abs() < 0.02 * fast.dominant.im
    );
}

#[test]
fn fig11_observer_is_stable_as_it_runs_and_a_faster_walk_runs_away() {
    let s = file("fig11-observer");
    let r = stability(&s).unwrap();
    assert!(r.stable && r.sampled.as_ref().unwrap().stable, "{r:?}");
    assert_eq!(r.sampled.as_ref().unwrap().delay_periods, vec![2, 2, 2]);
    // A random walk three times faster (1e4 N m/s) is still stable continuous, but not
    // sampled at 100 Hz with 20 ms delays: the run stops with the runaway error, naming the
    // time and the state.
    let mut fast = s.clone();
    fast.observer.tob_rate_n_m_s = 1e4;
    let r = stability(&fast).unwrap();
    assert!(r.stable && !r.sampled.as_ref().unwrap().stable);
    fast.simulation.duration_s = 50.0;
    match drillsim::sim::run(&Drillstring::new(&fast).unwrap(), |_| {}) {
        Err(SimError::Solve(SolveError::Runaway { t, what })) => {
            assert!(t > 40.0 && t < 50.0, "after the switch-on at 40 s: {t}");
            assert!(what.contains("rad/s") && what.contains("state '"), "{what}");
        }
        other => panic!("expected a runaway, got {:?}", other.map(|r| r.metrics)),
    }
}

#[test]
fn the_observer_fed_lqr_ends_stick_slip_in_the_fig11_case() {
    let run = |s: &Scenario| drillsim::sim::run(&Drillstring::new(s).unwrap(), |_| {}).unwrap();
    let fed = run(&file("fig11-observer"));
    let downhole = run(&file("fig11"));
    let m = &fed.metrics;
    assert!(!m.stick_slip && !m.bit_bounce, "{m:?}");
    assert!(
        (m.ssi - downhole.metrics.ssi).abs() <= 0.1,
        "SSI {} fed by the observer, {} downhole",
        m.ssi,
        downhole.metrics.ssi
    );
    // Before the switch-on it watches the stick-slip of the conventional drive.
    let stick = fed.observer.as_ref().unwrap();
    assert_eq!(stick.stick.true_count, 0, "no stick in the window");
}

#[test]
fn the_two_mode_lqr_damps_the_second_mode_and_settles_the_fig11_case() {
    // The one-mode LQR leaves the full string's second torsional mode (≈ 2.7 rad/s) with
    // ζ < 0.01; the two-mode design damps it, and Fig. 11 settles within its window, fed by
    // an along-string channel or by the observer.
    let second_mode_damping = |s: &Scenario| {
        stability(s)
            .unwrap()
            .eigenvalues
            .iter()
            .filter(|e| e.im > 2.0 && e.im < 3.5)
            .map(|e| e.damping_ratio)
            .fold(f64::INFINITY, f64::min)
    };
    let one = file("fig11");
    let mut two = one.clone();
    two.set("drive.model=two-mode").unwrap();
    validate(&two).unwrap();
    assert!(second_mode_damping(&one) < 0.01);
    assert!(
        second_mode_damping(&two) > 0.1,
        "{}",
        second_mode_damping(&two)
    );
    let run = |s: &Scenario| drillsim::sim::run(&Drillstring::new(s).unwrap(), |_| {}).unwrap();
    let (m1, m2) = (run(&one).metrics, run(&two).metrics);
    assert!(
        !m2.stick_slip && !m2.bit_bounce && m2.ssi < 0.1 && m2.ssi < 0.5 * m1.ssi,
        "{m2:?}"
    );
    let mut fed = file("fig11-observer");
    fed.set("drive.model=two-mode").unwrap();
    let r = stability(&fed).unwrap();
    assert!(r.stable && r.sampled.unwrap().stable);
    let m = run(&fed).metrics;
    assert!(!m.stick_slip && !m.bit_bounce && m.ssi < 0.1, "{m:?}");
    // Five gains for the two-mode model is an error that says seven.
    let mut bad = two.clone();
    bad.set("drive.gains=[1,2,3,4,5]").unwrap();
    let e = validate(&bad).unwrap_err().to_string();
    assert!(e.contains("seven gains"), "{e}");
}
