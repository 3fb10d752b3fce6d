//! Hostile scenarios: the shipped scenario files mutated field by field — values replaced
//! by NaN, ±inf, 0, −1, ±1e308, empty strings, booleans, empty and huge lists; keys dropped
//! or renamed; texts truncated — and every result checked: an error that names a field, or
//! a model whose short run holds only finite numbers; never a panic.
//!
//! `cargo test --release --test hostile` runs 400 cases drawn with a fixed seed;
//! `scripts/hostile-campaign.sh --cases N` (`DRILLSIM_HOSTILE_CASES=N`, and
//! `DRILLSIM_HOSTILE_SEED`) is the campaign of docs/hostile-input.md (it prints the counts
//! per outcome).

use drillsim::model::{Drillstring, Params};
use drillsim::scenario::Scenario;
use drillsim::sweep::SplitMix64;

fn scenarios() -> Vec<(String, String)> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios");
    let mut v: Vec<(String, String)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read_to_string(&p).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

/// Paths to every leaf of a TOML tree (tables and arrays walked).
fn leaves(v: &toml::Value, at: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        toml::Value::Table(t) => {
            for (k, x) in t {
                at.push(k.clone());
                leaves(x, at, out);
                at.pop();
            }
        }
        toml::Value::Array(a) if a.iter().any(|x| x.is_table()) => {
            for (i, x) in a.iter().enumerate() {
                at.push(format!("[{i}]"));
                leaves(x, at, out);
                at.pop();
            }
        }
        _ => out.push(at.clone()),
    }
}

fn node<'a>(v: &'a mut toml::Value, path: &[String]) -> Option<&'a mut toml::Value> {
    let mut n = v;
    for key in path {
        n = match key.strip_prefix('[').and_then(|k| k.strip_suffix(']')) {
            Some(i) => n.as_array_mut()?.get_mut(i.parse::<usize>().ok()?)?,
            None => n.as_table_mut()?.get_mut(key)?,
        };
    }
    Some(n)
}

const MUTATIONS: usize = 14;

/// Mutation `m` of the leaf at `path` (None: this one does not apply).
fn mutate(v: &toml::Value, path: &[String], m: usize) -> Option<String> {
    let mut v = v.clone();
    let (last, parent_path) = path.split_last()?;
    if m == 12 || m == 13 {
        // Drop the key, or misspell it.
        if last.starts_with('[') {
            return None;
        }
        let parent = node(&mut v, parent_path)?.as_table_mut()?;
        let old = parent.remove(last)?;
        if m == 13 {
            parent.insert(format!("{last}x"), old);
        }
        return toml::to_string(&v).ok();
    }
    let new = match m {
        0 => toml::Value::Float(f64::NAN),
        1 => toml::Value::Float(f64::INFINITY),
        2 => toml::Value::Float(f64::NEG_INFINITY),
        3 => toml::Value::Float(0.0),
        4 => toml::Value::Float(-1.0),
        5 => toml::Value::Float(1e308),
        6 => toml::Value::Float(-1e308),
        7 => toml::Value::String(String::new()),
        8 => toml::Value::Boolean(true),
        9 => toml::Value::Array(vec![]),
        10 => toml::Value::Array(vec![toml::Value::Float(1.0); 10_000]),
        _ => toml::Value::Integer(i64::MAX),
    };
    *node(&mut v, path)? = new;
    toml::to_string(&v).ok()
}

#[derive(Debug, Default)]
struct Tally {
    parse_errors: usize,
    invalid: usize,
    model_errors: usize,
    run_errors: usize,
    ran: usize,
    /// The longest case (s).
    slowest: f64,
}

