//! Threshold rotary speed (SPEC §8, Figs. 14–16): the search, its agreement with the
//! stability boundary, and the paper's ordering of the drives.

use drillsim::analysis::threshold::{threshold, Criterion, SPEED_FIELD};
use drillsim::scenario::{DriveSpec, Scenario};

fn with_drive(kind: &str, wob: f64) -> Scenario {
    let mut s = Scenario {
        drive: toml::Value::Table(toml::from_str(&format!("kind = \"{kind}\"")).unwrap())
            .try_into::<DriveSpec>()
            .unwrap(),
        ..Default::default()
    };
    s.operation.wob_n = wob;
    s
}

fn linear(kind: &str, wob: f64) -> f64 {
    threshold(
        &with_drive(kind, wob),
        SPEED_FIELD,
        1.0,
        80.0,
        24,
        0.05,
        Criterion::Linear,
    )
    .unwrap()
    .threshold
    .expect("a threshold in range")
}

#[test]
fn the_threshold_is_the_stability_boundary() {
    let s = with_drive("conventional", 175e3);
    let t = threshold(&s, SPEED_FIELD, 1.0, 80.0, 24, 0.05, Criterion::Linear).unwrap();
    let w = t.threshold.unwrap();
    assert!(!t.below_range && w > 44.0 && w < 45.0, "{t:?}");
    let at = |omega: f64| {
        let mut s = s.clone();
        s.operation.rotary_speed_rad_s = omega;
        drillsim::analysis::stability::stability(&s).unwrap().stable
    };
    assert!(at(w) && !at(w - 0.05), "bracket [{}, {w}]", w - 0.05);
}

#[test]
fn drives_order_as_in_the_paper_and_the_lqr_gains_with_wob() {
    // Figs. 15–16: the LQR gives the lowest threshold, and its advantage over the spring–
    // damper grows with WOB.
    let mut gaps = vec![];
    for wob in [100e3, 175e3, 250e3] {
        let (conv, strs, lqr) = (
            linear("conventional", wob),
            linear("strs", wob),
            linear("lqr", wob),
        );
        assert!(
            lqr < strs && strs < conv,
            "{wob} N: lqr {lqr}, strs {strs}, conventional {conv}"
        );
        if wob == 175e3 {
            // README.md: "at 4200 m and 175 kN, 44.4 / 22.6 / 18.2 / 12.3 rad/s", to the
            // search's 0.05 rad/s and half a unit of the printed digit.
            let soft = linear("soft-speed", wob);
            for (name, got, printed) in [
                ("conventional", conv, 44.4),
                ("strs", strs, 22.6),
                ("soft-speed", soft, 18.2),
                ("lqr", lqr, 12.3),
            ] {
                assert!(
                    (got - printed).abs() <= 0.1,
                    "{name}: {got}, README says {printed}"
                );
            }
        }
        gaps.push(strs - lqr);
    }
    assert!(gaps[0] < gaps[1] && gaps[1] < gaps[2], "{gaps:?}");
}

#[test]
fn a_bit_stuck_through_the_window_is_stick_slip() {
    let mut s = Scenario::default();
    s.operation.rotary_speed_rad_s = 1.0;
    // At 1 rad/s the table winds the string for longer than the 80–100 s window before the
    // bit breaks free: no stick entry in the window, stuck all through it.
    let m = drillsim::sim::run(&drillsim::model::Drillstring::new(&s).unwrap(), |_| {})
        .unwrap()
        .metrics;
    assert_eq!(m.stick_entries, 0, "{m:?}");
    assert!(m.stuck_fraction > 0.999, "{m:?}");
    assert!(m.stick_slip, "{m:?}");
}
