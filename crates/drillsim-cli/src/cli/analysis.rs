//! The analysis commands: modes, stability, lqr, scan, threshold, torque-drag.

use super::ScenarioArgs;
use drillsim::scenario::validate;
use std::path::PathBuf;

pub fn modes(
    args: &ScenarioArgs,
    json: bool,
    out: Option<PathBuf>,
    count: usize,
) -> anyhow::Result<()> {
    let s = args.resolve()?;
    let started = std::time::Instant::now();
    let r = drillsim::analysis::modes::modes(&s)?;
    let wall = started.elapsed().as_secs_f64();
    if json {
        let v = serde_json::json!({
            "axial_off_bottom": r.axial_off_bottom.omega_rad_s,
            "torsional": r.torsional.omega_rad_s,
            "axial_on_bottom": r.axial_on_bottom.omega_rad_s,
        });
        println!("{}", serde_json::to_string(&v)?);
    } else {
        println!("scenario {}: natural frequencies, rad/s (Hz)", s.name);
        println!(
            "{:>4}  {:>18}  {:>18}  {:>18}",
            "mode", "axial off bottom", "torsional", "axial on bottom"
        );
        let cell = |v: &Vec<f64>, k: usize| {
            v.get(k).map_or(String::new(), |w| {
                format!("{w:.3} ({:.4})", w / std::f64::consts::TAU)
            })
        };
        // No more rows than there are modes: a huge --count prints the table, not empty rows.
        let modes = r
            .axial_off_bottom
            .omega_rad_s
            .len()
            .max(r.torsional.omega_rad_s.len())
            .max(r.axial_on_bottom.omega_rad_s.len());
        for k in 0..count.min(modes) {
            println!(
                "{:>4}  {:>18}  {:>18}  {:>18}",
                k + 1,
                cell(&r.axial_off_bottom.omega_rad_s, k),
                cell(&r.torsional.omega_rad_s, k),
                cell(&r.axial_on_bottom.omega_rad_s, k)
            );
        }
        println!(
            "torsional rigid-body mode: {:.2e} rad/s (0 in exact arithmetic); {} nodes; {:.3} s",
            r.torsional_rigid_body_rad_s,
            r.node_depth_m.len(),
            wall
        );
    }
    if let Some(dir) = out {
        for f in crate::output::write_modes(&dir, &s, &r)? {
            if !json {
                println!("wrote {}", f.display());
            }
        }
    }
    Ok(())
}

/// Parses `start:stop:step` or `a,b,c` into depths (m, > 0).
pub fn parse_depths(text: &str) -> anyhow::Result<Vec<f64>> {
    let depths = parse_values(text).map_err(|e| anyhow::anyhow!("--depths: {e}"))?;
    if let Some(d) = depths.iter().find(|d| **d <= 0.0) {
        anyhow::bail!("--depths: {d} must be a depth > 0 m");
    }
    Ok(depths)
}

pub fn lqr(
    args: &ScenarioArgs,
    depths: Option<&str>,
    json: bool,
    out: Option<PathBuf>,
) -> anyhow::Result<()> {
    let base = args.resolve()?;
    let depths = match depths {
        Some(t) => parse_depths(t)?,
        None => vec![base.string.depth_m],
    };
    let weights = drillsim::controllers::lqr::Weights::default();
    let mut designs = vec![];
    for d in depths {
        let mut s = base.clone();
        s.string.depth_m = d;
        let p = drillsim::model::Params::new(s).map_err(|e| anyhow::anyhow!("depth {d} m: {e}"))?;
        designs.push(
            drillsim::controllers::lqr::design(&p, &weights)
                .map_err(|e| anyhow::anyhow!("depth {d} m: {e}"))?,
        );
    }
    if json {
        let list: Vec<_> = designs
            .iter()
            .map(|d| serde_json::json!({"depth_m": d.depth_m, "gains": d.gains, "closed_loop_poles": d.closed_loop_poles}))
            .collect();
        println!("{}", serde_json::to_string(&list)?);
    } else {
        println!(
            "LQR gains (Q = diag(1, 20000, 1, 80000, 950000), r = 950), V_c = V_ref − K (x − x_d)"
        );
        println!(
            "{:>8} {:>10} {:>9} {:>9} {:>9} {:>9} {:>14}",
            "depth m", "K1", "K2", "K3", "K4", "K5", "slowest pole"
        );
        for d in &designs {
            let slow = d
                .closed_loop_poles
                .iter()
                .map(|p| p[0])
                .fold(f64::NEG_INFINITY, f64::max);
            println!(
                "{:>8.0} {:>10.5} {:>9.4} {:>9.4} {:>9.3} {:>9.3} {:>12.4}/s",
                d.depth_m, d.gains[0], d.gains[1], d.gains[2], d.gains[3], d.gains[4], slow
            );
        }
    }
    if let Some(dir) = out {
        for f in crate::output::write_lqr(&dir, &base, &designs)? {
            if !json {
                println!("wrote {}", f.display());
            }
        }
    }
    Ok(())
}