/// One case: the text must give an error naming something, or a run with finite rows.
fn check(text: &str, what: &str, tally: &mut Tally) {
    if std::env::var_os("DRILLSIM_HOSTILE_TRACE").is_some() {
        eprintln!("case: {what}");
    }
    let started = std::time::Instant::now();
    let outcome = std::panic::catch_unwind(|| -> Result<usize, (usize, String)> {
        let mut s = Scenario::from_toml(text, "case").map_err(|e| (0, e.to_string()))?;
        // Bounded time per case: at most 0.2 s simulated, metrics over its second half.
        s.simulation.duration_s = s.simulation.duration_s.min(0.2);
        s.simulation.metrics_window_s = s.simulation.metrics_window_s.min(0.1);
        s.simulation.output_interval_s = s.simulation.output_interval_s.min(0.01);
        s.schedule.retain(|e| e.at_s < 0.2);
        let p = Params::new(s).map_err(|e| (1, drillsim::error_chain(&e)))?;
        let m = Drillstring::from_params(p).map_err(|e| (2, drillsim::error_chain(&e)))?;
        let r = drillsim::sim::run(&m, |_| {}).map_err(|e| (3, drillsim::error_chain(&e)))?;
        for row in &r.rows {
            assert!(
                row.iter().all(|v| v.is_finite()),
                "{what}: a non-finite output"
            );
        }
        Ok(r.rows.len())
    });
    let secs = started.elapsed().as_secs_f64();
    if secs > 2.0 {
        eprintln!("slow case ({secs:.1} s): {what}");
    }
    tally.slowest = tally.slowest.max(secs);
    match outcome {
        Err(_) => panic!("{what}: panicked"),
        Ok(Ok(_)) => tally.ran += 1,
        Ok(Err((stage, message))) => {
            // An error says what is wrong: a field, a file position, or a state and a time.
            assert!(
                message.len() > 10 && message.len() < 4000,
                "{what}: unhelpful error ({} bytes): {message:.300}",
                message.len()
            );
            match stage {
                0 => tally.parse_errors += 1,
                1 => tally.invalid += 1,
                2 => tally.model_errors += 1,
                _ => tally.run_errors += 1,
            }
        }
    }
}

