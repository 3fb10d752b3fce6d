//! A user's bit–rock law (bitlaws/user.rs): registered by name, it runs exactly as the same
//! law built in; a failure it reports stops the run with its name; an unregistered name is
//! refused by the scenario's check.

use drillsim::bitlaws::{user, BitLaw, Tob, UserBitLaw, YigitChristoforou};
use drillsim::model::{yigit_christoforou_of, Drillstring};
use drillsim::scenario::Scenario;
use drillsim::sim::{run, SimError};
use drillsim::solver::SolveError;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The paper's law through the user's door: every call delegated to the built-in one.
struct Delegate(YigitChristoforou);

impl UserBitLaw for Delegate {
    fn radius(&self) -> f64 {
        self.0.radius()
    }
    fn sliding(&self, wob: f64, w: f64) -> Tob {
        self.0.sliding(wob, w)
    }
    fn band(&self, wob: f64) -> f64 {
        self.0.band(wob)
    }
    fn capacity(&self, wob: f64, t_str: f64) -> f64 {
        self.0.capacity(wob, t_str)
    }
    fn rop(&self, wob: f64, w: f64) -> f64 {
        self.0.rop(wob, w)
    }
    fn depth_of_cut(&self, wob: f64, w: f64) -> f64 {
        self.0.depth_of_cut(wob, w)
    }
}

fn short() -> Scenario {
    let mut s = Scenario::default();
    s.set_all(&["simulation.duration_s=6", "simulation.metrics_window_s=3"])
        .unwrap();
    s
}

#[test]
fn a_registered_law_runs_as_the_same_law_built_in() {
    let s = short();
    let law = yigit_christoforou_of(&s.rock, &s.bit);
    user::register("delegate-paper", Box::new(Delegate(law))).unwrap();
    let built_in = run(&Drillstring::new(&s).unwrap(), |_| {}).unwrap();
    let mut u = s.clone();
    u.set_all(&["rock.law=\"user\"", "rock.user_law=\"delegate-paper\""])
        .unwrap();
    let by_user = run(&Drillstring::new(&u).unwrap(), |_| {}).unwrap();
    assert_eq!(built_in.rows.len(), by_user.rows.len());
    assert!(
        built_in.rows == by_user.rows,
        "the same arithmetic gives the same run"
    );
    assert_eq!(built_in.solver.steps, by_user.solver.steps);
}

/// A law that reports a failure from its 1000th sliding evaluation on.
struct Failing {
    inner: YigitChristoforou,
    calls: AtomicUsize,
}

impl UserBitLaw for Failing {
    fn radius(&self) -> f64 {
        self.inner.radius()
    }
    fn sliding(&self, wob: f64, w: f64) -> Tob {
        self.calls.fetch_add(1, Ordering::Relaxed);
        self.inner.sliding(wob, w)
    }
    fn band(&self, wob: f64) -> f64 {
        self.inner.band(wob)
    }
    fn capacity(&self, wob: f64, t_str: f64) -> f64 {
        self.inner.capacity(wob, t_str)
    }
    fn rop(&self, wob: f64, w: f64) -> f64 {
        self.inner.rop(wob, w)
    }
    fn failure(&self) -> Option<String> {
        (self.calls.load(Ordering::Relaxed) >= 1000).then(|| "the table ran out".to_string())
    }
}

#[test]
fn a_failure_the_law_reports_stops_the_run_with_its_name() {
    let mut s = short();
    let inner = yigit_christoforou_of(&s.rock, &s.bit);
    let law = Failing {
        inner,
        calls: AtomicUsize::new(0),
    };
    user::register("failing", Box::new(law)).unwrap();
    s.set_all(&["rock.law=\"user\"", "rock.user_law=\"failing\""])
        .unwrap();
    let e = run(&Drillstring::new(&s).unwrap(), |_| {}).unwrap_err();
    match &e {
        SimError::Solve(SolveError::BitLawFailed { law, message, t }) => {
            assert_eq!(law, "failing");
            assert!(message.contains("ran out") && *t > 0.0 && *t < 6.0);
        }
        other => panic!("{other}"),
    }
    let chain = drillsim::error_chain(&e);
    assert!(chain.contains("bit law 'failing'"), "{chain}");
}

#[test]
fn an_unregistered_name_and_a_bad_name_are_refused() {
    let mut s = short();
    s.set_all(&["rock.law=\"user\"", "rock.user_law=\"nobody\""])
        .unwrap();
    let e = Drillstring::new(&s).unwrap_err().to_string();
    assert!(
        e.contains("rock.user_law") && e.contains("no registered bit law"),
        "{e}"
    );
    let law = Delegate(yigit_christoforou_of(&s.rock, &s.bit));
    assert!(user::register("two words", Box::new(law)).is_err());
}

#[test]
fn the_observer_runs_on_a_users_law_without_a_fit_and_refuses_a_fit_list() {
    // A user's law names no parameters: the observer estimates the states on it as given
    // and fits nothing (docs/observer.md); a fit list is refused, naming the field.
    let s = short();
    let law = yigit_christoforou_of(&s.rock, &s.bit);
    user::register("delegate-observed", Box::new(Delegate(law))).unwrap();
    let mut u = s.clone();
    u.set_all(&[
        "rock.law=\"user\"",
        "rock.user_law=\"delegate-observed\"",
        "observer.enabled=true",
    ])
    .unwrap();
    let r = run(&Drillstring::new(&u).unwrap(), |_| {}).unwrap();
    let o = r.observer.unwrap();
    assert!(o.fitted_parameters.is_empty());
    assert!(o.friction_mu0.is_none() && o.friction_alpha.is_none());
    assert!(o.stick.true_count + o.stick.detected_count > 0 || o.rms.bit_speed_rad_s > 0.0);
    u.set("observer.fit_parameters=[\"rock.friction_mu0\"]")
        .unwrap();
    let e = Drillstring::new(&u).unwrap_err().to_string();
    assert!(
        e.contains("observer.fit_parameters") && e.contains("names no fittable parameters"),
        "{e}"
    );
}
