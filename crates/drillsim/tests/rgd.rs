//! The regenerative bit–rock law (bitlaws/rgd.rs, `rock.law = "rgd"`) on the string: its
//! steady drilling against the closed form (the depth of cut from the WOB, Detournay's
//! friction line E = (1 − μγζ) ε + μγ S), and the stability of steady drilling against
//! rotary speed (the delay's axial–torsional coupling). The delay itself is checked against
//! hand-computed cases and RGD's rigid-assembly boundary in sim/cut_history.rs.

use drillsim::model::Drillstring;
use drillsim::scenario::Scenario;
use drillsim::sim::{column, run};
use std::f64::consts::PI;

fn rgd(extra: &[&str]) -> Scenario {
    let mut s = Scenario::default();
    s.set("rock.law=\"rgd\"").unwrap();
    s.set_all(extra).unwrap();
    s
}

#[test]
fn steady_drilling_lies_on_the_friction_line_with_the_cut_the_wob_sets() {
    for (omega, wob) in [(15.0, 175e3), (8.0, 100e3), (30.0, 250e3)] {
        let s = rgd(&[
            &format!("operation.rotary_speed_rad_s={omega}"),
            &format!("operation.wob_n={wob}"),
        ]);
        let steady = Drillstring::new(&s)
            .unwrap()
            .initial_state()
            .unwrap()
            .steady;
        let r = &s.rock;
        let a = 0.5 * s.bit.diameter_m;
        let (eps, zeta, mg) = (
            r.rgd_intrinsic_energy_pa,
            r.rgd_cutting_ratio,
            r.rgd_friction_mu_gamma,
        );
        let flats = a * r.rgd_wear_flat_length_m * r.rgd_contact_strength_pa;
        // W = a ζ ε d + a ℓ σ + c_p ROP with ROP = ω d / 2π.
        let d = (wob - flats) / (a * zeta * eps + r.rgd_yield_damping_n_s_m * omega / (2.0 * PI));
        let rop = omega * d / (2.0 * PI);
        assert!(
            (steady.rop_m_s / rop - 1.0).abs() < 1e-9,
            "{} vs {rop}",
            steady.rop_m_s
        );
        // E = 2 T / (a² d), S = W / (a d): on the friction line.
        let e = 2.0 * steady.tob_n_m / (a * a * d);
        let strength = wob / (a * d);
        let line = (1.0 - mg * zeta) * eps + mg * strength;
        assert!((e / line - 1.0).abs() < 1e-9, "E {e} vs the line's {line}");
    }
}

