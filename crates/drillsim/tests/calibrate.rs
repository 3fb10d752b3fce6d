//! Calibration (calibrate/): fields recovered from a synthetic record made by the model
//! itself, a field without effect reported as undetermined, a stopped search resumed to
//! the same answer, and bad setups refused naming the argument.

use drillsim::calibrate::{self, FitField, Match, Options, Problem, Setup};
use drillsim::drives::recorded::Imposes;
use drillsim::model::Drillstring;
use drillsim::scenario::Scenario;
use drillsim::sim::column;
use std::path::{Path, PathBuf};

fn fig10() -> Scenario {
    Scenario::from_file(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/fig10.toml"))
        .unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("drillsim-calibrate-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A rig-like record of the Fig. 10 run: table speed and surface torque at 100 Hz with
/// seeded noise (1 % of ω_d, 144 N·m), the true bit speed beside them.
fn record(dir: &Path, duration: f64) -> PathBuf {
    let mut s = fig10();
    s.simulation.duration_s = duration;
    s.simulation.metrics_window_s = duration;
    let r = drillsim::sim::run(&Drillstring::new(&s).unwrap(), |_| {}).unwrap();
    let (t, w, q, b) = (
        column("time_s"),
        column("table_speed_rad_s"),
        column("surface_torque_n_m"),
        column("bit_speed_rad_s"),
    );
    let mut state = 7u64;
    let mut noise = || {
        // Sum of four uniforms: near-normal, unit variance.
        let mut sum = 0.0;
        for _ in 0..4 {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            sum += (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        }
        sum * 3f64.sqrt()
    };
    let mut text = String::from("time_s,table_speed_rad_s,surface_torque_n_m,bit_speed_rad_s\n");
    for row in &r.rows {
        text.push_str(&format!(
            "{},{},{},{}\n",
            row[t],
            row[w] + 0.15 * noise(),
            row[q] + 144.0 * noise(),
            row[b]
        ));
    }
    let path = dir.join("record.csv");
    std::fs::write(&path, text).unwrap();
    path
}

fn setup(record: PathBuf, fit: &[&str], window: (f64, f64)) -> Setup {
    Setup {
        scenario: fig10(),
        record,
        map: vec![],
        fit: fit.iter().map(|f| FitField::parse(f).unwrap()).collect(),
        matches: vec![Match::parse("surface_torque").unwrap()],
        window,
        drive_from: Imposes::TableSpeed,
        wob_from: None,
        smoothing_s: calibrate::DEFAULT_SMOOTHING_S,
        features: false,
    }
}

/// μ₀ and the shear modulus from starts 50 % off, over the first 30 s (steady drilling
/// and the oscillation's growth), within 5 %.
#[test]
fn friction_and_stiffness_are_recovered_from_starts_half_off() {
    let dir = scratch("recover");
    let rec = record(&dir, 30.0);
    let mut s = setup(
        rec,
        &[
            "rock.friction_mu0:0.02:0.2",
            "material.shear_modulus_pa:3e10:2e11",
        ],
        (0.0, 29.9),
    );
    s.scenario.rock.friction_mu0 = 0.09;
    s.scenario.material.shear_modulus_pa = 1.2e11;
    let p = Problem::new(&s).unwrap();
    let options = Options {
        global_evaluations: 16,
        stages: 2,
        ..Options::default()
    };
    let c = calibrate::calibrate(&p, &options, &mut |_| true).unwrap();
    let truth = [0.06, 8e10];
    for (f, want) in c.fields.iter().zip(truth) {
        let got = f
            .value
            .unwrap_or_else(|| panic!("{} undetermined: {}", f.field, f.note));
        assert!(
            (got - want).abs() <= 0.05 * want,
            "{}: {got} vs {want} ({c:?})",
            f.field
        );
        assert!(f.std.is_some());
    }
    assert!(c.misfit_final < c.misfit_start);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The well's friction factor has no effect in a vertical well: it is reported as such,
/// with no value, and μ₀ beside it still gets its own.
#[test]
fn a_field_without_effect_is_not_given_a_value() {
    let dir = scratch("unidentified");
    let rec = record(&dir, 6.0);
    let s = setup(
        rec,
        &["rock.friction_mu0:0.02:0.2", "well.friction_factor:0.1:0.5"],
        (0.0, 5.9),
    );
    let p = Problem::new(&s).unwrap();
    let options = Options {
        global_evaluations: 0,
        stages: 1,
        max_iterations: 2,
        ..Options::default()
    };
    let c = calibrate::calibrate(&p, &options, &mut |_| true).unwrap();
    assert!(c.fields[0].value.is_some(), "{c:?}");
    assert!(c.fields[1].value.is_none(), "{c:?}");
    assert!(
        c.fields[1].note.contains("no measurable effect"),
        "{}",
        c.fields[1].note
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A search stopped after a few steps and run again from its checkpoint ends where one
/// never stopped ends, to the bit.
#[test]
fn a_stopped_search_resumes_to_the_same_answer() {
    let dir = scratch("resume");
    let rec = record(&dir, 6.0);
    let mut s = setup(rec, &["rock.friction_mu0:0.02:0.2"], (0.0, 5.9));
    s.scenario.rock.friction_mu0 = 0.08;
    let p = Problem::new(&s).unwrap();
    let options = |checkpoint: Option<PathBuf>| Options {
        global_evaluations: 8,
        stages: 2,
        max_iterations: 3,
        checkpoint,
        ..Options::default()
    };
    let whole = calibrate::calibrate(&p, &options(None), &mut |_| true).unwrap();
    let cp = dir.join("checkpoint.json");
    let mut calls = 0;
    let stopped = calibrate::calibrate(&p, &options(Some(cp.clone())), &mut |_| {
        calls += 1;
        calls < 3
    });
    assert!(stopped.is_err() && cp.exists());
    let resumed = calibrate::calibrate(&p, &options(Some(cp.clone())), &mut |_| true).unwrap();
    assert_eq!(resumed.values, whole.values);
    // Another problem refuses the checkpoint.
    let mut other = s.clone();
    other.window = (0.0, 5.0);
    let q = Problem::new(&other).unwrap();
    let e = calibrate::calibrate(&q, &options(Some(cp)), &mut |_| true).unwrap_err();
    assert!(e.to_string().contains("another calibration"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_setups_are_refused_naming_the_argument() {
    let dir = scratch("bad");
    let rec = record(&dir, 2.0);
    let base = setup(rec.clone(), &["rock.friction_mu0:0.02:0.2"], (0.0, 1.9));
    let refuse = |s: &Setup, want: &str| {
        let e = Problem::new(s).unwrap_err().to_string();
        assert!(e.contains(want), "{e}\nwanted: {want}");
    };
    let mut s = base.clone();
    s.matches = vec![Match::parse("table_speed").unwrap()];
    refuse(&s, "--match table_speed: drives the model");
    s.matches = vec![Match::parse("current").unwrap()];
    refuse(&s, "no motor");
    s.matches = vec![Match::parse("hook_load").unwrap()];
    refuse(&s, "the record has no hook_load column");
    let mut s = base.clone();
    s.fit = vec![FitField::parse("rock.friction_mu0:-1:0.2").unwrap()];
    refuse(&s, "at -1 the scenario is refused");
    let mut s = base.clone();
    s.fit = vec![FitField::parse("rock.friction_mu0:0.07:0.2").unwrap()];
    refuse(&s, "outside the bounds");
    let mut s = base.clone();
    s.fit = vec![FitField::parse("rock.no_such_field:0:1").unwrap()];
    refuse(&s, "rock.no_such_field");
    let mut s = base.clone();
    s.window = (0.0, 50.0);
    refuse(&s, "before the window's end");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A run's budget: `RUN_BUDGET` times the start values' model evaluations per second, over the
/// run's window; within it a run is the unbudgeted one.
#[test]
fn runs_are_budgeted_by_the_start_values_evaluations() {
    let dir = scratch("budget");
    let rec = record(&dir, 10.0);
    let p = Problem::new(&setup(rec, &["rock.friction_mu0:0.02:0.2"], (0.0, 9.9))).unwrap();
    let start = p.run(&p.start, p.duration()).unwrap();
    let per_s = start.solver.rhs_evals as f64 / p.duration();
    let half = p.duration() / 2.0;
    let want = (calibrate::RUN_BUDGET * per_s * half).max(50_000.0) as u64;
    assert_eq!(p.budget(half), want);
    let x = [0.05];
    assert_eq!(
        p.run(&x, p.duration()).unwrap().rows,
        p.run_unbounded(&x, p.duration()).unwrap().rows
    );
    let _ = std::fs::remove_dir_all(&dir);
}