#[test]
fn mutated_scenarios_give_named_errors_or_finite_runs() {
    let cases: usize = std::env::var("DRILLSIM_HOSTILE_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(400);
    let files = scenarios();
    let parsed: Vec<(String, toml::Value, Vec<Vec<String>>)> = files
        .iter()
        .map(|(name, text)| {
            let v: toml::Value = toml::from_str(text).unwrap();
            let mut out = vec![];
            leaves(&v, &mut vec![], &mut out);
            (name.clone(), v, out)
        })
        .collect();
    let seed = std::env::var("DRILLSIM_HOSTILE_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20261215);
    let mut rng = SplitMix64::new(seed);
    let mut tally = Tally::default();
    let mut done = 0;
    while done < cases {
        let (name, v, paths) = &parsed[rng.below(parsed.len())];
        let kind = rng.below(MUTATIONS + 1);
        if kind == MUTATIONS {
            // A truncated file, cut at a character boundary.
            let text = &files.iter().find(|f| &f.0 == name).unwrap().1;
            let cut = rng.below(text.len());
            let cut = (0..=cut).rev().find(|&k| text.is_char_boundary(k)).unwrap();
            check(
                &text[..cut],
                &format!("{name} cut at byte {cut}"),
                &mut tally,
            );
            done += 1;
            continue;
        }
        if paths.is_empty() {
            continue;
        }
        let path = &paths[rng.below(paths.len())];
        if let Some(text) = mutate(v, path, kind) {
            check(
                &text,
                &format!("{name}: {} mutation {kind}", path.join(".")),
                &mut tally,
            );
            done += 1;
        }
    }
    println!("{cases} cases: {tally:?}");
    assert!(tally.parse_errors + tally.invalid > cases / 4, "{tally:?}");
}

/// A field of the wrong type names its dotted path and its real line, in a nested table, in
/// an array of tables, and in the drive (whose kind decides its fields).
#[test]
fn parse_errors_name_the_dotted_path_and_the_line() {
    for (text, path, line) in [
        (
            "[string.collar]\nlength_m = 200.0\nouter_diameter_m = \"x\"\n",
            "string.collar.outer_diameter_m",
            "line 3",
        ),
        (
            "[[schedule]]\nat_s = 1.0\n[[schedule]]\nat_s = \"later\"\n",
            "schedule[1].at_s",
            "line 4",
        ),
        (
            "[drive]\nkind = \"strs\"\nstiffness_n_m_rad = \"stiff\"\n",
            "drive.stiffness_n_m_rad",
            "line 3",
        ),
    ] {
        let e = Scenario::from_toml(text, "case").unwrap_err().to_string();
        assert!(e.contains(path), "no '{path}' in: {e}");
        assert!(e.contains(line), "no '{line}' in: {e}");
    }
}

/// A number or a list for a field of named choices names the field and its choices (serde
/// alone says "invalid type: unit variant, expected string only").
#[test]
fn a_choice_field_given_a_number_lists_its_choices() {
    for (arg, needles) in [
        (
            "initial.state=1",
            &["initial.state", "`steady`", "`off-bottom`"][..],
        ),
        (
            "simulation.method=[1]",
            &["simulation.method", "`ros34pw2`"][..],
        ),
    ] {
        let e = Scenario::default().set(arg).unwrap_err().to_string();
        for n in needles {
            assert!(e.contains(n), "{arg}: no '{n}' in: {e}");
        }
    }
}

/// A section the run does not use is still checked: no NaN or inf is accepted anywhere, and
/// the observer's ranges hold while it is off (both found by the command-line campaign).
#[test]
fn unused_sections_are_checked_too() {
    for (arg, needle) in [
        (
            "initial.off_bottom_m=inf",
            "initial.off_bottom_m = inf: must be a finite number",
        ),
        (
            "observer.measurement.hook_load.delay_s=nan",
            "observer.measurement.hook_load.delay_s",
        ),
        (
            "observer.rate_hz=-5",
            "observer.rate_hz = -5: must lie in [1, 10000]",
        ),
        (
            "observer.lagged_smoothing_s=nan",
            "observer.lagged_smoothing_s = NaN: must lie in [0, 1]",
        ),
        (
            "observer.lagged_rate_window_s=3",
            "observer.lagged_rate_window_s = 3: must lie in [0, 2]",
        ),
        (
            "observer.bounce_lagged_wob_fraction=-0.1",
            "observer.bounce_lagged_wob_fraction = -0.1: must lie in [0, 1]",
        ),
    ] {
        let mut s = Scenario::default();
        assert!(
            !s.observer.enabled && s.initial.state != drillsim::scenario::InitialKind::OffBottom
        );
        s.set(arg).unwrap();
        let e = drillsim::error_chain(&Params::new(s).unwrap_err());
        assert!(e.contains(needle), "{arg}: no '{needle}' in: {e}");
    }
}

/// The Z-Torque drive's fields: each out of range names itself and its range, and a field of
/// another drive is refused naming the drive's own.
#[test]
fn z_torque_fields_are_checked() {
    for (args, needle) in [
        (
            &["drive.kind=\"z-torque\"", "drive.high_pass_s=0"][..],
            "drive.high_pass_s = 0: must lie in [0.01, 10000]",
        ),
        (
            &["drive.kind=\"z-torque\"", "drive.impedance_n_m_s_rad=-1"][..],
            "drive.impedance_n_m_s_rad = -1: must lie in [0.001, 1e6]",
        ),
        (
            &["drive.kind=\"z-torque\"", "drive.speed_gain_n_m_s_rad=inf"][..],
            "drive.speed_gain_n_m_s_rad = inf: must lie in [0.001, 1e6]",
        ),
        (
            &["drive.kind=\"z-torque\"", "drive.integral_gain_n_m_rad=nan"][..],
            "drive.integral_gain_n_m_rad = NaN: must lie in [0.001, 1e7]",
        ),
        (
            &["drive.kind=\"z-torque\"", "drive.high_pass_s=1e300"][..],
            "drive.high_pass_s = 1e300: must lie in [0.01, 10000]",
        ),
    ] {
        let mut s = Scenario::default();
        s.set_all(args).unwrap();
        let e = drillsim::error_chain(&Params::new(s).unwrap_err());
        assert!(e.contains(needle), "{args:?}: no '{needle}' in: {e}");
    }
    let e = Scenario::default()
        .set_all(&["drive.kind=\"z-torque\"", "drive.stiffness_n_m_rad=5"])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("drive.stiffness_n_m_rad: the z-torque drive does not use it (its fields: impedance_n_m_s_rad"),
        "{e}"
    );
    // A wrong type names the field, from --set and from a file (at the field's line).
    let e = Scenario::default()
        .set_all(&["drive.kind=\"z-torque\"", "drive.high_pass_s=\"slow\""])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("drive.high_pass_s") && e.contains("invalid type"),
        "{e}"
    );
    let e = Scenario::from_toml("[drive]\nkind = \"z-torque\"\nhigh_pass_s = [1]\n", "t")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("drive.high_pass_s") && e.contains("line 3"),
        "{e}"
    );
}