/// Half-range of the WOB (N) over the last 10 s of 30 s at rotary speed `omega`.
fn wob_swing(omega: f64) -> f64 {
    let s = rgd(&[
        &format!("operation.rotary_speed_rad_s={omega}"),
        "simulation.duration_s=30",
        "simulation.metrics_window_s=10",
    ]);
    let r = run(&Drillstring::new(&s).unwrap(), |_| {}).unwrap();
    let (t, w) = (column("time_s"), column("wob_n"));
    let last: Vec<f64> = r
        .rows
        .iter()
        .filter(|x| x[t] >= 20.0)
        .map(|x| x[w])
        .collect();
    let (lo, hi) = last
        .iter()
        .fold((f64::MAX, f64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
    0.5 * (hi - lo)
}

#[test]
fn the_delay_destabilises_slow_drilling_and_fast_drilling_is_steady() {
    // Measured (docs/model.md, the RGD map): at 175 kN the boundary lies between 38 and
    // 39 rad/s; at 30 rad/s the WOB swings ±45 kN, above 39 only the pump's ±0.7 kN is left.
    let slow = wob_swing(30.0);
    let fast = wob_swing(50.0);
    assert!(slow > 20e3, "30 rad/s: ±{slow} N");
    assert!(fast < 2e3, "50 rad/s: ±{fast} N");
}

#[test]
fn the_regenerative_laws_fields_are_checked() {
    let bad = |set: &str, field: &str| {
        let mut s = rgd(&[]);
        s.set(set).unwrap();
        let e = Drillstring::new(&s).unwrap_err().to_string();
        assert!(e.contains(field), "{set}: {e}");
    };
    bad("rock.rgd_blades=2.5", "rock.rgd_blades");
    bad(
        "rock.rgd_intrinsic_energy_pa=0",
        "rock.rgd_intrinsic_energy_pa",
    );
    bad(
        "rock.rgd_yield_damping_n_s_m=1",
        "rock.rgd_yield_damping_n_s_m",
    );
    // The observer fits the law's parameters by name: one that is not RGD's is refused,
    // naming the field, the bad name and the allowed ones.
    let mut s = rgd(&["observer.enabled=true"]);
    s.set("observer.fit_parameters=[\"rock.rgd_cutting_ratio\", \"rock.friction_mu0\"]")
        .unwrap();
    let e = Drillstring::new(&s).unwrap_err().to_string();
    for want in [
        "observer.fit_parameters",
        "\"rock.friction_mu0\" is not fittable",
        "rock.rgd_cutting_ratio, rock.rgd_friction_mu_gamma, rock.rgd_intrinsic_energy_pa",
    ] {
        assert!(e.contains(want), "{want}: {e}");
    }
    let mut s = rgd(&[]);
    s.set_all(&[
        "observer.fit_parameters=[\"rock.rgd_cutting_ratio\"]",
        "observer.initial_values=[0.9, 0.9]",
    ])
    .unwrap();
    let e = Drillstring::new(&s).unwrap_err().to_string();
    assert!(e.contains("observer.initial_values"), "{e}");
    // A start value outside the fit's range is refused by its field: the start law runs
    // the observer before the first fit projects it.
    let mut s = rgd(&[]);
    s.set("observer.initial_values=[1e6]").unwrap();
    let e = Drillstring::new(&s).unwrap_err().to_string();
    assert!(
        e.contains("observer.initial_values[0]") && e.contains("rock.rgd_cutting_ratio"),
        "{e}"
    );
    let mut s = Scenario::default();
    s.set_all(&["observer.enabled=true", "observer.initial_scale=100"])
        .unwrap();
    let e = Drillstring::new(&s).unwrap_err().to_string();
    assert!(
        e.contains("observer.initial_scale") && e.contains("rock.friction_mu0 = 6"),
        "{e}"
    );
    let mut s = rgd(&[]);
    assert!(s
        .set("rock.law=\"rgb\"")
        .unwrap_err()
        .to_string()
        .contains("rgd"));
}

#[test]
fn hostile_values_of_the_law_fields_are_errors_naming_them() {
    // Huge, not-a-number, the wrong type, a name that is no law, and a blade count that
    // would make every step microseconds: each refused, naming the field.
    for (set, field) in [
        ("rock.rgd_blades=1e300", "rock.rgd_blades"),
        ("rock.rgd_blades=0", "rock.rgd_blades"),
        (
            "rock.rgd_intrinsic_energy_pa=1e300",
            "rock.rgd_intrinsic_energy_pa",
        ),
        ("rock.rgd_cutting_ratio=nan", "rock.rgd_cutting_ratio"),
        (
            "rock.rgd_friction_mu_gamma=-1",
            "rock.rgd_friction_mu_gamma",
        ),
        (
            "rock.rgd_wear_flat_length_m=inf",
            "rock.rgd_wear_flat_length_m",
        ),
        (
            "rock.rgd_yield_damping_n_s_m=1e-300",
            "rock.rgd_yield_damping_n_s_m",
        ),
    ] {
        let mut s = rgd(&[]);
        s.set(set).unwrap();
        let e = Drillstring::new(&s).unwrap_err().to_string();
        assert!(e.contains(field), "{set}: {e}");
    }
    let mut s = rgd(&[]);
    for set in ["rock.law=3", "rock.rgd_blades=\"four\"", "rock.user_law=7"] {
        let e = s.set(set).unwrap_err().to_string();
        assert!(e.contains("rock."), "{set}: {e}");
    }
    // In a layer: the wrong type, and the bit's own blade count.
    let layer = |body: &str| {
        let text = format!("[[rock.layer]]\nat_s = 1\n{body}\n");
        Scenario::from_toml(&text, "layer.toml")
            .and_then(|s| {
                Drillstring::new(&s).map(|_| ()).map_err(|e| match e {
                    drillsim::model::ModelError::Scenario(e) => e,
                    other => panic!("{other}"),
                })
            })
            .unwrap_err()
            .to_string()
    };
    assert!(layer("law = 3").contains("must be a name"));
    assert!(layer("rgd_blades = 6").contains("the bit's"));
    assert!(layer("law = \"rgb\"").contains("rock.layer[0]"));
}

/// scenarios/rgd-observer.toml: scenarios/rgd.toml with the observer of
/// scenarios/fig10-observer.toml, every fitted parameter starting 50 % above the truth.
fn rgd_observed() -> Scenario {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/rgd-observer.toml"
    );
    Scenario::from_file(std::path::Path::new(path)).unwrap()
}

#[test]
fn the_observer_fits_the_regenerative_laws_named_parameters_from_50_percent_off() {
    // Both designs fit RGD's default set, the cutting ratio ζ, from 0.9 (truth 0.6).
    // Measured (docs/observer.md, `drillsim run scenarios/rgd-observer.toml`): 0.592 with
    // either design, −1.3 %; held here at 5 %, which a fit left at its start (+50 %) fails.
    for design in ["adaptive", "kalman"] {
        let mut s = rgd_observed();
        s.set(&format!("observer.design=\"{design}\"")).unwrap();
        let r = run(&Drillstring::new(&s).unwrap(), |_| {}).unwrap();
        let o = r.observer.unwrap();
        let [p] = &o.fitted_parameters[..] else {
            panic!("{design}: {:?}", o.fitted_parameters)
        };
        assert_eq!(p.name, "rock.rgd_cutting_ratio");
        assert_eq!(p.truth, 0.6);
        assert!(p.error.abs() < 0.05, "{design}: {p:?}");
        // The paper's μ₀ and α are not this law's: absent from the score.
        assert!(o.friction_mu0.is_none() && o.friction_alpha.is_none());
    }
}
