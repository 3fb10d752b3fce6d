//! Range checks of every scenario field. The first violation is returned, naming the
//! field, its value and the allowed range.

use super::{DriveSpec, Scenario, ScenarioError};

/// The problems found, and the rule checked for each field (for a form to show).
struct Checker(Vec<ScenarioError>, Vec<(String, String)>);

/// A number as a person writes it: 0.01, 200, 1e-12.
fn short(x: f64) -> String {
    if x != 0.0 && (x.abs() < 1e-3 || x.abs() >= 1e6) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// A value as an error message echoes it: in full, but huge or tiny ones in exponent form
/// (1e308 is not echoed as 309 digits).
fn echo(x: f64) -> String {
    if x != 0.0 && x.is_finite() && (x.abs() >= 1e15 || x.abs() < 1e-9) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

impl Checker {
    fn fail(&mut self, field: &str, value: impl ToString, rule: &str) {
        let value = value.to_string();
        // A number that prints long (1e308 as 309 digits) is echoed in exponent form.
        let value = match value.parse::<f64>() {
            Ok(x) if value.len() > 12 => echo(x),
            _ => super::clip(&value),
        };
        self.0.push(ScenarioError::Invalid {
            field: field.into(),
            value,
            rule: rule.into(),
        });
    }
    fn rule(&mut self, field: &str, rule: impl FnOnce() -> String) {
        if !self.1.iter().any(|(f, _)| f == field) {
            self.1.push((field.to_string(), rule()));
        }
    }
    fn positive(&mut self, field: &str, v: f64) {
        self.rule(field, || "> 0".into());
        if !(v.is_finite() && v > 0.0) {
            self.fail(field, echo(v), "must be a finite number > 0");
        }
    }
    fn non_negative(&mut self, field: &str, v: f64) {
        self.rule(field, || ">= 0".into());
        if !(v.is_finite() && v >= 0.0) {
            self.fail(field, echo(v), "must be a finite number >= 0");
        }
    }
    fn finite(&mut self, field: &str, v: f64) {
        if !v.is_finite() {
            self.fail(field, echo(v), "must be a finite number");
        }
    }
    fn range(&mut self, field: &str, v: f64, lo: f64, hi: f64) {
        self.rule(field, || format!("[{}, {}]", short(lo), short(hi)));
        if !(v.is_finite() && v >= lo && v <= hi) {
            self.fail(
                field,
                echo(v),
                &format!("must lie in [{}, {}]", short(lo), short(hi)),
            );
        }
    }
    fn segments(&mut self, field: &str, n: u32) {
        self.rule(field, || "1 to 2000, whole".into());
        if !(1..=2000).contains(&n) {
            self.fail(field, n, "must be a whole number from 1 to 2000");
        }
    }
    fn tube(&mut self, name: &str, od: f64, id: f64) {
        self.positive(&format!("{name}.outer_diameter_m"), od);
        if od.is_finite() && od > MAX_DIAMETER_M {
            self.fail(
                &format!("{name}.outer_diameter_m"),
                od,
                &format!(
                    "must be at most {MAX_DIAMETER_M} m: drill-string tubes are under 0.6 m across"
                ),
            );
        }
        self.non_negative(&format!("{name}.inner_diameter_m"), id);
        if od.is_finite() && id.is_finite() && id >= od {
            self.fail(
                &format!("{name}.inner_diameter_m"),
                id,
                &format!("must be less than {name}.outer_diameter_m ({od})"),
            );
        }
    }
}

/// The fastest mud a bore or an annulus carries (m/s): a pump moves mud through drill pipe
/// at a few m/s (the Fig. 10 string: 4.3 in the pipe, 9.4 in the collars). A bore of a
/// micrometre would carry it at 10¹⁴ m/s and its drag (B3) would leave no equilibrium.
const MAX_MUD_SPEED_M_S: f64 = 100.0;

/// The mud's peak speed, Q_m + Q_a over the flow area, in each bore and each annulus.
fn check_mud_speeds(c: &mut Checker, s: &Scenario) {
    let q = s.mud.flow_mean_m3_s.abs() + s.mud.flow_amplitude_m3_s.abs();
    if !(q.is_finite() && q > 0.0) {
        return;
    }
    let quarter_pi = std::f64::consts::PI / 4.0;
    let mut top = 0.0;
    for sec in s.string.sections(&s.material) {
        // The narrowest hole along the section: the open hole, or a casing it runs in.
        let bottom = top
            + if sec.kind.in_hole() {
                sec.length_m
            } else {
                0.0
            };
        let (dw, wall) = std::iter::once(top)
            // Each hole interval it spans: the one at its top, and one below each shoe inside.
            .chain(
                s.well
                    .hole
                    .iter()
                    .map(|h| h.bottom_md_m)
                    .filter(|&b| b > top && b < bottom),
            )
            .map(|md| {
                let k = s.well.hole.iter().position(|h| md < h.bottom_md_m);
                match k {
                    Some(k) => (
                        s.well.hole[k].diameter_m,
                        format!("well.hole[{k}].diameter_m"),
                    ),
                    None => (
                        s.well.wellbore_diameter_m,
                        "well.wellbore_diameter_m".to_string(),
                    ),
                }
            })
            .fold((f64::INFINITY, String::new()), |a, b| {
                if b.0 < a.0 {
                    b
                } else {
                    a
                }
            });
        if sec.kind.in_hole() {
            top = bottom;
        }
        let (name, od, id, annulus) = (
            sec.field.as_str(),
            sec.outer_diameter_m,
            sec.inner_diameter_m,
            sec.kind.in_hole(),
        );
        if id.is_finite() && id > 0.0 {
            let v = q / (quarter_pi * id * id);
            if v > MAX_MUD_SPEED_M_S {
                c.fail(
                    &format!("{name}.inner_diameter_m"),
                    id,
                    &format!("carries the mud (mud.flow_mean_m3_s + flow_amplitude_m3_s = {q} m³/s) at {v:.3e} m/s, more than {MAX_MUD_SPEED_M_S} m/s: widen the bore, or make the section solid (0)"),
                );
            }
        }
        let open = quarter_pi * (dw * dw - od * od);
        if annulus && open.is_finite() && open > 0.0 && q / open > MAX_MUD_SPEED_M_S {
            c.fail(
                &format!("{name}.outer_diameter_m"),
                od,
                &format!("leaves an annulus (to {wall} = {dw}) that carries the mud at {:.3e} m/s, more than {MAX_MUD_SPEED_M_S} m/s", q / open),
            );
        }
    }
}

/// Physical bounds (the model's ranges, not the paper's): the deepest wells are about 12 km,
/// drill-string tubes and bits under 0.6 m across.
const MAX_DEPTH_M: f64 = 15_000.0;
const MAX_DIAMETER_M: f64 = 1.0;
/// Bounds of the bit–rock friction law's μ₀ and α (Eq. 8).
const MAX_MU0: f64 = 2.0;
/// A virtual spring–damper stiffer than this is no soft drive, and its step would be
/// microseconds (the STRS of the paper has 1300 N m/rad and 700 N m s/rad).
const MAX_ALPHA: f64 = 100.0;
/// The largest rotary speed set point (rad/s), about 1900 rpm: beyond any top drive.
const MAX_ROTARY_SPEED: f64 = 200.0;
/// The integrator's step limit: a run that needs more steps is refused before it starts.
const MAX_STEPS: f64 = crate::solver::MAX_RUN_STEPS as f64;

/// The weight of the string below the hook (N): the kelly in air, the sections in the
/// hole and the bit buoyed in the mud, in an inclined well only their axial part (each
/// section's by its drop in true vertical depth). None while an input is not a finite
/// number.
fn hanging_weight(s: &Scenario, path: Option<&crate::well::WellPath>) -> Option<f64> {
    let area = |od: f64, id: f64| std::f64::consts::PI / 4.0 * (od * od - id * id);
    let rho = s.material.density_kg_m3;
    let buoyed = rho - s.mud.density_kg_m3;
    let g = s.well.gravity_m_s2;
    let sections = s.string.sections(&s.material);
    let (kelly, hole) = sections.split_first()?;
    let path = path?;
    let tvd = |md: f64| path.at(md).position[2];
    let mut top = 0.0;
    let mass_in_hole: f64 = hole
        .iter()
        .map(|k| {
            let axial = if path.is_vertical() {
                1.0
            } else {
                (tvd(top + k.length_m) - tvd(top)) / k.length_m
            };
            top += k.length_m;
            (k.density_kg_m3 - s.mud.density_kg_m3)
                * (area(k.outer_diameter_m, k.inner_diameter_m) * k.length_m)
                * axial
        })
        .sum();
    let w = g
        * (rho * area(kelly.outer_diameter_m, kelly.inner_diameter_m) * kelly.length_m
            + mass_in_hole
            + s.bit.mass_kg * buoyed / rho * path.at(top).tangent[2]);
    w.is_finite().then_some(w)
}

fn check_rock(c: &mut Checker, p: &str, r: &super::Rock, operation: &super::Operation) {
    c.range(
        &format!("{p}.contact_stiffness_n_m"),
        r.contact_stiffness_n_m,
        1.0,
        1e13,
    );
    c.non_negative(
        &format!("{p}.contact_damping_n_s_m"),
        r.contact_damping_n_s_m,
    );
    c.non_negative(&format!("{p}.surface_amplitude_m"), r.surface_amplitude_m);
    c.finite(&format!("{p}.bit_factor"), r.bit_factor);
    c.non_negative(&format!("{p}.threshold_force_n"), r.threshold_force_n);
    // The friction law's shape (Eq. 8) within what a bit on rock shows: μ₀ of a few
    // tenths, the Stribeck terms of order 1–10.
    c.range(&format!("{p}.friction_mu0"), r.friction_mu0, 0.0, MAX_MU0);
    c.range(
        &format!("{p}.friction_alpha"),
        r.friction_alpha,
        0.0,
        MAX_ALPHA,
    );
    c.range(&format!("{p}.friction_beta"), r.friction_beta, 0.0, 1e3);
    c.range(&format!("{p}.friction_gamma"), r.friction_gamma, 1e-3, 10.0);
    c.range(&format!("{p}.friction_nu"), r.friction_nu, 0.0, 10.0);
    // ξ of Eq. 7 scales the cutting torque W r_b ξ √(d/r_b): a coefficient of order 1.
    c.range(&format!("{p}.cutting_xi"), r.cutting_xi, 0.0, 100.0);
    c.positive(&format!("{p}.rop_c1"), r.rop_c1);
    if !(r.rop_c2.is_finite() && r.rop_c2 < 0.0) {
        c.fail(
            &format!("{p}.rop_c2"),
            r.rop_c2,
            "must be a finite number < 0 (the ROP threshold of Eq. 10)",
        );
    }
    c.positive(&format!("{p}.stick_speed_rad_s"), r.stick_speed_rad_s);
    check_stick_band(c, p, r, operation);
    check_rgd(c, p, r);
    if r.law == super::LawName::User && crate::bitlaws::user::find(&r.user_law).is_none() {
        let names = crate::bitlaws::user::names();
        c.fail(
            &format!("{p}.user_law"),
            format!("{:?}", r.user_law),
            &format!(
                "is no registered bit law (registered: {}); register one first with drillsim::bitlaws::user::register (Rust) or drillsim.register_bit_law (Python)",
                if names.is_empty() { "none".to_string() } else { names.join(", ") }
            ),
        );
    }
}

/// The regenerative law's parameters (checked whichever law is in force: a value out of
/// range is a mistake either way). The ranges hold drag bits on rock: RGD's reference
/// values (ε = 60 MPa, ζ = 0.6, σ = 60 MPa, ℓ = 1.2 mm, μγ = 0.6, n = 4) lie well inside.
fn check_rgd(c: &mut Checker, p: &str, r: &super::Rock) {
    let blades = r.rgd_blades;
    if !(blades.is_finite() && blades.fract() == 0.0 && (1.0..=32.0).contains(&blades)) {
        c.fail(
            &format!("{p}.rgd_blades"),
            blades,
            "must be a whole number of blades in [1, 32]",
        );
    }
    c.range(
        &format!("{p}.rgd_intrinsic_energy_pa"),
        r.rgd_intrinsic_energy_pa,
        1e6,
        1e11,
    );
    c.range(
        &format!("{p}.rgd_cutting_ratio"),
        r.rgd_cutting_ratio,
        0.05,
        5.0,
    );
    c.range(
        &format!("{p}.rgd_contact_strength_pa"),
        r.rgd_contact_strength_pa,
        0.0,
        1e11,
    );
    c.range(
        &format!("{p}.rgd_wear_flat_length_m"),
        r.rgd_wear_flat_length_m,
        0.0,
        1.0,
    );
    c.range(
        &format!("{p}.rgd_friction_mu_gamma"),
        r.rgd_friction_mu_gamma,
        0.0,
        5.0,
    );
    // Below 1e3 N s/m the face's own rate, (k_c + n a ζ ε) / c_p, passes 10⁶ 1/s: the steps
    // shrink and the face's start–stop events multiply (measured at 1e3: 281 000 steps and
    // 17 700 events for 30 s). From 3e4 (the default) down the results agree within a few
    // per cent (docs/model.md).
    c.range(
        &format!("{p}.rgd_yield_damping_n_s_m"),
        r.rgd_yield_damping_n_s_m,
        1e3,
        1e9,
    );
}

/// The stick band at the operating WOB, ω_band = max(ω_stick, 4 (C_2 / (C_1 WOB))²)
/// (SPEC §4), must lie within the speeds a drillstring turns (up to
/// [`MAX_ROTARY_SPEED`]): a slipping bit meets the sliding law at the band's edge, and
/// C_1 = 1e-12 put that at 4.7·10⁶ rad/s, where the friction torque ran the bit away. (A
/// band wider than the set speed is fine: a slowly turned bit sticks and slips in it.)
fn check_stick_band(c: &mut Checker, p: &str, r: &super::Rock, operation: &super::Operation) {
    if r.stick_speed_rad_s.is_finite() && r.stick_speed_rad_s > MAX_ROTARY_SPEED {
        c.fail(
            &format!("{p}.stick_speed_rad_s"),
            r.stick_speed_rad_s,
            &format!("must be at most {MAX_ROTARY_SPEED} rad/s, the largest rotary speed: a slipping bit meets the sliding law at the stick band's edge"),
        );
    }
    let wob = operation.wob_n;
    let usable = |x: f64| x.is_finite() && x > 0.0;
    if !(usable(wob) && usable(r.rop_c1) && r.rop_c2.is_finite()) || wob <= r.threshold_force_n {
        return; // their own checks report them, or the bit does not cut
    }
    let ratio = r.rop_c2 / (r.rop_c1 * wob);
    let peak = 4.0 * ratio * ratio;
    if peak > MAX_ROTARY_SPEED {
        c.fail(
            &format!("{p}.rop_c1"),
            r.rop_c1,
            &format!(
                "with rop_c2 = {} at the WOB of {wob} N the cutting torque peaks at 4 (C2 / (C1 WOB))² = {peak:.3e} rad/s, and the stick band reaches that far, beyond the largest rotary speed ({MAX_ROTARY_SPEED} rad/s): the bit would slip at an absurd speed; C1 must be at least 2 |C2| / (WOB √{MAX_ROTARY_SPEED}) = {:.3e}",
                r.rop_c2,
                2.0 * r.rop_c2.abs() / (wob * MAX_ROTARY_SPEED.sqrt()),
            ),
        );
    }
}

/// A drive's own fields: each drive checks its section (`crate::drives`) through the
/// checker.
fn check_drive(c: &mut Checker, p: &str, drive: &DriveSpec) {
    drive.check(c, p);
}

/// What to use instead of an ideal speed source where the DC motor is needed.
fn speed_source_hint(d: &DriveSpec, strs: &'static str) -> &'static str {
    match d.name() {
        "strs" => strs,
        "recorded" => " (impose the recorded voltage instead: drive.imposes = \"voltage\")",
        _ => "",
    }
}

impl crate::drives::FieldCheck for Checker {
    fn fail(&mut self, field: &str, value: String, rule: &str) {
        Checker::fail(self, field, value, rule)
    }
    fn range(&mut self, field: &str, v: f64, lo: f64, hi: f64) {
        Checker::range(self, field, v, lo, hi)
    }
    fn non_negative(&mut self, field: &str, v: f64) {
        Checker::non_negative(self, field, v)
    }
    fn finite(&mut self, field: &str, v: f64) {
        Checker::finite(self, field, v)
    }
}

/// One measurement table: each channel's noise, rate and delay.
fn check_measurement(c: &mut Checker, p: &str, ms: &super::Measurement) {
    c.range(&format!("{p}.drive_rate_hz"), ms.drive_rate_hz, 0.0, 1e5);
    for (name, ch) in super::CHANNELS.iter().zip(ms.channels()) {
        c.non_negative(&format!("{p}.{name}.noise"), ch.noise);
        c.range(
            &format!("{p}.{name}.sample_rate_hz"),
            ch.sample_rate_hz,
            0.0,
            1e5,
        );
        c.range(&format!("{p}.{name}.delay_s"), ch.delay_s, 0.0, 10.0);
        if ch.delay_s > 0.0 && ch.sample_rate_hz <= 0.0 {
            c.fail(
                &format!("{p}.{name}.sample_rate_hz"),
                ch.sample_rate_hz,
                "must be > 0 when the channel has a delay (a delay applies to samples)",
            );
        }
        if ch.noise > 0.0 && ch.sample_rate_hz <= 0.0 && ms.drive_rate_hz <= 0.0 {
            c.fail(
                &format!("{p}.{name}.sample_rate_hz"),
                ch.sample_rate_hz,
                &format!("must be > 0 when the channel has noise, unless {p}.drive_rate_hz > 0 (noise is drawn once per sample)"),
            );
        }
    }
}

/// Every number of the scenario finite, also in a section that the run does not use (a
/// disabled observer, `initial.off_bottom_m` when starting on bottom): the specific checks
/// look at what is used, this one at everything, so no NaN or inf is ever accepted.
fn check_all_finite(c: &mut Checker, s: &Scenario) {
    fn walk(c: &mut Checker, v: &toml::Value, at: &str) {
        match v {
            toml::Value::Float(x) if !x.is_finite() => {
                let named = |p: &ScenarioError| matches!(p, ScenarioError::Invalid { field, .. } if field == at);
                if !c.0.iter().any(named) {
                    c.fail(at, echo(*x), "must be a finite number");
                }
            }
            toml::Value::Table(t) => {
                for (k, x) in t {
                    let path = if at.is_empty() {
                        k.clone()
                    } else {
                        format!("{at}.{k}")
                    };
                    walk(c, x, &path);
                }
            }
            toml::Value::Array(a) => {
                for (i, x) in a.iter().enumerate() {
                    walk(c, x, &format!("{at}[{i}]"));
                }
            }
            _ => {}
        }
    }
    if let Ok(tree) = toml::Value::try_from(s) {
        walk(c, &tree, "");
    }
}

/// The observer: surface channels only, and its tuning in range.
fn check_observer(c: &mut Checker, s: &Scenario) {
    let o = &s.observer;
    let observer_fed = |d: &DriveSpec| d.reads_observer();
    if !o.enabled
        && (observer_fed(&s.drive)
            || s.schedule
                .iter()
                .any(|e| e.drive.as_ref().is_some_and(observer_fed)))
    {
        c.fail(
            "drive.feedback",
            "observer",
            "needs the observer: set observer.enabled = true",
        );
    }
    // The ranges below hold whether or not the observer runs: a value out of range is a
    // mistake in the file either way, and would surprise once the observer is switched on.
    // The observer's bit model and fit are of one law: the one the run starts in.
    let law = s.rock.law.name();
    let other_law = s.rock.layer.iter().any(|l| {
        l.overrides
            .get("law")
            .and_then(|v| v.as_str())
            .is_some_and(|name| name != law)
    });
    if o.enabled && other_law {
        c.fail(
            "observer.enabled",
            true,
            &format!("the observer's bit model and parameter fit are of one law (rock.law = \"{law}\"); a layer changes it: run without the observer, or keep the law"),
        );
    }
    // The fit's names against the law in force.
    match crate::bitlaws::FitSet::of_scenario(s.rock.law.fit_parameters(), &o.fit_parameters) {
        Err(rule) => c.fail(
            "observer.fit_parameters",
            format!("{:?}", o.fit_parameters),
            &rule,
        ),
        Ok(fit) if !o.initial_values.is_empty() && o.initial_values.len() != fit.len => c.fail(
            "observer.initial_values",
            format!("{:?}", o.initial_values),
            &format!(
                "{} values for the {} fitted parameters: give one per name of observer.fit_parameters, or none",
                o.initial_values.len(),
                fit.len
            ),
        ),
        Ok(fit) => check_start_values(c, s, &fit),
    }
    for (k, v) in o.initial_values.iter().enumerate() {
        c.range(&format!("observer.initial_values[{k}]"), *v, 0.0, 1e12);
    }
    c.range("observer.initial_scale", o.initial_scale, 0.01, 100.0);
    if o.enabled && !s.drive.uses_motor() {
        c.fail(
            "observer.enabled",
            true,
            &format!(
                "the observer models the DC motor; drive.kind = \"{}\" has none{}",
                s.drive.name(),
                speed_source_hint(&s.drive, " (use \"strs-motor\")")
            ),
        );
    }
    c.range("observer.rate_hz", o.rate_hz, 1.0, 1e4);
    check_measurement(c, "observer.measurement", &o.measurement);
    for (k, name) in o.inputs.iter().enumerate() {
        if !super::SURFACE_CHANNELS.contains(&name.as_str()) {
            let why = if name == "bit_speed" || name == "bit_angle" {
                "is a downhole channel: the observer exists to do without them and reads surface channels only"
            } else {
                "is not a channel"
            };
            c.fail(
                &format!("observer.inputs[{k}]"),
                name,
                &format!(
                    "{why}; the surface channels are {}",
                    super::SURFACE_CHANNELS.join(", ")
                ),
            );
        }
    }
    for need in ["table_speed", "current"] {
        if !o.inputs.iter().any(|i| i == need) {
            c.fail(
                "observer.inputs",
                format!("{:?}", o.inputs),
                &format!("must include \"{need}\": the torsional observer reads it"),
            );
        }
    }
    c.segments("observer.pipe_segments", o.pipe_segments);
    c.segments("observer.collar_segments", o.collar_segments);
    if o.pipe_segments > 100 || o.collar_segments > 100 {
        c.fail(
            "observer.pipe_segments",
            o.pipe_segments.max(o.collar_segments),
            "the observer's model takes at most 100 segments a section",
        );
    }
    c.range("observer.inertia_scale", o.inertia_scale, 0.2, 5.0);
    c.range("observer.stiffness_scale", o.stiffness_scale, 0.2, 5.0);
    if o.tob_rate_n_m_s != 0.0 {
        c.range("observer.tob_rate_n_m_s", o.tob_rate_n_m_s, 1e-3, 1e12);
    }
    c.range(
        "observer.surface_acceleration_m_s2",
        o.surface_acceleration_m_s2,
        1e-6,
        1e3,
    );
    c.range(
        "observer.initial_friction_mu0",
        o.initial_friction_mu0,
        0.0,
        MAX_MU0,
    );
    c.range(
        "observer.initial_friction_alpha",
        o.initial_friction_alpha,
        0.0,
        MAX_ALPHA,
    );
    c.range("observer.memory_s", o.memory_s, 0.1, 1e5);
    c.range(
        "observer.lagged_smoothing_s",
        o.lagged_smoothing_s,
        0.0,
        1.0,
    );
    c.range(
        "observer.lagged_rate_window_s",
        o.lagged_rate_window_s,
        0.0,
        2.0,
    );
    c.range(
        "observer.bounce_lagged_wob_fraction",
        o.bounce_lagged_wob_fraction,
        0.0,
        1.0,
    );
    c.range(
        "observer.stick_speed_rad_s",
        o.stick_speed_rad_s,
        1e-3,
        100.0,
    );
    c.range(
        "observer.bounce_wob_fraction",
        o.bounce_wob_fraction,
        0.0,
        1.0,
    );
}

/// The operation over time: drive limits, the autodriller, the schedule and the layers.
fn check_operations(c: &mut Checker, s: &Scenario) {
    let mo = &s.motor;
    c.non_negative("motor.current_limit_a", mo.current_limit_a);
    c.non_negative("motor.voltage_limit_v", mo.voltage_limit_v);
    c.positive("motor.limit_loop_rad_s", mo.limit_loop_rad_s);
    let ideal_strs = !s.drive.uses_motor();
    for (field, v) in [
        ("motor.current_limit_a", mo.current_limit_a),
        ("motor.voltage_limit_v", mo.voltage_limit_v),
    ] {
        if ideal_strs && v > 0.0 {
            c.fail(
                field,
                v,
                &format!(
                    "applies to drives through the DC motor; drive.kind = \"{}\" is an ideal source (of speed, or of torque), not the motor{}",
                    s.drive.name(),
                    speed_source_hint(&s.drive, " (use \"strs-motor\" for STRS with limits)")
                ),
            );
        }
    }
    let a = &s.autodriller;
    c.non_negative("autodriller.wob_n", a.wob_n);
    c.non_negative("autodriller.rop_m_h", a.rop_m_h);
    c.range(
        "autodriller.max_hook_speed_m_s",
        a.max_hook_speed_m_s,
        1e-6,
        2.0,
    );
    c.range("autodriller.response_time_s", a.response_time_s, 0.1, 1e4);
    c.range("autodriller.integral_time_s", a.integral_time_s, 0.0, 1e5);

    // Schedule: in order of time, none in the past, each set point's ramps apart.
    let duration = s.simulation.duration_s;
    let mut last_at = 0.0;
    // End of the last ramp of each set point: rotary speed, hook (WOB, hook speed, hook
    // mode), mud flow.
    let mut busy = [(0.0, usize::MAX); 3];
    // The drive in force at each entry: a speed set point means nothing to one without.
    let mut in_force = &s.drive;
    for (k, e) in s.schedule.iter().enumerate() {
        let f = |name: &str| format!("schedule[{k}].{name}");
        if !(e.at_s.is_finite() && e.at_s >= 0.0) {
            c.fail(
                &f("at_s"),
                e.at_s,
                "must be a finite time >= 0 (an entry cannot lie before the start)",
            );
            continue;
        }
        if e.at_s < last_at {
            c.fail(
                &f("at_s"),
                e.at_s,
                &format!(
                    "entries must be in order of time: the entry before starts at {last_at} s"
                ),
            );
        }
        last_at = e.at_s;
        if !(e.ramp_s.is_finite() && e.ramp_s >= 0.0 && e.ramp_s <= duration.max(1.0) * 10.0) {
            c.fail(&f("ramp_s"), e.ramp_s, "must be a finite duration >= 0");
        }
        let touches = [
            e.rotary_speed_rad_s.is_some(),
            e.wob_n.is_some() || e.hook_speed_m_s.is_some() || e.hook.is_some(),
            e.mud_flow_m3_s.is_some(),
        ];
        if !touches.iter().any(|&b| b) && e.drive.is_none() {
            c.fail(
                &format!("schedule[{k}]"),
                e.at_s,
                "changes nothing: give rotary_speed_rad_s, wob_n, hook_speed_m_s, hook, mud_flow_m3_s or drive",
            );
        }
        let names = [
            "rotary_speed_rad_s",
            "wob_n / hook_speed_m_s / hook",
            "mud_flow_m3_s",
        ];
        for (j, &t) in touches.iter().enumerate() {
            if !t {
                continue;
            }
            let (end, by) = busy[j];
            if e.at_s < end - 1e-12 {
                c.fail(
                    &f("at_s"),
                    e.at_s,
                    &format!(
                        "starts while the ramp of schedule[{by}] ({}) runs until {end} s",
                        names[j]
                    ),
                );
            }
            busy[j] = (e.at_s + e.ramp_s, k);
        }
        if let Some(w) = e.rotary_speed_rad_s {
            if !(w.is_finite() && w > 0.0 && w <= MAX_ROTARY_SPEED) {
                c.fail(
                    &f("rotary_speed_rad_s"),
                    w,
                    &format!("must lie in (0, {MAX_ROTARY_SPEED}]"),
                );
            }
        }
        if let Some(w) = e.wob_n {
            if !(w.is_finite() && (0.0..=5e6).contains(&w)) {
                c.fail(&f("wob_n"), w, "must lie in [0, 5e6]");
            }
        }
        if let Some(v) = e.hook_speed_m_s {
            if !(v.is_finite() && v.abs() <= 2.0) {
                c.fail(
                    &f("hook_speed_m_s"),
                    v,
                    "must lie in [-2, 2] (m/s, positive down)",
                );
            }
            if e.wob_n.is_some() || e.hook.is_some() {
                c.fail(
                    &f("hook_speed_m_s"),
                    v,
                    "frees the hook and cannot be combined with wob_n or hook in the same entry",
                );
            }
        }
        if let Some(q) = e.mud_flow_m3_s {
            if !(q.is_finite() && (0.0..=1.0).contains(&q)) {
                c.fail(&f("mud_flow_m3_s"), q, "must lie in [0, 1] (m³/s)");
            }
        }
        if let Some(d) = &e.drive {
            check_drive(c, &f("drive"), d);
            if duration.is_finite() && duration > 0.0 {
                d.check_run(
                    c,
                    &f("drive"),
                    &crate::drives::RunSpan {
                        from_s: e.at_s,
                        to_s: duration,
                        start_speed_rad_s: None,
                        start_field: "",
                        drive_rate_hz: s.measurement.drive_rate_hz,
                    },
                );
            }
            if !d.uses_motor() || ideal_strs {
                c.fail(
                    &f("drive.kind"),
                    d.name(),
                    &format!("a drive switch goes between drives through the DC motor ({}); an ideal source (\"strs\", \"recorded\" imposing the table speed or the surface torque) is another plant, use \"strs-motor\" for STRS", crate::drives::DriveSpec::motor_kinds()),
                );
            }
            in_force = d;
        }
        if let Some(w) = e.rotary_speed_rad_s {
            if !in_force.has_set_point() {
                c.fail(
                    &f("rotary_speed_rad_s"),
                    w,
                    &format!(
                        "changes nothing: the {} drive in force imposes its record, not a speed set point",
                        in_force.name()
                    ),
                );
            }
        }
    }

    // Layers: all by depth below the start, or all by time, in order.
    let mut last = f64::NEG_INFINITY;
    let by_depth = s.rock.layer.first().map(|l| l.top_m.is_some());
    for (k, l) in s.rock.layer.iter().enumerate() {
        let f = |name: &str| format!("rock.layer[{k}].{name}");
        let (field, v) = match (l.top_m, l.at_s) {
            (Some(_), Some(_)) | (None, None) => {
                c.fail(
                    &format!("rock.layer[{k}]"),
                    "",
                    "needs exactly one of top_m (a hole depth) and at_s (a time)",
                );
                continue;
            }
            (Some(d), None) => ("top_m", d),
            (None, Some(t)) => ("at_s", t),
        };
        if by_depth != Some(field == "top_m") {
            c.fail(
                &f(field),
                v,
                "all layers start by depth (top_m) or all by time (at_s)",
            );
            continue;
        }
        if field == "top_m" && !(v.is_finite() && v > s.string.depth_m) {
            c.fail(
                &f("top_m"),
                v,
                &format!("must lie below the start depth string.depth_m = {} m (the hole bottom at the start)", s.string.depth_m),
            );
        }
        if field == "at_s" && !(v.is_finite() && v >= 0.0) {
            c.fail(&f("at_s"), v, "must be a finite time >= 0");
        }
        if v <= last {
            c.fail(
                &f(field),
                v,
                &format!("layers must be in order, each below the one before ({last})"),
            );
        }
        last = v;
        match s.layer_rock(k) {
            Ok(rock) => check_rock(c, &format!("rock.layer[{k}]"), &rock, &s.operation),
            Err(e) => c.0.push(e),
        }
    }
}

/// The string: the kelly, the depth, and either the shorthand's pipe and collars or the
/// listed sections.
fn check_string(c: &mut Checker, s: &Scenario) {
    let st = &s.string;
    c.range("string.kelly.length_m", st.kelly.length_m, 1e-3, 100.0);
    if !st.is_listed() {
        c.positive("string.collar.length_m", st.collar.length_m);
    }
    c.positive("string.depth_m", st.depth_m);
    if st.depth_m.is_finite() && st.depth_m > MAX_DEPTH_M {
        c.fail(
            "string.depth_m",
            st.depth_m,
            &format!("must be at most {MAX_DEPTH_M} m (the deepest wells are about 12 km)"),
        );
    }
    if st.is_listed() {
        check_listed_sections(c, s);
    } else if st.depth_m.is_finite()
        && st.collar.length_m.is_finite()
        && st.depth_m <= st.collar.length_m
    {
        c.fail(
            "string.depth_m",
            st.depth_m,
            &format!(
                "must exceed string.collar.length_m ({}): the pipe length is depth − collar length",
                st.collar.length_m
            ),
        );
    }
    let sections = st.sections(&s.material);
    for sec in &sections {
        c.tube(&sec.field, sec.outer_diameter_m, sec.inner_diameter_m);
    }
    check_mud_speeds(c, s);
    // The listed sections follow the kelly in the resolved list, in their order (none for
    // the shorthand).
    let given = std::iter::once(None)
        .chain(st.section.iter().map(Some))
        .chain(std::iter::repeat(None));
    for (sec, listed) in sections.iter().zip(given) {
        match listed.and_then(|k| k.segment_length_m.filter(|_| k.segments.is_none())) {
            // A count from the target length names that field.
            Some(dx) => {
                let n = sec.segments;
                if !(1..=2000).contains(&n) {
                    c.fail(
                        &format!("{}.segment_length_m", sec.field),
                        echo(dx),
                        &format!(
                            "makes {n} segments of the section's {} m: at most 2000",
                            sec.length_m
                        ),
                    );
                }
            }
            None => c.segments(&format!("{}.segments", sec.field), sec.segments),
        }
    }
    let dw = s.well.wellbore_diameter_m;
    c.range("well.wellbore_diameter_m", dw, 1e-3, 2.0);
    for sec in sections.iter().filter(|k| k.kind.in_hole()) {
        let (field, od) = if sec.contact_diameter_m != sec.outer_diameter_m {
            ("tool_joint_diameter_m", sec.contact_diameter_m)
        } else {
            ("outer_diameter_m", sec.outer_diameter_m)
        };
        if od.is_finite() && dw.is_finite() && od >= dw {
            c.fail(
                &format!("{}.{field}", sec.field),
                od,
                &format!(
                    "must be less than well.wellbore_diameter_m ({dw}): the annulus must be open"
                ),
            );
        }
    }
}

/// `[[string.section]]`: names, kinds in order, lengths that add up to the depth, materials
/// and segmenting.
fn check_listed_sections(c: &mut Checker, s: &Scenario) {
    let st = &s.string;
    let defaults = super::StringSpec::default();
    if st.pipe != defaults.pipe || st.collar != defaults.collar {
        c.fail(
            "string.section",
            format!("{} sections", st.section.len()),
            "replaces [string.pipe] and [string.collar]: describe the pipe and collars as sections of the list, or remove the list (a preset that sets string.pipe or string.collar applies to the shorthand only)",
        );
    }
    let mut seen_collar: Option<usize> = None;
    let mut without_length = vec![];
    for (k, sec) in st.section.iter().enumerate() {
        let f = |name: &str| format!("string.section[{k}].{name}");
        if sec.name.trim().is_empty() {
            c.fail(
                &f("name"),
                "\"\"",
                "must name the section (a word such as \"hwdp\" or \"jar\")",
            );
        } else if let Some(j) = st.section[..k].iter().position(|o| o.name == sec.name) {
            c.fail(
                &f("name"),
                &sec.name,
                &format!("must be unique: string.section[{j}] has the same name"),
            );
        }
        match sec.kind {
            super::SectionKind::Kelly => c.fail(
                &f("kind"),
                "kelly",
                "must be \"pipe\" or \"collar\": the kelly is [string.kelly], above the rotary table",
            ),
            super::SectionKind::Collar => {
                seen_collar.get_or_insert(k);
            }
            super::SectionKind::Pipe => {
                if let Some(j) = seen_collar {
                    c.fail(
                        &f("kind"),
                        "pipe",
                        &format!("must lie above every collar section (string.section[{j}] is a collar): the pipe sections come first, the BHA below them"),
                    );
                }
            }
        }
        match sec.length_m {
            Some(l) => c.range(&f("length_m"), l, 1e-3, MAX_DEPTH_M),
            None => without_length.push(k),
        }
        if let Some(tj) = sec.tool_joint_diameter_m {
            let od = sec.outer_diameter_m;
            if !(tj.is_finite() && tj >= od && tj <= MAX_DIAMETER_M) {
                c.fail(
                    &f("tool_joint_diameter_m"),
                    echo(tj),
                    &format!("must lie in [outer_diameter_m = {od}, {MAX_DIAMETER_M}] m"),
                );
            }
        }
        let (e, g, rho) = sec.moduli(&s.material);
        for (name, v, lo, hi) in [
            ("youngs_modulus_pa", e, 1e8, 1e12),
            ("shear_modulus_pa", g, 1e8, 1e12),
            ("density_kg_m3", rho, 100.0, 3e4),
        ] {
            match v {
                Some(v) => c.range(&f(name), v, lo, hi),
                None => c.fail(
                    &f(name),
                    "(none)",
                    "is needed: material = \"custom\" takes E, G and ρ from the section (youngs_modulus_pa, shear_modulus_pa, density_kg_m3)",
                ),
            }
        }
        match (sec.segments, sec.segment_length_m) {
            (Some(_), Some(dx)) => c.fail(
                &f("segment_length_m"),
                echo(dx),
                "give segments or segment_length_m, not both",
            ),
            (None, Some(dx)) => c.range(&f("segment_length_m"), dx, 1e-3, MAX_DEPTH_M),
            _ => {}
        }
    }
    if !st
        .section
        .iter()
        .any(|k| k.kind == super::SectionKind::Pipe)
    {
        c.fail(
            "string.section",
            format!("{} sections", st.section.len()),
            "must hold at least one section of kind \"pipe\": the line between the surface and the BHA",
        );
    }
    let given: f64 = st.section.iter().filter_map(|k| k.length_m).sum();
    let depth = st.depth_m;
    if !(given.is_finite() && depth.is_finite()) {
        return;
    }
    match without_length[..] {
        [] => {
            if (given - depth).abs() > 1e-3 {
                c.fail(
                    "string.depth_m",
                    depth,
                    &format!("must equal the listed sections' total length ({given} m): give every section but one a length (that one fills the string to the depth), or make the lengths add up to the depth"),
                );
            }
        }
        [k] => {
            if depth - given <= 0.0 {
                c.fail(
                    &format!("string.section[{k}].length_m"),
                    "(none)",
                    &format!("fills the string to string.depth_m = {depth} m, but the other sections already take {given} m: shorten them or deepen the string"),
                );
            }
        }
        [first, second, ..] => c.fail(
            &format!("string.section[{second}].length_m"),
            "(none)",
            &format!("is needed: only one section may leave out its length (string.section[{first}] does; it fills the string to the depth)"),
        ),
    }
}

/// The well path (it must reach the bit), the hole sections and the wall friction.
/// Returns the well path when it is one (read once: a survey file is read here).
fn check_well(c: &mut Checker, s: &Scenario) -> Option<crate::well::WellPath> {
    let w = &s.well;
    let factor = |c: &mut Checker, field: &str, mu: f64, stat: Option<f64>| {
        c.range(&format!("{field}friction_factor"), mu, 0.0, 1.0);
        if let Some(ms) = stat {
            c.range(&format!("{field}static_friction_factor"), ms, 0.0, 1.0);
            if ms.is_finite() && mu.is_finite() && ms < mu {
                c.fail(
                    &format!("{field}static_friction_factor"),
                    echo(ms),
                    &format!("must be at least {field}friction_factor ({mu}): breaking free takes at least the sliding friction"),
                );
            }
        }
    };
    factor(c, "well.", w.friction_factor, w.static_friction_factor);
    c.range(
        "well.stribeck_velocity_m_s",
        w.stribeck_velocity_m_s,
        1e-4,
        10.0,
    );
    c.range(
        "well.friction_regularisation_m_s",
        w.friction_regularisation_m_s,
        1e-6,
        0.1,
    );
    if w.friction_regularisation_m_s > w.stribeck_velocity_m_s {
        c.fail(
            "well.friction_regularisation_m_s",
            echo(w.friction_regularisation_m_s),
            &format!("must be below well.stribeck_velocity_m_s ({}): the friction must reach its static value before it falls to the dynamic one", w.stribeck_velocity_m_s),
        );
    }
    let path = match w.path() {
        Ok(path) => {
            if let Err(e) = path.check_reaches(s.string.depth_m) {
                let field = if w.survey_file.is_some() {
                    "well.survey_file"
                } else {
                    "well.survey"
                };
                c.fail(
                    field,
                    format!("{} stations", path.stations().len()),
                    &e.to_string(),
                );
            }
            Some(path)
        }
        Err(e) => {
            c.0.push(e);
            None
        }
    };
    // Hole sections in order, each wider than the string inside it.
    let sections = s.string.sections(&s.material);
    let mut top = 0.0;
    for (k, h) in w.hole.iter().enumerate() {
        let f = format!("well.hole[{k}].");
        factor(c, &f, h.friction_factor, h.static_friction_factor);
        c.range(&format!("{f}diameter_m"), h.diameter_m, 1e-3, 2.0);
        if !(h.bottom_md_m.is_finite() && h.bottom_md_m > top) {
            c.fail(
                &format!("{f}bottom_md_m"),
                echo(h.bottom_md_m),
                &format!("must be deeper than the section above ({top} m): hole sections are listed from the top down"),
            );
        }
        let mut md = 0.0;
        for sec in sections.iter().filter(|g| g.kind.in_hole()) {
            let inside = md < h.bottom_md_m && md + sec.length_m > top;
            if inside && sec.contact_diameter_m >= h.diameter_m {
                c.fail(
                    &format!("{f}diameter_m"),
                    h.diameter_m,
                    &format!("must exceed the diameter of {} ({} m) that runs inside it: the annulus must be open", sec.field, sec.contact_diameter_m),
                );
            }
            md += sec.length_m;
        }
        top = h.bottom_md_m.max(top);
    }
    path
}

/// Checks every field of `s`; returns the first problem found.
pub fn validate(s: &Scenario) -> Result<(), ScenarioError> {
    let mut problems = check(s).0;
    match problems.len() {
        0 => Ok(()),
        1 => Err(problems.remove(0)),
        _ => Err(ScenarioError::Problems(problems)),
    }
}

/// The allowed range of each field the validation checks by a range or a sign (`[0, 10]`,
/// `> 0`, `>= 0`, `1 to 2000, whole`), as it checks them for `s` (a rule may depend on the
/// scenario: a drive's fields appear with that drive). Other rules (a relation between
/// fields, a choice of names) are checked too but not listed: the validation's message
/// says them.
pub fn field_rules(s: &Scenario) -> Vec<(String, String)> {
    check(s).1
}

fn check(s: &Scenario) -> Checker {
    let mut c = Checker(vec![], vec![]);
    check_string(&mut c, s);
    check_record(&mut c, &s.record);
    c.range("well.gravity_m_s2", s.well.gravity_m_s2, 0.1, 30.0);
    let path = check_well(&mut c, s);
    c.range(
        "material.youngs_modulus_pa",
        s.material.youngs_modulus_pa,
        1e8,
        1e12,
    );
    c.range(
        "material.shear_modulus_pa",
        s.material.shear_modulus_pa,
        1e8,
        1e12,
    );
    c.range(
        "material.density_kg_m3",
        s.material.density_kg_m3,
        100.0,
        3e4,
    );
    c.range(
        "material.damping_ratio",
        s.material.damping_ratio,
        0.0,
        10.0,
    );
    c.range(
        "rig.derrick_stiffness_n_m",
        s.rig.derrick_stiffness_n_m,
        1.0,
        1e12,
    );
    c.range("rig.swivel_mass_kg", s.rig.swivel_mass_kg, 0.0, 1e6);
    c.range("bit.diameter_m", s.bit.diameter_m, 1e-3, MAX_DIAMETER_M);
    c.range("bit.mass_kg", s.bit.mass_kg, 1e-3, 1e5);
    // 0 stands for ½ m r². A given one may be far below a real bit's (1e-6 kg m² makes the
    // free end of the uniform-rod check in tests/modes.rs), but below about 1e-12 the bit's
    // torsional mode collapses any step (measured: 1e-11 runs, 1e-13 does not).
    let jb = s.bit.polar_inertia_kg_m2;
    if jb != 0.0 && !(jb.is_finite() && (1e-9..=1e4).contains(&jb)) {
        c.fail(
            "bit.polar_inertia_kg_m2",
            echo(jb),
            "must be 0 (= 1/2 m r^2) or lie in [1e-9, 10000] kg m^2",
        );
    }
    c.range("bit.mud_torque_n_m_s", s.bit.mud_torque_n_m_s, 0.0, 1e6);
    check_rock(&mut c, "rock", &s.rock, &s.operation);
    let m = &s.mud;
    c.non_negative("mud.density_kg_m3", m.density_kg_m3);
    if m.density_kg_m3.is_finite()
        && s.material.density_kg_m3.is_finite()
        && m.density_kg_m3 >= s.material.density_kg_m3
    {
        c.fail(
            "mud.density_kg_m3",
            m.density_kg_m3,
            "must be less than material.density_kg_m3 (the string would float)",
        );
    }
    c.range("mud.flow_mean_m3_s", m.flow_mean_m3_s, 0.0, 1.0);
    c.range("mud.flow_amplitude_m3_s", m.flow_amplitude_m3_s, 0.0, 1.0);
    c.range("mud.flow_frequency_rad_s", m.flow_frequency_rad_s, 0.0, 1e4);
    c.range("mud.viscosity_pa_s", m.viscosity_pa_s, 0.0, 10.0);
    c.range(
        "mud.friction_factor_annulus",
        m.friction_factor_annulus,
        0.0,
        1.0,
    );
    c.range("mud.friction_factor_bore", m.friction_factor_bore, 0.0, 1.0);
    let mo = &s.motor;
    c.range("motor.inductance_h", mo.inductance_h, 1e-6, 10.0);
    c.range("motor.resistance_ohm", mo.resistance_ohm, 0.0, 100.0);
    c.range(
        "motor.torque_constant_n_m_a",
        mo.torque_constant_n_m_a,
        1e-3,
        1e3,
    );
    c.range("motor.gear_ratio", mo.gear_ratio, 1e-2, 100.0);
    c.range(
        "motor.rotor_inertia_kg_m2",
        mo.rotor_inertia_kg_m2,
        0.0,
        1e5,
    );
    c.range(
        "motor.table_inertia_kg_m2",
        mo.table_inertia_kg_m2,
        1e-9,
        1e6,
    );
    c.range(
        "motor.table_damping_n_m_s",
        mo.table_damping_n_m_s,
        0.0,
        1e7,
    );
    let w = s.operation.rotary_speed_rad_s;
    if !(w.is_finite() && w > 0.0 && w <= MAX_ROTARY_SPEED) {
        c.fail(
            "operation.rotary_speed_rad_s",
            w,
            &format!("must lie in (0, {MAX_ROTARY_SPEED}]: steady drilling needs a positive rotary speed"),
        );
    }
    c.positive("operation.wob_n", s.operation.wob_n);
    if let Some(weight) = hanging_weight(s, path.as_ref()) {
        let wob = s.operation.wob_n;
        if wob.is_finite() && wob >= weight {
            c.fail(
                "operation.wob_n",
                wob,
                &format!(
                    "must be less than the weight of the string below the hook ({:.0} N, buoyed, its axial part in an inclined well): the hook would have to push the string down",
                    weight
                ),
            );
        }
        for (k, e) in s.schedule.iter().enumerate() {
            if let Some(w) = e.wob_n.filter(|w| w.is_finite() && *w >= weight) {
                c.fail(
                    &format!("schedule[{k}].wob_n"),
                    w,
                    &format!("must be less than the weight of the string below the hook ({weight:.0} N, buoyed)"),
                );
            }
        }
    }
    check_drive(&mut c, "drive", &s.drive);
    check_measurement(&mut c, "measurement", &s.measurement);
    c.non_negative("initial.ramp_s", s.initial.ramp_s);
    if s.initial.state == super::InitialKind::OffBottom {
        c.range("initial.off_bottom_m", s.initial.off_bottom_m, 1e-3, 100.0);
    }
    check_operations(&mut c, s);
    check_observer(&mut c, s);
    let sim = &s.simulation;
    c.positive("simulation.duration_s", sim.duration_s);
    c.positive("simulation.output_interval_s", sim.output_interval_s);
    c.range("simulation.rtol", sim.rtol, 1e-12, 1e-2);
    c.range("simulation.atol", sim.atol, 1e-14, 1e-1);
    if let Some(h) = sim.max_step_s {
        c.positive("simulation.max_step_s", h);
    }
    // The largest default (5 ms) bounds the step count from below for any method.
    let max_step = sim.max_step_s.unwrap_or(5e-3);
    c.positive("simulation.metrics_window_s", sim.metrics_window_s);
    if sim.output_interval_s.is_finite()
        && sim.output_interval_s > 0.0
        && sim.duration_s.is_finite()
        && sim.duration_s / sim.output_interval_s > 2e7
    {
        c.fail(
            "simulation.output_interval_s",
            sim.output_interval_s,
            "gives more than 2e7 output rows; use a longer interval",
        );
    }
    if max_step > 0.0 && sim.duration_s / max_step > MAX_STEPS {
        c.fail(
            if sim.max_step_s.is_some() {
                "simulation.max_step_s"
            } else {
                "simulation.duration_s"
            },
            if sim.max_step_s.is_some() {
                max_step
            } else {
                sim.duration_s
            },
            &format!(
                "makes the run take at least {:.1e} steps (simulation.duration_s / max_step_s), beyond the limit of {MAX_STEPS:e}: raise max_step_s or shorten the run",
                sim.duration_s / max_step
            ),
        );
    }
    if sim.output_interval_s.is_finite()
        && sim.metrics_window_s.is_finite()
        && sim.output_interval_s > 0.0
        && sim.output_interval_s * 10.0 > sim.metrics_window_s
    {
        c.fail(
            "simulation.output_interval_s",
            sim.output_interval_s,
            &format!(
                "must be at most a tenth of simulation.metrics_window_s ({}): the metrics sample the output rows in the window",
                short(sim.metrics_window_s)
            ),
        );
    }
    if sim.metrics_window_s.is_finite()
        && sim.duration_s.is_finite()
        && sim.metrics_window_s > sim.duration_s
    {
        c.fail(
            "simulation.metrics_window_s",
            sim.metrics_window_s,
            &format!(
                "is longer than the run (simulation.duration_s = {}): the metrics are taken over the last metrics_window_s of it",
                short(sim.duration_s)
            ),
        );
    }
    // The drive's checks that depend on the run (a record must span it), once the run's
    // length is known to be a duration.
    if sim.duration_s.is_finite() && sim.duration_s > 0.0 {
        let steady = s.initial.state == super::InitialKind::Steady;
        s.drive.check_run(
            &mut c,
            "drive",
            &crate::drives::RunSpan {
                from_s: 0.0,
                to_s: sim.duration_s,
                start_speed_rad_s: Some(if steady {
                    s.operation.rotary_speed_rad_s
                } else {
                    0.0
                }),
                start_field: if steady {
                    "operation.rotary_speed_rad_s"
                } else {
                    "initial.state"
                },
                drive_rate_hz: s.measurement.drive_rate_hz,
            },
        );
    }
    if let Some(w) = &s.operation.wob_record {
        let duration =
            (sim.duration_s.is_finite() && sim.duration_s > 0.0).then_some(sim.duration_s);
        for (field, value, rule) in w.check(duration, s.operation.wob_n) {
            c.fail(&field, value, &rule);
        }
        if s.autodriller.enabled {
            c.fail(
                "autodriller.enabled",
                true,
                "must be false with [operation.wob_record]: the record moves the hook, the autodriller would too",
            );
        }
        if s.initial.state == super::InitialKind::OffBottom {
            c.fail(
                "initial.state",
                "off-bottom",
                "must start on bottom (\"steady\" or \"static\") with [operation.wob_record]: the record's WOB is imposed from operation.wob_n at simulation time 0",
            );
        }
    }
    check_all_finite(&mut c, s);
    c
}

/// `[record]`: each mapping entry reads (a channel, a unit of its quantity), and no channel
/// is mapped twice. The file is opened by the command that reads it, which names it.
fn check_record(c: &mut Checker, r: &super::RecordSpec) {
    // A channel at most once each, and the time.
    let most = crate::record::RecordChannel::ALL.len() + 1;
    if r.map.len() > most {
        c.fail(
            "record.map",
            format!("{} entries", r.map.len()),
            &format!("at most {most} entries: one per channel and the time"),
        );
        return;
    }
    let mut mapping = crate::record::Mapping::default();
    for (k, entry) in r.map.iter().enumerate() {
        if let Err(e) = mapping.add(entry) {
            c.fail(&format!("record.map[{k}]"), entry, &e.message);
        }
    }
}

/// The observer's start value of each fitted parameter (given, or the `[rock]` value times
/// `initial_scale`) inside the range its fit projects onto: the start law also sets the
/// stick capacity and sliding torque the observer runs on before its first fit.
fn check_start_values(c: &mut Checker, s: &Scenario, fit: &crate::bitlaws::FitSet) {
    let o = &s.observer;
    let parameters = s.rock.law.fit_parameters();
    let rock = toml::Value::try_from(&s.rock).ok();
    for (k, &i) in fit.indices().iter().enumerate() {
        let p = &parameters[i];
        let (lo, hi) = p.range;
        let rule = format!(
            "must be within {lo} to {hi} (the fit's range of {})",
            p.name
        );
        match o.initial_values.get(k) {
            Some(&v) if v > 0.0 && !(lo..=hi).contains(&v) => {
                c.fail(&format!("observer.initial_values[{k}]"), v, &rule);
            }
            Some(&v) if v > 0.0 => {}
            _ if o.initial_scale != 1.0 => {
                let value = p
                    .name
                    .strip_prefix("rock.")
                    .and_then(|f| rock.as_ref()?.get(f)?.as_float());
                if let Some(v) = value.map(|v| v * o.initial_scale) {
                    if v.is_finite() && !(lo..=hi).contains(&v) {
                        c.fail(
                            "observer.initial_scale",
                            o.initial_scale,
                            &format!("gives {} = {v}, which {rule}", p.name),
                        );
                    }
                }
            }
            _ => {}
        }
    }
}