pub fn stability(
    args: &ScenarioArgs,
    omega: Option<f64>,
    wob: Option<f64>,
    json: bool,
    out: Option<PathBuf>,
) -> anyhow::Result<()> {
    let mut s = args.resolve()?;
    if let Some(w) = omega {
        s.operation.rotary_speed_rad_s = w;
    }
    if let Some(f) = wob {
        s.operation.wob_n = f;
    }
    validate(&s)?;
    let r = drillsim::analysis::stability::stability(&s)?;
    if json {
        println!("{}", serde_json::to_string(&r)?);
    } else {
        println!(
            "steady drilling at ω_d = {} rad/s, WOB = {} N ({} m, {} drive): linearly {}; largest growth rate {:.5} 1/s",
            s.operation.rotary_speed_rad_s,
            s.operation.wob_n,
            s.string.depth_m,
            s.drive.label(),
            if r.stable { "STABLE" } else { "UNSTABLE" },
            r.max_growth_rate
        );
        if r.observer_states > 0 {
            println!("  (plant + observer + LQR: the plant's states and the torsional observer's {}, continuous and undelayed channels; docs/observer.md)", r.observer_states);
            if let Some(l) = &r.sampled {
                println!(
                    "  sampled as it runs ({:.0} Hz, channel delays {:?} periods): {}; largest growth rate {:.5} 1/s, at {:.3} Hz",
                    1.0 / l.period_s,
                    l.delay_periods,
                    if l.stable { "STABLE" } else { "UNSTABLE" },
                    l.max_growth_rate,
                    l.dominant.im / std::f64::consts::TAU
                );
            }
        }
        if s.rock.surface_amplitude_m > 0.0 {
            println!("  (about the profile-averaged state: the rock profile's periodic forcing is not in the linearisation; docs/analysis.md)");
        }
        for u in &r.unstable {
            let e = &u.eigenvalue;
            println!(
                "  unstable mode: λ = {:.5} ± {:.5}i 1/s (ζ = {:.4}, period {:.2} s)",
                e.re,
                e.im,
                e.damping_ratio,
                if e.im > 0.0 {
                    std::f64::consts::TAU / e.im
                } else {
                    f64::INFINITY
                }
            );
            let pick: Vec<String> = r
                .node_depth_m
                .iter()
                .zip(&u.torsional_speed_shape)
                .step_by((r.node_depth_m.len() / 8).max(1))
                .map(|(d, v)| format!("{d:.0} m: {v:.2}"))
                .collect();
            println!(
                "    torsional speed amplitude along the string: {}",
                pick.join(", ")
            );
        }
        println!("  lowest eigenvalues (re, im) 1/s, damping ratio:");
        for e in r.eigenvalues.iter().filter(|e| e.im >= 0.0).take(10) {
            println!(
                "    {:>12.5} {:>12.5}  ζ = {:.4}",
                e.re, e.im, e.damping_ratio
            );
        }
        println!("  {} neutral eigenvalues (|λ| ≤ 1e-9 ‖J‖: the bit angle, table angle and drilled depth integrators, and round-off splits of their zeros)", r.neutral);
        println!("  searched: {}", r.eigenvalue_search);
    }
    if let Some(dir) = out {
        for f in crate::output::write_stability(&dir, &s, &r)? {
            if !json {
                println!("wrote {}", f.display());
            }
        }
    }
    Ok(())
}

