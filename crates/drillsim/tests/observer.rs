//! The observer (docs/observer.md): its error dynamics on its own linear model, the
//! friction estimator on a synthetic signal, the detection scores on a hand-made truth,
//! channel delays, surface channels only, and the Fig. 10 run.

use drillsim::bitlaws::{BitLaw, FitSet, Fittable};
use drillsim::linalg::expm::zoh;
use drillsim::model::Drillstring;
use drillsim::observer::chain;
use drillsim::observer::estimator::FrictionEstimator;
use drillsim::observer::LinearObserver;
use drillsim::scenario::{validate, Scenario};
use drillsim::sim::{column, NCOL};

/// The validated parameters of a test scenario.
fn params(s: &drillsim::scenario::Scenario) -> drillsim::model::Params {
    drillsim::model::Params::new(s.clone()).expect("a valid scenario")
}

fn fig10_observer() -> Scenario {
    let path = format!(
        "{}/scenarios/fig10-observer.toml",
        concat!(env!("CARGO_MANIFEST_DIR"), "/../..")
    );
    let s = Scenario::from_file(std::path::Path::new(&path)).unwrap();
    validate(&s).unwrap();
    s
}

#[test]
fn the_torsional_observer_converges_on_its_own_model_from_a_wrong_start() {
    // Plant = the observer's own linear model (exact ZOH), noise-free. From an estimate
    // 30 % off in every state the error decays like the slowest eigenvalue of A − L C.
    let s = fig10_observer();
    let model = chain::torsional(&params(&s), false);
    let h = 0.01;
    let mut obs = LinearObserver::design(&model, &[0.15, 7.75], h).unwrap();
    let slowest = obs
        .error_poles
        .iter()
        .map(|p| p[0])
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(slowest < 0.0, "error dynamics stable: {slowest}");
    let n = model.a.nrows();
    let (phi, gam) = zoh(&model.a, &model.b, h);
    let mut x = model.torsional_steady(15.0, 258.0, 43.2);
    let u = [650.6, 0.0];
    let z0: Vec<f64> = x.iter().map(|v| 1.3 * v + 1.0).collect();
    obs.set(&z0);
    let err = |obs: &LinearObserver, x: &[f64]| {
        (0..n)
            .map(|i| ((obs.get(i) - x[i]) / model.scale[i]).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let e0 = err(&obs, &x);
    let steps = (8.0 / slowest.abs() / h) as usize; // eight time constants
    for _ in 0..steps {
        let y = [x[1], x[0]];
        obs.update(&[u[0], y[0], y[1]]);
        let mut next = vec![0.0; n];
        for i in 0..n {
            next[i] = (0..n).map(|j| phi[(i, j)] * x[j]).sum::<f64>() + gam[(i, 0)] * u[0];
        }
        x = next;
    }
    let e1 = err(&obs, &x);
    // The discrete observer feeds y held over the step; against the continuous design its
    // error decays at least as e^{8 λ_max} (with a margin for the hold).
    assert!(e1 < 1e-2 * e0, "error {e0} → {e1} after {steps} steps");
}

#[test]
fn the_axial_observer_reads_the_static_wob_from_the_hook_load() {
    let s = fig10_observer();
    let model = chain::axial(&params(&s));
    let obs = LinearObserver::design(&model, &[2270.0], 0.01).unwrap();
    assert!(obs.error_poles.iter().all(|p| p[0] < 0.0));
    // The static state at a hook load: the WOB is the model's total force less it.
    let total: f64 = model.force.iter().sum();
    let z = model.axial_static(total - 175e3, s.rig.derrick_stiffness_n_m);
    let wob: f64 = model.load.iter().map(|&(i, k)| k * z[i]).sum();
    assert!((wob - 175e3).abs() < 1e-6, "{wob}");
    // It is a rest state of the model: A z + B [1, 0, 0] = 0.
    let n = model.a.nrows();
    for i in 0..n {
        let r: f64 = (0..n).map(|j| model.a[(i, j)] * z[j]).sum::<f64>() + model.b[(i, 0)];
        assert!(
            r.abs() < 1e-6 * (1.0 + model.b[(i, 0)].abs()),
            "row {i}: {r}"
        );
    }
    // And the model's total force is the simulator's off-bottom hook load within 0.1 %
    // (the drag linearised about rest is exact at rest).
    let m = Drillstring::new(&s).unwrap();
    let zero = m.off_bottom_hook_load().unwrap();
    assert!((total / zero - 1.0).abs() < 1e-3, "{total} vs {zero}");
}

#[test]
fn the_friction_estimator_converges_under_persistent_excitation() {
    // Synthetic: the true law (μ₀ = 0.06, α = 2) at a WOB of 175 kN and a bit speed
    // sweeping 3…45 rad/s; the estimator starts 50 % off.
    let mut s = Scenario::default();
    s.observer.memory_s = 20.0;
    let law = *Drillstring::new(&s)
        .unwrap()
        .bit_rock()
        .yigit_christoforou()
        .unwrap();
    let start = |mu0: f64, alpha: f64| {
        let mut l = drillsim::model::bit_rock_of(&s.rock, &s.bit);
        l.set_fit_parameter(0, mu0);
        l.set_fit_parameter(1, alpha);
        l
    };
    let fit = FitSet::resolve(&law, &law.default_fit()).unwrap();
    let mut est = FrictionEstimator::new(&params(&s), start(0.09, 3.0), fit, 0.01);
    for k in 0..3000 {
        let t = k as f64 * 0.01;
        let w = 24.0 + 21.0 * (0.7 * t).sin();
        let wob = 175e3 + 20e3 * (1.3 * t).sin();
        est.update(w, law.sliding(wob, w).total, wob);
    }
    assert!((est.mu0() / 0.06 - 1.0).abs() < 1e-3, "μ0 {}", est.mu0());
    assert!((est.alpha() / 2.0 - 1.0).abs() < 1e-3, "α {}", est.alpha());
    // At one speed only (no excitation) the estimate stays where it was.
    let mut still = FrictionEstimator::new(&params(&s), start(0.09, 3.0), fit, 0.01);
    for _ in 0..3000 {
        still.update(15.0, law.sliding(175e3, 15.0).total, 175e3);
    }
    let (m, a) = (still.mu0(), still.alpha());
    // It moves along the one excited direction (the torque at 15 rad/s is matched)…
    let fit = still.sliding_torque(175e3, 15.0);
    let _ = fit;
    let phi = still.regressors(175e3, 15.0);
    let want = law.sliding(175e3, 15.0).friction;
    assert!((phi[0] * m + phi[1] * m * a - want).abs() < 0.01 * want);
    // …and not beyond the projection's bounds. One speed does not show the friction's
    // weakening with speed: α keeps its start, μ₀ takes the level.
    assert!(m > 0.005 && m < 0.5 && (0.0..=20.0).contains(&a), "{m} {a}");
    assert!((a - 3.0).abs() < 1e-9, "α moved to {a} at one speed");
    // A speed with noise of 1 rad/s about 15 is one speed too.
    let fit = FitSet::resolve(&law, &law.default_fit()).unwrap();
    let mut noisy = FrictionEstimator::new(&params(&s), start(0.09, 3.0), fit, 0.01);
    for k in 0..3000 {
        let w = 15.0 + (k as f64 * 2.399).sin();
        noisy.update(w, law.sliding(175e3, w).total, 175e3);
    }
    assert!((noisy.alpha() - 3.0).abs() < 1e-9, "α {}", noisy.alpha());
}

#[test]
fn detection_scores_on_a_hand_made_truth() {
    // 10 s at 0.1 s: truly stuck over [2, 4) and [6, 8); detected over [2.3, 4) and
    // [6, 9). One slip phase [4, 6) with a lift-off at 5 s, detected as bouncing at 5.2 s;
    // the slip phases [0, 2) and [8, 10] without, one of them falsely detected.
    let s = fig10_observer();
    let m = Drillstring::new(&s).unwrap();
    let c = |name| column(name);
    let mut rows = vec![];
    for k in 0..=100 {
        let t = k as f64 * 0.1 + 1e-9;
        let mut r = [0.0; NCOL];
        r[0] = t;
        let stuck = (2.0..4.0).contains(&t) || (6.0..8.0).contains(&t);
        let said = (2.3..4.0).contains(&t) || (6.0..9.0).contains(&t);
        r[c("stuck")] = stuck as u8 as f64;
        r[c("stuck_est")] = said as u8 as f64;
        r[c("wob_n")] = if (5.0..5.1).contains(&t) { 0.0 } else { 1e5 };
        r[c("bouncing_est")] = ((5.2..5.3).contains(&t) || (9.0..9.1).contains(&t)) as u8 as f64;
        r[c("rotary_speed_set_rad_s")] = 15.0;
        r[c("friction_mu0_est")] = 0.06;
        r[c("friction_alpha_est")] = 2.0;
        rows.push(r);
    }
    let sc = drillsim::sim::observer_score::score(&m, &rows, &[], 0.0);
    // Stuck samples: truth 40, detected 17 + 30 = 47, both 17 + 20 = 37.
    assert_eq!(sc.stick.true_count, 40);
    assert_eq!(sc.stick.detected_count, 47);
    let (p, r) = (37.0 / 47.0, 37.0 / 40.0);
    assert!((sc.stick.precision.unwrap() - p).abs() < 1e-12);
    assert!((sc.stick.recall.unwrap() - r).abs() < 1e-12);
    assert!((sc.stick.f1.unwrap() - 2.0 * p * r / (p + r)).abs() < 1e-12);
    // Delays: 0.3 s and 0 s.
    assert!(
        (sc.stick.mean_delay_s.unwrap() - 0.15).abs() < 1e-9,
        "{:?}",
        sc.stick
    );
    // Bounce: three slip phases, one true, two detected, one hit.
    assert_eq!((sc.bounce.true_count, sc.bounce.detected_count), (1, 2));
    assert_eq!(sc.bounce.recall, Some(1.0));
    assert_eq!(sc.bounce.precision, Some(0.5));
    assert_eq!(sc.friction_mu0.as_ref().unwrap().error, 0.0);
    assert_eq!(sc.parameters_within_10_percent_from_s, Some(rows[0][0]));
}

#[test]
fn a_delayed_channel_shows_the_sample_of_its_delay_ago() {
    use drillsim::controllers::channels::Channels;
    use drillsim::controllers::Measurements;
    let mut spec = drillsim::scenario::Measurement::default();
    spec.table_speed.sample_rate_hz = 100.0;
    spec.table_speed.delay_s = 0.03;
    let mut ch = Channels::new(&spec);
    let at = |t: f64| Measurements {
        t,
        table_speed: 100.0 * t,
        ..Default::default()
    };
    let first = ch.view(at(0.0));
    assert_eq!(first.table_speed, 0.0);
    let mut seen = vec![];
    let mut t = 0.0;
    while t < 0.1 {
        let dt = ch.time_to_next(t);
        t += dt;
        ch.sample(&at(t), false);
        seen.push((t, ch.view(at(t)).table_speed));
    }
    // From 0.03 s on, the view shows the sample taken 0.03 s before.
    for (t, v) in seen.iter().filter(|(t, _)| *t > 0.0299) {
        assert!((v - 100.0 * (t - 0.03)).abs() < 1e-9, "at {t}: {v}");
    }
}

#[test]
fn the_observer_reads_surface_channels_only() {
    let mut s = fig10_observer();
    s.observer.inputs.push("bit_speed".into());
    let e = validate(&s).unwrap_err().to_string();
    assert!(
        e.contains("observer.inputs[3]") && e.contains("downhole channel"),
        "{e}"
    );
    let mut s = Scenario::default();
    s.set("drive.kind=lqr").unwrap();
    s.set("drive.feedback=observer").unwrap();
    let e = validate(&s).unwrap_err().to_string();
    assert!(e.contains("observer.enabled"), "{e}");
}

#[test]
fn the_fig10_observer_run_detects_stick_slip_from_the_surface() {
    let s = fig10_observer();
    let r = drillsim::sim::run(&Drillstring::new(&s).unwrap(), |_| {}).unwrap();
    // The observer does not touch the plant: the metrics are those of the run without it
    // (to the step sequence its sample times change in this chaotic run).
    let mut off = s.clone();
    off.observer.enabled = false;
    let plain = drillsim::sim::run(&Drillstring::new(&off).unwrap(), |_| {})
        .unwrap()
        .metrics;
    assert_eq!(r.metrics.stick_slip, plain.stick_slip);
    assert!(
        (r.metrics.ssi / plain.ssi - 1.0).abs() < 0.01,
        "{} vs {}",
        r.metrics.ssi,
        plain.ssi
    );
    let o = r.observer.unwrap();
    // Measured (docs/observer.md): stick F1 0.89 with a mean delay near 0; the target
    // is 0.9. Held with a margin here.
    assert!(o.stick.f1.unwrap() > 0.85, "{:?}", o.stick);
    assert!(o.stick.mean_delay_s.unwrap() <= 0.5, "{:?}", o.stick);
    // The bit-speed estimate tracks the cycle but not to the target (10 % of ω_d): measured
    // 0.89 ω_d RMS; it must at least stay below ω_d.
    assert!(o.rms.bit_speed_over_omega_d < 1.0, "{:?}", o.rms);
    assert!(r.events.iter().any(|e| e.kind == "stick-detected"));
}

#[test]
fn the_suite_covers_the_grid_and_every_case_is_valid() {
    use drillsim::analysis::observer_suite as suite;
    let all = suite::cases(false, &[drillsim::scenario::ObserverDesign::Adaptive]);
    assert_eq!(all.len(), 3 * 3 * 4 * 3 * 2);
    assert_eq!(
        suite::cases(
            true,
            &[
                drillsim::scenario::ObserverDesign::Adaptive,
                drillsim::scenario::ObserverDesign::Kalman
            ]
        )
        .len(),
        2 * 2 * 2 * 3 * 2 * 2
    );
    for c in &all {
        let s = suite::scenario(c);
        validate(&s).unwrap_or_else(|e| panic!("{c:?}: {e}"));
        assert!(s.observer.enabled);
        assert_eq!(s.observer.measurement.table_speed.noise > 0.0, c.noise);
    }
}

#[test]
fn the_kalman_baseline_tracks_its_own_model_under_excitation() {
    // Plant = the filter's own model (the chain, the law at the true parameters), driven by a
    // voltage that sweeps the bit speed through stick-slip, noise-free. With the true
    // parameters and the chain states 30 % off, the filter tracks the bit.
    let s = fig10_observer();
    let tm = chain::torsional(&params(&s), false);
    let law = drillsim::model::yigit_christoforou_of(&s.rock, &s.bit);
    let known = kalman_on_own_model(&tm, law, law);
    assert!(known.stuck > 0, "the excitation makes the plant stick");
    assert!(
        known.rms_error < 0.05 * known.rms_speed,
        "bit speed error {} rad/s of {}",
        known.rms_error,
        known.rms_speed
    );
    let mut start_law = law;
    start_law.mu0 *= 1.5;
    start_law.alpha *= 1.5;
    // From 50 % off, μ₀ ends within 25 % (measured +17 %): its error at least halves; the
    // ±10 % target is not met (docs/observer.md).
    let off = kalman_on_own_model(&tm, law, start_law);
    assert!(
        (off.mu0 / law.mu0 - 1.0).abs() < 0.25,
        "μ₀ {} vs {}",
        off.mu0,
        law.mu0
    );
}

struct OwnModelRun {
    rms_error: f64,
    rms_speed: f64,
    stuck: usize,
    mu0: f64,
}

fn kalman_on_own_model(
    tm: &chain::LinearModel,
    law: drillsim::bitlaws::YigitChristoforou,
    start_law: drillsim::bitlaws::YigitChristoforou,
) -> OwnModelRun {
    use drillsim::observer::kalman::KalmanFilter;
    let h = 0.01;
    let (w0, wob) = (30.0, 175e3);
    let z = tm.torsional_steady(w0, 160.0, 43.2);
    let fit = FitSet::resolve(&law, &law.default_fit()).unwrap();
    let (law, start_law) = (
        drillsim::bitlaws::BitRock::YigitChristoforou(law),
        drillsim::bitlaws::BitRock::YigitChristoforou(start_law),
    );
    let mut truth = KalmanFilter::new(tm, &[0.15, 7.75], law, fit, 1.0, h);
    truth.start(&z);
    let mut filter = KalmanFilter::new(tm, &[0.15, 7.75], start_law, fit, 1.0, h);
    filter.start(&z.iter().map(|v| 1.3 * v).collect::<Vec<_>>());
    let mut y = [0.0; 2];
    let (mut err2, mut speed2, mut stuck, mut samples) = (0.0, 0.0, 0, 0);
    for k in 0..20_000 {
        let t = k as f64 * h;
        let u = 1300.0 * (1.0 + 0.3 * (0.4 * t).sin());
        truth.outputs(&mut y);
        filter.update(u, &y, wob);
        truth.model_step(u, wob);
        if t > 150.0 {
            err2 += (filter.bit_speed() - truth.bit_speed()).powi(2);
            speed2 += truth.bit_speed().powi(2);
            stuck += truth.stuck as usize;
            samples += 1;
        }
    }
    OwnModelRun {
        rms_error: (err2 / samples as f64).sqrt(),
        rms_speed: (speed2 / samples as f64).sqrt(),
        stuck,
        mu0: filter.mu0(),
    }
}
