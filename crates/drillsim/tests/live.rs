//! A live run (`Stepper::watch`): entries added while it runs are applied as the same
//! entries in the scenario's `[[schedule]]` would be, so a run of the scenario with them
//! repeats the live run bit for bit; a watcher can stop a run.

use drillsim::model::Drillstring;
use drillsim::scenario::{Scenario, ScheduleEntry};
use drillsim::sim::{self, Steer, Stepper};

fn short() -> Scenario {
    let mut s = Scenario::default();
    s.set("simulation.duration_s=12").unwrap();
    s.set("simulation.metrics_window_s=4").unwrap();
    s
}

fn speed_at(at_s: f64, w: f64) -> ScheduleEntry {
    let mut e: ScheduleEntry = toml::from_str(&format!("at_s = {at_s}")).unwrap();
    e.rotary_speed_rad_s = Some(w);
    e.note = "live".into();
    e
}

#[test]
fn a_steered_run_is_repeated_by_its_scenario_as_run() {
    let s = short();
    let model = Drillstring::new(&s).unwrap();
    let mut live = Stepper::new(&model).unwrap();
    let mut sent = false;
    live.watch(Box::new(move |row, _events| {
        let mut steer = Steer::default();
        // Steered when the run passes 5 s: the entry a few rows ahead.
        if !sent && row[0] >= 5.0 {
            sent = true;
            steer.entries.push(speed_at(5.03, 30.0));
        }
        steer
    }));
    live.advance_to(12.0, |_| {}).unwrap();
    let entries = live.live_entries().to_vec();
    let live = live.finish();
    assert_eq!(entries.len(), 1);
    assert!(live
        .events
        .iter()
        .any(|e| e.detail.contains("rotary speed → 30 rad/s") && (e.time_s - 5.03).abs() < 1e-9));
    let mut as_run = s.clone();
    as_run.schedule.extend(entries);
    // Through the TOML text, as a downloaded scenario file is run.
    let text = toml::to_string(&as_run).unwrap();
    let as_run = Scenario::from_toml(&text, "as run").unwrap();
    let again = sim::run(&Drillstring::new(&as_run).unwrap(), |_| {}).unwrap();
    assert_eq!(live.rows.len(), again.rows.len());
    assert!(live.rows == again.rows, "the rows differ");
    assert!(live.rows.last().unwrap()[drillsim::sim::column("table_speed_rad_s")] > 25.0);
}

#[test]
fn a_watcher_stops_a_run_and_a_late_entry_is_refused() {
    let model = Drillstring::new(&short()).unwrap();
    let mut run = Stepper::new(&model).unwrap();
    run.watch(Box::new(|row, _| Steer {
        entries: vec![],
        stop: row[0] >= 2.0,
    }));
    let e = run.advance_to(12.0, |_| {}).unwrap_err();
    assert!(
        drillsim::error_chain(&e).contains("stopped at t = 2.0"),
        "{e}"
    );
    let mut run = Stepper::new(&model).unwrap();
    run.watch(Box::new(|row, _| Steer {
        entries: if (row[0] - 1.0).abs() < 1e-9 {
            vec![speed_at(0.5, 20.0)]
        } else {
            vec![]
        },
        stop: false,
    }));
    let e = run.advance_to(12.0, |_| {}).unwrap_err();
    let text = drillsim::error_chain(&e);
    assert!(text.contains("not after the run's time"), "{text}");
}

#[test]
fn a_drive_switched_live_is_designed_as_the_schedule_s_and_repeated() {
    let mut s = short();
    s.set("simulation.duration_s=8").unwrap();
    let model = Drillstring::new(&s).unwrap();
    let mut live = Stepper::new(&model).unwrap();
    let mut sent = false;
    live.watch(Box::new(move |row, _| {
        let mut steer = Steer::default();
        if !sent && row[0] >= 3.0 {
            sent = true;
            let mut e = speed_at(3.02, 15.0);
            e.rotary_speed_rad_s = None;
            e.drive = Some(toml::from_str("kind = \"lqr\"").unwrap());
            steer.entries.push(e);
        }
        steer
    }));
    live.advance_to(8.0, |_| {}).unwrap();
    let entries = live.live_entries().to_vec();
    let live = live.finish();
    assert!(
        live.events.iter().any(|e| e.detail == "lqr on"),
        "{:?}",
        live.events
    );
    let mut as_run = s.clone();
    as_run.schedule.extend(entries);
    let text = toml::to_string(&as_run).unwrap();
    let as_run = Scenario::from_toml(&text, "as run").unwrap();
    let again = sim::run(&Drillstring::new(&as_run).unwrap(), |_| {}).unwrap();
    assert!(live.rows == again.rows, "the rows differ");
}