pub fn scan(
    field: &str,
    values: &str,
    args: &ScenarioArgs,
    simulate: bool,
    json: bool,
    out: Option<std::path::PathBuf>,
    jobs: Option<usize>,
) -> anyhow::Result<()> {
    use drillsim::sweep::{Axis, Base, Scale, Sweep, SweepCriterion};
    // A one-axis sweep with the linear criterion (and the simulated one with --simulate):
    // the sweep's files, resumption and maps, and its checks of the range.
    let (values, range) = if values.contains(':') {
        (vec![], values.to_string())
    } else {
        let list = values
            .split(',')
            .map(|v| {
                v.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .map(toml::Value::Float)
                    .ok_or_else(|| anyhow::anyhow!("values: '{v}' is not a finite number"))
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        (list, String::new())
    };
    let sweep = Sweep {
        name: format!("scan-{field}"),
        description: format!("stability along {field}"),
        base: Base {
            scenario: args
                .scenario
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or_default(),
            preset: args.preset.clone().unwrap_or_default(),
            set: args.sets.clone(),
        },
        axis: vec![Axis {
            field: field.into(),
            values,
            range,
            count: None,
            from: None,
            to: None,
            scale: Scale::Linear,
            zip: String::new(),
        }],
        random: None,
        criterion: if simulate {
            SweepCriterion::Both
        } else {
            SweepCriterion::Linear
        },
    };
    let l = sweep.prepare(std::path::Path::new("."))?;
    let out = out.unwrap_or_else(|| std::path::PathBuf::from("out/scan").join(field));
    let rows = super::sweep::run(
        &l,
        &super::sweep::SweepOptions {
            file: std::path::PathBuf::new(),
            jobs,
            out: Some(out.clone()),
            shard: None,
            timeseries: false,
            plot: false,
            quiet: true,
        },
    )?;
    if json {
        println!("{}", serde_json::to_string(&rows)?);
        return Ok(());
    }
    let header = format!("{field}  linear stability (growth rate 1/s)");
    println!(
        "{header}{}",
        if simulate {
            "   simulated: stick-slip  SSI    bit-bounce"
        } else {
            ""
        }
    );
    let width = field.len();
    for r in &rows {
        let value = r[field].as_f64().map_or("?".into(), |v| format!("{v}"));
        if r["status"] != "ok" {
            println!(
                "{value:>width$}  failed: {}",
                r["error"].as_str().unwrap_or("?")
            );
            continue;
        }
        let stable = if r["linear_stable"] == true {
            "stable  "
        } else {
            "UNSTABLE"
        };
        let mut line = format!(
            "{value:>width$}  {stable} {:+.5}",
            r["max_growth_rate_1_s"].as_f64().unwrap_or(f64::NAN)
        );
        if simulate {
            line += &format!(
                "{:>24} {:>6.3} {:>10}",
                r["stick_slip"].to_string(),
                r["ssi"].as_f64().unwrap_or(f64::NAN),
                r["bit_bounce"].to_string()
            );
        }
        println!("{line}");
    }
    eprintln!("wrote {}", out.join("results.csv").display());
    Ok(())
}

/// start:stop:step or a comma-separated list of numbers.
pub fn parse_values(text: &str) -> anyhow::Result<Vec<f64>> {
    let num = |v: &str| -> anyhow::Result<f64> {
        v.trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| anyhow::anyhow!("values: '{v}' is not a finite number"))
    };
    let parts: Vec<&str> = text.split(':').collect();
    match parts.len() {
        1 => text.split(',').map(num).collect(),
        3 => {
            let (a, b, st) = (num(parts[0])?, num(parts[1])?, num(parts[2])?);
            anyhow::ensure!(
                st > 0.0 && b >= a,
                "values {text}: need start <= stop and step > 0"
            );
            // Checked as a float before the cast: a tiny step must not wrap the count.
            let span = ((b - a) / st + 1e-9).floor();
            anyhow::ensure!(
                span < 10_000.0,
                "values {text}: {:.3e} points; at most 10000",
                span + 1.0
            );
            let n = span as usize + 1;
            Ok((0..n).map(|i| a + i as f64 * st).collect())
        }
        _ => anyhow::bail!("values '{text}': expected start:stop:step or a comma-separated list"),
    }
}

#[allow(clippy::too_many_arguments)]
pub fn threshold(
    args: &ScenarioArgs,
    wob: &str,
    drives: Option<&str>,
    vary: &str,
    omega: &str,
    criterion: &str,
    tolerance: f64,
    json: bool,
    out: &std::path::Path,
) -> anyhow::Result<()> {
    use drillsim::analysis::threshold::{threshold, Criterion};
    let base = args.resolve()?;
    let wobs = parse_values(wob).map_err(|e| anyhow::anyhow!("--wob: {e}"))?;
    let (lo, hi) = match omega
        .split_once(':')
        .map(|(a, b)| (a.trim().parse::<f64>(), b.trim().parse::<f64>()))
    {
        Some((Ok(a), Ok(b))) if a.is_finite() && b.is_finite() && b > a => (a, b),
        _ => anyhow::bail!("--range '{omega}': expected LO:HI with LO < HI"),
    };
    let speed = vary == drillsim::analysis::threshold::SPEED_FIELD;
    anyhow::ensure!(
        !speed || (lo > 0.0 && hi <= 200.0),
        "--range '{omega}': the rotary speed is searched within (0, 200] rad/s"
    );
    // One trial value up front, so a bad --vary fails before anything runs.
    base.clone()
        .set(&format!("{vary}={lo}"))
        .map_err(|e| anyhow::anyhow!("--vary: {e}"))?;
    anyhow::ensure!(
        tolerance > 0.0 && tolerance.is_finite(),
        "--tolerance {tolerance}: must be > 0 rad/s"
    );
    let crit = match criterion {
        "linear" => Criterion::Linear,
        "simulated" => Criterion::Simulated,
        _ => anyhow::bail!("--criterion '{criterion}': expected linear or simulated"),
    };
    let no_set_point = |kind: &str| {
        anyhow::anyhow!(
            "--drives: the {kind} drive imposes a record and has no speed set point: a threshold speed means nothing for it"
        )
    };
    let mut scenarios = vec![];
    match drives {
        None => {
            anyhow::ensure!(
                base.drive.has_set_point(),
                "the scenario's {} drive imposes a record and has no speed set point: a threshold speed means nothing for it (choose drives with --drives)",
                base.drive.name()
            );
            scenarios.push((base.drive.label().to_string(), base.clone()))
        }
        Some(list) => {
            for kind in list.split(',').map(str::trim) {
                if drillsim::drives::DriveSpec::default_of(kind).is_some_and(|d| !d.has_set_point())
                {
                    return Err(no_set_point(kind));
                }
                let mut s = base.clone();
                // `lqr-observer`: the LQR fed by the observer, with the scenario's
                // [observer] settings, switched on.
                // Typed values, never text: a drive name cannot inject TOML.
                let string = |v: &str| toml::Value::String(v.into());
                let (entries, observer) = match kind {
                    "lqr-observer" => (vec![("kind", "lqr"), ("feedback", "observer")], true),
                    "lqr-two-mode" => (vec![("kind", "lqr"), ("model", "two-mode")], false),
                    "lqr-two-mode-observer" => (
                        vec![
                            ("kind", "lqr"),
                            ("model", "two-mode"),
                            ("feedback", "observer"),
                        ],
                        true,
                    ),
                    _ => (vec![("kind", kind)], false),
                };
                let table: toml::Table = entries
                    .into_iter()
                    .map(|(k, v)| (k.to_string(), string(v)))
                    .collect();
                s.drive = toml::Value::Table(table)
                    .try_into()
                    .map_err(|_| {
                        anyhow::anyhow!(
                            "--drives: unknown drive '{kind}'; known: {}, lqr-observer, lqr-two-mode, lqr-two-mode-observer",
                            drillsim::drives::DriveSpec::KINDS.join(", ")
                        )
                    })?;
                s.observer.enabled |= observer;
                scenarios.push((kind.to_string(), s));
            }
        }
    }
    // Every (drive, WOB) point is independent: spread them over the cores.
    let mut jobs = vec![];
    for (name, s) in &scenarios {
        for &w in &wobs {
            let mut s = s.clone();
            s.operation.wob_n = w;
            validate(&s).map_err(|e| anyhow::anyhow!("WOB {w} N, drive {name}: {e}"))?;
            jobs.push((name.clone(), s));
        }
    }
    let results = super::parallel(&jobs, "threshold points", |(_, s)| {
        threshold(s, vary, lo, hi, 24, tolerance, crit).map_err(anyhow::Error::from)
    });
    let mut rows = vec![];
    for ((name, s), r) in jobs.iter().zip(results) {
        rows.push((name.clone(), s.operation.wob_n, r?));
    }
    let mut w = csv::Writer::from_writer(vec![]);
    w.write_record([
        "drive",
        "wob_n",
        "field",
        "threshold",
        "below_range",
        "passes_above",
        "criterion",
    ])?;
    for (name, wob, t) in &rows {
        w.write_record([
            name.clone(),
            format!("{wob}"),
            vary.to_string(),
            t.threshold.map_or(String::new(), |v| format!("{v}")),
            format!("{}", t.below_range),
            format!("{}", t.passes_above),
            criterion.to_string(),
        ])?;
    }
    let json_rows: Vec<_> = rows
        .iter()
        .map(|(n, _, t)| serde_json::json!({"drive": n, "threshold": t}))
        .collect();
    if json {
        println!("{}", serde_json::to_string(&json_rows)?);
    } else {
        let what = if speed {
            "threshold rotary speed (rad/s".to_string()
        } else {
            format!("threshold of {vary} (passing side")
        };
        println!(
            "{what}; {criterion}, {:.0} m, searched {lo}–{hi}, ±{tolerance}); — = none in range",
            base.string.depth_m
        );
        print!("{:>10}", "WOB (kN)");
        for (name, _) in &scenarios {
            print!(" {name:>14}");
        }
        println!();
        for (i, &wv) in wobs.iter().enumerate() {
            print!("{:>10.0}", wv * 1e-3);
            for k in 0..scenarios.len() {
                let t = &rows[k * wobs.len() + i].2;
                let cell = match t.threshold {
                    Some(v) if t.below_range => format!("< {v:.1}"),
                    Some(v) if !t.passes_above => format!("≤ {v:.2}"),
                    Some(v) => format!("{v:.2}"),
                    None => "—".into(),
                };
                print!(" {cell:>14}");
            }
            println!();
        }
    }
    let series: Vec<(String, Vec<(f64, f64)>)> = scenarios
        .iter()
        .enumerate()
        .map(|(k, (name, _))| {
            // Points below the searched range have no threshold to draw.
            let pts = (0..wobs.len())
                .filter_map(|i| {
                    let t = &rows[k * wobs.len() + i].2;
                    t.threshold.filter(|_| !t.below_range).map(|v| (wobs[i], v))
                })
                .collect();
            (name.clone(), pts)
        })
        .collect();
    let title = format!(
        "{} — threshold {}, {:.0} m ({criterion})",
        base.name,
        if speed { "rotary speed" } else { vary },
        base.string.depth_m
    );
    let (svg, png) = crate::output::plot::threshold_files(&title, &series)?;
    let mut j = serde_json::to_vec_pretty(&json_rows)?;
    j.push(b'\n');
    let files = crate::output::write_files(
        out,
        [
            (
                "threshold.csv",
                w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?,
            ),
            ("threshold.json", j),
            ("threshold.svg", svg.into_bytes()),
            ("threshold.png", png),
        ],
    )?;
    if !json {
        for p in files {
            println!("wrote {}", p.display());
        }
    }
    Ok(())
}

/// Parses `--friction`: a comma-separated list of friction factors, each 0–1.
pub fn parse_friction(text: &str) -> anyhow::Result<Vec<f64>> {
    anyhow::ensure!(
        !text.trim().is_empty(),
        "--friction '{text}': an empty list; give friction factors 0–1, e.g. 0.1,0.2,0.3"
    );
    text.split(',')
        .map(|v| {
            let mu = v.trim().parse::<f64>().map_err(|_| {
                anyhow::anyhow!(
                    "--friction '{}': not a number; friction factors are 0–1",
                    v.trim()
                )
            })?;
            anyhow::ensure!(
                (0.0..=1.0).contains(&mu),
                "--friction {mu}: a friction factor is outside 0–1"
            );
            Ok(mu)
        })
        .collect()
}

pub fn torque_drag(
    args: &ScenarioArgs,
    friction: &str,
    cased_friction: Option<f64>,
    step_m: f64,
    json: bool,
    out: Option<PathBuf>,
) -> anyhow::Result<()> {
    use drillsim::analysis::torque_drag::{torque_drag, Options, TdOperation, TorqueDragError};
    let factors = parse_friction(friction)?;
    if let Some(mu) = cased_friction {
        anyhow::ensure!(
            (0.0..=1.0).contains(&mu),
            "--cased-friction {mu}: a friction factor is outside 0–1"
        );
    }
    anyhow::ensure!(
        step_m.is_finite() && step_m > 0.0,
        "--step-m {step_m}: the step between bit depths is outside (0, ∞) m"
    );
    let s = args.resolve()?;
    let r =
        torque_drag(&s, &Options::new(factors, cased_friction, step_m)).map_err(|e| match &e {
            TorqueDragError::Option { option: "step", .. } => {
                anyhow::anyhow!("--step-m: {}", drillsim::error_chain(&e))
            }
            _ => anyhow::Error::from(e),
        })?;
    let out = out.unwrap_or_else(|| {
        let d = args.default_out(&s);
        d.with_file_name(format!(
            "{}-torque-drag",
            d.file_name()
                .map_or("scenario".into(), |n| n.to_string_lossy())
        ))
    });

    let mut w = csv::Writer::from_writer(vec![]);
    w.write_record([
        "friction_factor",
        "operation",
        "bit_md_m",
        "hook_load_n",
        "surface_torque_n_m",
    ])?;
    for c in &r.curves {
        for (i, d) in r.bit_md_m.iter().enumerate() {
            w.write_record([
                format!("{}", c.friction_factor),
                c.operation.name().to_string(),
                format!("{d}"),
                format!("{}", c.hook_load_n[i]),
                format!("{}", c.surface_torque_n_m[i]),
            ])?;
        }
    }
    let mut wp = csv::Writer::from_writer(vec![]);
    wp.write_record([
        "md_m",
        "operation",
        "tension_n",
        "torque_n_m",
        "normal_force_n_m",
    ])?;
    for p in &r.profiles {
        for i in 0..p.md_m.len() {
            wp.write_record([
                format!("{}", p.md_m[i]),
                p.operation.name().to_string(),
                format!("{}", p.tension_n[i]),
                format!("{}", p.torque_n_m[i]),
                format!("{}", p.normal_force_n_m[i]),
            ])?;
        }
    }
    if json {
        println!("{}", serde_json::to_string(&r)?);
    } else {
        let cased = cased_friction.map_or(String::new(), |mu| {
            format!("; cased hole held at friction factor {mu}")
        });
        println!(
            "scenario {}: static torque & drag (soft string) at TD {} m; WOB {:.1} kN, TOB {:.2} kN·m (steady drilling at {} rad/s){cased}",
            s.name,
            r.depth_m,
            r.wob_n * 1e-3,
            r.tob_n_m * 1e-3,
            r.rotary_speed_rad_s
        );
        println!(
            "{:<20} {:>8} {:>14} {:>22}",
            "operation", "friction", "hook load kN", "surface torque kN·m"
        );
        for op in TdOperation::ALL {
            for &mu in &r.options.friction_factors {
                if let Some(c) = r.curve(mu, op) {
                    println!(
                        "{:<20} {:>8} {:>14.1} {:>22.2}",
                        op.name(),
                        mu,
                        c.hook_load_n.last().copied().unwrap_or(f64::NAN) * 1e-3,
                        c.surface_torque_n_m.last().copied().unwrap_or(f64::NAN) * 1e-3
                    );
                }
            }
        }
    }
    let title = format!(
        "{} — static torque & drag (soft string), bit depth {:.0}–{:.0} m",
        s.name,
        r.bit_md_m.first().copied().unwrap_or(0.0),
        r.depth_m
    );
    let (svg, png) = crate::output::plot::torque_drag_files(&title, &r)?;
    let mut j = serde_json::to_vec_pretty(&serde_json::json!({ "scenario": s, "torque_drag": r }))?;
    j.push(b'\n');
    let files = crate::output::write_files(
        &out,
        [
            (
                "torque_drag.csv",
                w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?,
            ),
            (
                "torque_drag_profile.csv",
                wp.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?,
            ),
            ("torque_drag.json", j),
            ("torque_drag.svg", svg.into_bytes()),
            ("torque_drag.png", png),
        ],
    )?;
    if !json {
        for p in files {
            println!("wrote {}", p.display());
        }
    }
    Ok(())
}