/// Values that no real string has are refused at their field (a hidden mutation campaign
/// found them failing later, at a model state): a bit's polar inertia of 1e-30 kg m² (a
/// step collapse on the bit's inertia) and a cutting coefficient of 1e30 (no equilibrium).
#[test]
fn unphysical_values_are_refused_at_their_field() {
    for (arg, needle) in [
        (
            "bit.polar_inertia_kg_m2=1e-30",
            "bit.polar_inertia_kg_m2 = 1e-30: must be 0 (= 1/2 m r^2) or lie in [1e-9, 10000]",
        ),
        (
            "rock.cutting_xi=1e30",
            "rock.cutting_xi = 1e30: must lie in [0, 100]",
        ),
    ] {
        let mut s = Scenario::default();
        s.set(arg).unwrap();
        let e = drillsim::error_chain(&Params::new(s).unwrap_err());
        assert!(e.contains(needle), "{arg}: no '{needle}' in: {e}");
    }
    // The ends of the ranges run.
    for arg in ["bit.polar_inertia_kg_m2=1e-9", "rock.cutting_xi=100"] {
        let mut s = Scenario::default();
        s.set_all(&[
            arg,
            "simulation.duration_s=1",
            "simulation.metrics_window_s=0.5",
        ])
        .unwrap();
        drillsim::sim::run(&drillsim::model::Drillstring::new(&s).unwrap(), |_| {})
            .unwrap_or_else(|e| panic!("{arg}: {}", drillsim::error_chain(&e)));
    }
}

/// An error that names a model state (a step collapse, a blow-up, a runaway) names the
/// scenario fields behind it too.
#[test]
fn a_state_in_an_error_names_its_fields() {
    use drillsim::solver::HybridSystem;
    let m = drillsim::model::Drillstring::new(&Scenario::default()).unwrap();
    let init = m.initial_state().unwrap();
    let drive = drillsim::sim::drive_for(&m, &init).unwrap();
    let sim = drillsim::sim::Simulation::new(&m, drive, false).unwrap();
    let name = sim.state_name(m.idx().bit_momentum);
    assert!(
        name.contains("inertia [bit]") && name.contains("bit.polar_inertia_kg_m2"),
        "{name}"
    );
    let spring = m
        .plan()
        .state_index(m.handles().torsional_spring[3])
        .unwrap();
    let name = sim.state_name(spring);
    assert!(
        name.contains("string.pipe.outer_diameter_m") && name.contains("material.shear_modulus_pa"),
        "{name}"
    );
}

