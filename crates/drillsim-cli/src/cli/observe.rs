//! `drillsim observe`: the observer's built-in suite, run in parallel, scored and tabled.

use drillsim::analysis::observer_suite::{self as suite, CaseResult};

pub fn observe(quick: bool, design: &str, out: &std::path::Path) -> anyhow::Result<()> {
    let mut designs = vec![];
    for d in design.split(',').map(str::trim) {
        designs.push(match d {
            "adaptive" => drillsim::scenario::ObserverDesign::Adaptive,
            "kalman" => drillsim::scenario::ObserverDesign::Kalman,
            _ => anyhow::bail!(
                "--design '{d}': expected adaptive, kalman or both as adaptive,kalman"
            ),
        });
    }
    let cases = suite::cases(quick, &designs);
    let results = super::parallel(&cases, "observer cases", |c| {
        suite::run(c).map_err(anyhow::Error::from)
    });
    let mut rows: Vec<CaseResult> = vec![];
    for (c, r) in cases.iter().zip(results) {
        rows.push(r.map_err(|e| anyhow::anyhow!("case {c:?}: {e:#}"))?);
    }
    let f = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v}"));
    let md = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.2}"));
    let mut w = csv::Writer::from_writer(vec![]);
    w.write_record([
        "depth_m",
        "wob_n",
        "rotary_speed_rad_s",
        "drive",
        "noise",
        "design",
        "stick_slip",
        "bit_bounce",
        "bit_speed_rms_rad_s",
        "bit_speed_rms_over_omega_d",
        "twist_rms_rad",
        "tob_rms_n_m",
        "wob_rms_n",
        "stick_precision",
        "stick_recall",
        "stick_f1",
        "stick_delay_s",
        "bounce_precision",
        "bounce_recall",
        "friction_mu0_error",
        "friction_alpha_error",
        "lag_s",
        "bit_speed_lagged_rms_over_omega_d",
        "tob_lagged_rms_n_m",
        "stick_lagged_f1",
        "bounce_lagged_precision",
        "bounce_lagged_recall",
    ])?;
    let mut table = String::from(
        "| depth (m) | WOB (kN) | ω_d (rad/s) | drive | noise | design | stick-slip | bounce | bit speed RMS / ω_d: now | at lag | stick F1 | stick delay (s) | bounce recall: now | at lag | μ₀ error | α error |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in &rows {
        let (c, s) = (&r.case, &r.score);
        w.write_record([
            format!("{}", c.depth_m),
            format!("{}", c.wob_n),
            format!("{}", c.rotary_speed_rad_s),
            c.drive.to_string(),
            format!("{}", c.noise),
            c.design.name().to_string(),
            format!("{}", r.stick_slip),
            format!("{}", r.bit_bounce),
            format!("{}", s.rms.bit_speed_rad_s),
            format!("{}", s.rms.bit_speed_over_omega_d),
            format!("{}", s.rms.twist_rad),
            format!("{}", s.rms.tob_n_m),
            format!("{}", s.rms.wob_n),
            f(s.stick.precision),
            f(s.stick.recall),
            f(s.stick.f1),
            f(s.stick.mean_delay_s),
            f(s.bounce.precision),
            f(s.bounce.recall),
            format!("{}", error(&s.friction_mu0)),
            format!("{}", error(&s.friction_alpha)),
            format!("{}", s.lagged.lag_s),
            format!("{}", s.lagged.rms.bit_speed_over_omega_d),
            format!("{}", s.lagged.rms.tob_n_m),
            f(s.lagged.stick.f1),
            f(s.lagged.bounce.precision),
            f(s.lagged.bounce.recall),
        ])?;
        table.push_str(&format!(
            "| {} | {:.0} | {} | {} | {} | {} | {} | {} | {:.3} | {:.3} | {} | {} | {} | {} | {:+.2} | {:+.2} |\n",
            c.depth_m,
            c.wob_n * 1e-3,
            c.rotary_speed_rad_s,
            c.drive,
            if c.noise { "on" } else { "off" },
            c.design.name(),
            super::yes(r.stick_slip),
            super::yes(r.bit_bounce),
            s.rms.bit_speed_over_omega_d,
            s.lagged.rms.bit_speed_over_omega_d,
            md(s.stick.f1),
            md(s.stick.mean_delay_s),
            md(s.bounce.recall),
            md(s.lagged.bounce.recall),
            error(&s.friction_mu0),
            error(&s.friction_alpha)
        ));
    }
    print!("{table}");
    let mut series: Vec<(String, Vec<(f64, f64)>)> = vec![];
    for design in &designs {
        for d in ["conventional", "strs-motor", "lqr"] {
            let pts = rows
                .iter()
                .filter(|r| r.case.drive == d && r.case.design == *design && r.stick_slip)
                .filter_map(|r| {
                    r.score
                        .stick
                        .f1
                        .map(|f1| (r.score.rms.bit_speed_over_omega_d, f1))
                })
                .collect();
            series.push((format!("{d} ({})", design.name()), pts));
        }
    }
    let (svg, png) = crate::output::plot::observe_files(
        "observer suite: cases with stick-slip (bit-speed error vs stick detection)",
        &series,
    )?;
    let mut j = serde_json::to_vec_pretty(&rows)?;
    j.push(b'\n');
    let files = crate::output::write_files(
        out,
        [
            (
                "observe.csv",
                w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?,
            ),
            ("observe.json", j),
            ("observe.md", table.into_bytes()),
            ("observe.svg", svg.into_bytes()),
            ("observe.png", png),
        ],
    )?;
    for p in files {
        println!("wrote {}", p.display());
    }
    Ok(())
}

/// A paper's parameter's relative error (NaN where the law has none: the suite runs the
/// paper's law).
fn error(p: &Option<drillsim::sim::observer_score::Parameter>) -> f64 {
    p.as_ref().map_or(f64::NAN, |p| p.error)
}