/// `[operation.wob_record]`: wrong types, unknown keys and channels, huge and NaN values,
/// a binary, an empty and a short record, a huge mapping, and a recorded drive's unknown
/// `imposes`, each refused naming its field.
#[test]
fn wob_record_mistakes_are_named() {
    let dir = std::env::temp_dir().join(format!("drillsim-hostile-wob-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = dir.join("wob.csv");
    let mut text = String::from("TIME,WOB,HKLD\n");
    for k in 0..=200 {
        text.push_str(&format!("{},175,900\n", 0.5 * k as f64));
    }
    std::fs::write(&good, text).unwrap();
    let binary = dir.join("binary.csv");
    std::fs::write(&binary, vec![0u8; 3 << 20]).unwrap();
    let empty = dir.join("empty.csv");
    std::fs::write(&empty, "TIME,WOB\n").unwrap();
    let with_record = |extra: &[&str]| {
        let mut s = Scenario::default();
        s.set_all(&[
            &format!(
                "operation.wob_record.record={:?}",
                good.display().to_string()
            ),
            "operation.wob_record.map=[\"time=TIME:s\", \"wob=WOB:kN\"]",
        ])
        .unwrap();
        match s.set_all(extra) {
            Err(e) => e.to_string(),
            Ok(()) => match Params::new(s) {
                Err(e) => drillsim::error_chain(&e),
                Ok(_) => String::new(),
            },
        }
    };
    let refused = |extra: &[&str], field: &str| {
        let e = with_record(extra);
        assert!(e.contains(field), "{extra:?}: {e}");
    };
    // The good record is accepted as it is.
    assert_eq!(with_record(&[]), "");
    refused(&["operation.wob_record.record=3"], "record");
    refused(&["operation.wob_record.map=\"wob=WOB:kN\""], "map");
    refused(&["operation.wob_record.channel=3"], "channel");
    refused(&["operation.wob_record.channel=\"torque\""], "torque");
    refused(&["operation.wob_record.start_s=\"x\""], "start_s");
    refused(&["operation.wob_record.spin=1"], "spin");
    refused(
        &["operation.wob_record.map=[\"wob=WOB:furlongs\"]"],
        "operation.wob_record.map[0]",
    );
    refused(
        &["operation.wob_record.map=[\"wob=NOPE:kN\"]"],
        "operation.wob_record.map[0]",
    );
    refused(
        &["operation.wob_record.start_s=1e300"],
        "operation.wob_record.start_s",
    );
    refused(
        &["operation.wob_record.start_s=nan"],
        "operation.wob_record.start_s",
    );
    refused(
        &["operation.wob_record.smoothing_s=1e300"],
        "operation.wob_record.smoothing_s",
    );
    refused(
        &["operation.wob_record.zero_hook_load_n=1e6"],
        "operation.wob_record.zero_hook_load_n",
    );
    refused(
        &[
            "operation.wob_record.channel=\"hook_load\"",
            "operation.wob_record.map=[\"time=TIME:s\", \"hook_load=HKLD:kN\"]",
            "operation.wob_record.zero_hook_load_n=1e300",
        ],
        "must lie within",
    );
    refused(&["simulation.duration_s=1e6"], "simulation.duration_s");
    refused(
        &[&format!(
            "operation.wob_record.record={:?}",
            binary.display().to_string()
        )],
        "operation.wob_record",
    );
    refused(
        &[&format!(
            "operation.wob_record.record={:?}",
            empty.display().to_string()
        )],
        "0 valid wob samples",
    );
    let huge: Vec<String> = (0..10_000).map(|k| format!("\"wob=C{k}:kN\"")).collect();
    let e = with_record(&[&format!("operation.wob_record.map=[{}]", huge.join(","))]);
    assert!(
        e.contains("operation.wob_record.map[1]") && e.len() < 2000,
        "{}",
        &e[..e.len().min(400)]
    );
    refused(&["initial.state=\"off-bottom\""], "initial.state");
    // A WOB column that ends before the run, and one that begins after its first row.
    let ends = dir.join("ends.csv");
    std::fs::write(&ends, "TIME,WOB\n0,175\n1,175\n2,\n200,\n").unwrap();
    refused(
        &[
            &format!(
                "operation.wob_record.record={:?}",
                ends.display().to_string()
            ),
            "operation.wob_record.start_s=1.5",
            "simulation.duration_s=10",
        ],
        "operation.wob_record.start_s",
    );
    let late = dir.join("late.csv");
    std::fs::write(&late, "TIME,WOB\n0,\n1,175\n200,175\n").unwrap();
    refused(
        &[&format!(
            "operation.wob_record.record={:?}",
            late.display().to_string()
        )],
        "set start_s to 1 or later",
    );
    // A recorded drive's `imposes`, likewise.
    refused(
        &["drive.kind=\"recorded\"", "drive.imposes=\"torque\""],
        "surface_torque",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The `[record]` table: wrong types, an unknown key, a bad or doubled mapping entry and a
/// huge mapping are refused, each naming its field.
#[test]
fn record_table_mistakes_are_named() {
    let refused = |set: &str, field: &str| {
        let mut s = Scenario::default();
        let e = match s.set(set) {
            Err(e) => e.to_string(),
            Ok(()) => Params::new(s).unwrap_err().to_string(),
        };
        assert!(e.contains(field), "{set}: {e}");
    };
    refused("record.file=3", "record.file");
    refused("record.map=\"table_speed=RPM:rpm\"", "record.map");
    refused("record.map=[1]", "record.map");
    refused("record.mapping=[]", "mapping");
    refused("record.map=[\"table_speed=RPM:furlongs\"]", "record.map[0]");
    refused("record.map=[\"spin=RPM:rpm\"]", "record.map[0]");
    refused(
        "record.map=[\"table_speed=RPM:rpm\", \"table_speed=TOP:rpm\"]",
        "record.map[1]",
    );
    let huge: Vec<String> = (0..10_000)
        .map(|k| format!("\"table_speed=C{k}:rpm\""))
        .collect();
    refused(&format!("record.map=[{}]", huge.join(",")), "at most");
    // The observer's fit keys, likewise.
    refused("observer.fit_parameters=3", "observer.fit_parameters");
    refused(
        "observer.fit_parameters=[\"rock.nothing\"]",
        "observer.fit_parameters",
    );
    refused("observer.initial_values=\"x\"", "observer.initial_values");
    refused(
        "observer.initial_values=[1e300, 1]",
        "observer.initial_values[0]",
    );
    refused("observer.initial_scale=1e300", "observer.initial_scale");
    refused("observer.initial_scale=nan", "observer.initial_scale");
    // A good table is accepted.
    let mut s = Scenario::default();
    s.set("record.map=[\"table_speed=RPM:rpm\", \"time=T:s\"]")
        .unwrap();
    s.set("record.file=\"log.csv\"").unwrap();
    Params::new(s).unwrap();
}
