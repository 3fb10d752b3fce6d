//! Along-string wall friction in a deviated well against independent results: the
//! closed forms of a straight inclined hole, the static soft-string integration
//! (`well::soft_string`, a second derivation of the same physics) in a curved well as the
//! segments are refined, and the vertical well, which must stay the paper's model.

use drillsim::model::Drillstring;
use drillsim::scenario::Scenario;
use drillsim::well::soft_string::{soft_string, Operation, StringElement};
use drillsim::well::Station;
use std::f64::consts::PI;

const G: f64 = 9.81;

fn station(md: f64, inc: f64) -> Station {
    Station::new(md, inc, 0.0)
}

/// No mud drag or mud torque, so the string's torque is the bit's and the wall's alone.
fn quiet(mut s: Scenario) -> Scenario {
    s.mud.flow_mean_m3_s = 0.0;
    s.mud.flow_amplitude_m3_s = 0.0;
    s.mud.viscosity_pa_s = 0.0;
    s.bit.mud_torque_n_m_s = 0.0;
    s
}

fn j_well() -> Scenario {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/j-well.toml");
    Scenario::from_file(std::path::Path::new(path)).unwrap()
}

/// (surface torque, hook load, TOB) of the steady initial state.
fn steady(s: &Scenario) -> (f64, f64, f64) {
    let m = Drillstring::new(s).unwrap();
    let init = m.initial_state().unwrap();
    let spring = m
        .plan()
        .state_index(m.handles().torsional_spring[0])
        .unwrap();
    let torque = m.segments()[0].torsional_stiffness_n_m_rad * init.x[spring];
    let hook = s.rig.derrick_stiffness_n_m * init.x[m.idx().derrick];
    (torque, hook, init.steady.tob_n_m)
}

#[test]
fn a_vertical_well_has_no_wall_elements() {
    for s in [Scenario::default(), {
        let mut s = Scenario::default();
        s.well.survey = vec![station(0.0, 0.0), station(5000.0, 0.0)];
        s
    }] {
        let m = Drillstring::new(&s).unwrap();
        let wall = m
            .graph()
            .elements
            .iter()
            .filter(|e| e.name.starts_with("wall friction"))
            .count();
        assert_eq!(wall, 0);
    }
}

/// A hole inclined at θ from the surface: each segment presses w dx sin θ on the low
/// side, so the rotating string's wall torque is μ r_c w L sin θ per section and the
/// hook carries only w L cos θ: exact at any segmenting.
#[test]
fn a_straight_inclined_hole_gives_the_closed_forms() {
    for theta in [30.0_f64, 60.0] {
        let mut s = quiet(Scenario::default());
        s.well.survey = vec![station(0.0, theta), station(5000.0, theta)];
        s.well.friction_factor = 0.25;
        let (torque, hook, tob) = steady(&s);
        let (sin, cos) = theta.to_radians().sin_cos();
        let buoy = 1.0 - 1198.0 / 7800.0;
        let w = |od: f64, id: f64| 7800.0 * PI / 4.0 * (od * od - id * id) * G * buoy;
        let (wp, wc) = (w(0.101, 0.0848), w(0.171, 0.0571));
        let wall = 0.25 * sin * (wp * 4000.0 * 0.0505 + wc * 200.0 * 0.0855);
        assert!(
            (torque - tob - wall).abs() < 1e-4 * wall,
            "θ {theta}: wall torque {} vs {wall}",
            torque - tob
        );
        let kelly = 7800.0 * PI / 4.0 * (0.379f64.powi(2) - 0.0825f64.powi(2)) * 15.0 * G;
        let bit = 65.0 * G * buoy;
        let expected = 7031.0 * G + kelly + (wp * 4000.0 + wc * 200.0 + bit) * cos - 175e3;
        assert!(
            (hook - expected).abs() < 1e-4 * expected,
            "θ {theta}: hook {hook} vs {expected}"
        );
    }
}

/// The J well's elements for the soft-string integration: the sections split at the
/// casing shoe, each with its buoyed weight per length and its contact radius, and the
/// bit's weight as a short heavy element.
fn j_well_elements(s: &Scenario) -> Vec<StringElement> {
    let buoyed = |od: f64, id: f64| (7800.0 - 1198.0) * PI / 4.0 * (od * od - id * id) * G;
    let dp = buoyed(0.127, 0.1086);
    let hw = buoyed(0.127, 0.0762);
    let dc = buoyed(0.165, 0.0714);
    let e = |l: f64, w: f64, r: f64, mu: f64| StringElement {
        length_m: l,
        weight_per_length_n_m: w,
        contact_radius_m: r,
        friction_factor: mu,
    };
    let open = s.well.friction_factor;
    vec![
        e(1000.0, dp, 0.084, 0.2),
        e(1200.0, dp, 0.084, open),
        e(140.0, hw, 0.084, open),
        e(159.99, dc, 0.0825, open),
        e(0.01, 65.0 * G * (1.0 - 1198.0 / 7800.0) / 0.01, 0.0, open),
    ]
}

/// In the J well (a 3°/30 m build to a 60° tangent) the model's steady surface torque and
/// hook load converge to the static soft-string integration as the segments shorten: the
/// lumping's error falls with the segment length.
#[test]
fn the_j_well_converges_to_the_soft_string_statics() {
    let base = quiet(j_well());
    let mut errors = vec![];
    for pipe in [10, 40, 160] {
        let mut s = base.clone();
        s.string.section[0].segments = Some(pipe);
        s.string.section[1].segments = Some(2 * pipe / 10);
        s.string.section[2].segments = Some(8 * pipe / 10);
        let (torque, hook, tob) = steady(&s);
        let reference = soft_string(
            &s.well.path().unwrap(),
            &j_well_elements(&s),
            0.0,
            Operation::RotatingOnBottom {
                wob_n: s.operation.wob_n,
                tob_n_m: tob,
            },
            400,
        )
        .unwrap();
        let kelly = 7800.0 * PI / 4.0 * (0.379f64.powi(2) - 0.0825f64.powi(2)) * 15.0 * G;
        let hook_ref = reference.hook_load_n() + 7031.0 * G + kelly;
        let e_torque = (torque - reference.surface_torque_n_m()).abs()
            / (reference.surface_torque_n_m() - tob);
        let e_hook = (hook - hook_ref).abs() / hook_ref;
        eprintln!(
            "{pipe} pipe segments: torque {torque:.1} vs {:.1} N m ({e_torque:.2e} of the wall's), hook {hook:.0} vs {hook_ref:.0} N ({e_hook:.2e})",
            reference.surface_torque_n_m()
        );
        errors.push((e_torque, e_hook));
    }
    assert!(errors[2].0 < 0.01, "torque within 1 % at 160 segments");
    assert!(errors[2].1 < 2e-3, "hook load within 0.2 % at 160 segments");
    for w in errors.windows(2) {
        assert!(w[1].0 < 0.6 * w[0].0, "torque error falls: {errors:?}");
    }
}

fn offbottom() -> Scenario {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/offbottom-startup.toml"
    );
    Scenario::from_file(std::path::Path::new(path)).unwrap()
}

/// The static soft-string torque profile of the off-bottom string at friction factors
/// (cased, open): the surface torque and the twist ∫ T/(G J) ds it stores.
fn stored(s: &Scenario, cased: f64, open: f64) -> (f64, f64) {
    let mut e = j_well_elements(s);
    e[0].friction_factor = cased;
    for k in &mut e[1..] {
        k.friction_factor = open;
    }
    // Off bottom by 1 m: the string is 1 m shorter in the hole.
    e[3].length_m -= 1.0;
    let p = soft_string(
        &s.well.path().unwrap(),
        &e,
        0.0,
        Operation::RotatingOffBottom,
        400,
    )
    .unwrap();
    let gj = |md: f64| {
        let (od, id): (f64, f64) = if md < 2200.0 {
            (0.127, 0.1086)
        } else if md < 2340.0 {
            (0.127, 0.0762)
        } else {
            (0.165, 0.0714)
        };
        80e9 * PI / 32.0 * (od.powi(4) - id.powi(4))
    };
    let twist: f64 = p
        .md_m
        .windows(2)
        .zip(p.torque_n_m.windows(2))
        .map(|(m, t)| {
            let mid = 0.5 * (m[0] + m[1]);
            0.5 * (t[0] + t[1]) * (m[1] - m[0]) / gj(mid)
        })
        .sum();
    (p.surface_torque_n_m(), twist)
}

/// The off-bottom start-up (`scenarios/offbottom-startup.toml`) against the static
/// soft-string profile (docs/model.md "Along-string friction"):
/// - one friction factor (static = dynamic): the surface torque builds up to the Coulomb
///   torque ∫ μ N r_c ds of the whole string (within 5 %: the ramp's inertia and damping
///   add to it) and the twist to ∫ T/(G J) ds (within 2 %) before the bit turns; both
///   converge as the regularisation velocity shrinks;
/// - static above dynamic: the string breaks free from the top down, so the peak lies
///   between the dynamic and the static string torque, and the torque then swings about
///   the dynamic friction torque (mean within 4 %) inside the band the static-to-dynamic
///   ratio allows, [2 T_k − T_s, T_s].
#[test]
fn the_offbottom_startup_stores_the_friction_torque_and_swings_about_the_dynamic_one() {
    use drillsim::sim::Column;
    let base = quiet(offbottom());
    let (t_static, _) = stored(&base, 0.28, 0.35);
    let (t_kinetic, twist_kinetic) = stored(&base, 0.2, 0.25);
    let mut peaks = vec![];
    for (reg, equal) in [(4e-3, true), (2e-3, true), (1e-3, true), (1e-3, false)] {
        let mut s = base.clone();
        s.simulation.duration_s = if equal { 20.0 } else { 60.0 };
        if equal {
            s.well.static_friction_factor = None;
            s.well.hole[0].static_friction_factor = None;
        }
        s.well.friction_regularisation_m_s = reg;
        let r = drillsim::sim::run(&Drillstring::new(&s).unwrap(), |_| {}).unwrap();
        let col = |row: &[f64], c: Column| row[c.index()];
        // The bit turns: the first time it is faster than 0.5 rad/s.
        let free = r
            .rows
            .iter()
            .position(|row| col(row, Column::BitSpeedRadS) > 0.5)
            .unwrap();
        let before = |c: Column| {
            r.rows[..free]
                .iter()
                .map(|row| col(row, c))
                .fold(0.0, f64::max)
        };
        let (peak, twist) = (before(Column::SurfaceTorqueNM), before(Column::TwistRad));
        eprintln!("v_ε {reg:.0e}, static = dynamic {equal}: peak {peak:.0} N m, twist {twist:.2} rad (Coulomb {t_kinetic:.0} N m, {twist_kinetic:.2} rad; static {t_static:.0} N m)");
        if equal {
            assert!((peak / t_kinetic - 1.0).abs() < 0.05, "peak {peak}");
            assert!((twist / twist_kinetic - 1.0).abs() < 0.02, "twist {twist}");
            peaks.push(peak);
            continue;
        }
        assert!(peak > t_kinetic && peak < t_static, "peak {peak}");
        let late: Vec<f64> = r
            .rows
            .iter()
            .filter(|row| col(&row[..], Column::TimeS) >= 40.0)
            .map(|row| col(&row[..], Column::SurfaceTorqueNM))
            .collect();
        let mean = late.iter().sum::<f64>() / late.len() as f64;
        let (lo, hi) = late
            .iter()
            .fold((f64::MAX, f64::MIN), |(lo, hi), &t| (lo.min(t), hi.max(t)));
        eprintln!("late: mean {mean:.0}, swing {lo:.0}–{hi:.0} N m");
        assert!((mean / t_kinetic - 1.0).abs() < 0.04, "mean {mean}");
        assert!(
            hi < t_static && lo > 2.0 * t_kinetic - t_static,
            "{lo}–{hi}"
        );
        assert!(
            hi - lo > 0.2 * (t_static - t_kinetic),
            "it swings: {lo}–{hi}"
        );
    }
    // The regularisation's effect shrinks as it is refined.
    assert!((peaks[2] - peaks[1]).abs() < (peaks[1] - peaks[0]).abs());
}

/// The observer's chains in a straight inclined hole: the wall's friction torque on each
/// segment in the hole is μ w sin θ dx r_c (its normal force the weight's part across the
/// hole), the torsional chain's constant loads sum to the plant's wall torque above, and the
/// axial chain carries the weights' axial part w cos θ.
#[test]
fn the_observers_chains_take_the_wall_and_the_axial_weight() {
    use drillsim::model::Params;
    use drillsim::observer::chain::{axial, observer_segments, torsional, wall_loads};
    for theta in [30.0_f64, 60.0] {
        let mut s = quiet(Scenario::default());
        s.well.survey = vec![station(0.0, theta), station(5000.0, theta)];
        s.well.friction_factor = 0.25;
        s.observer.enabled = true;
        let p = Params::new(s.clone()).unwrap();
        let segs = observer_segments(&p);
        let walls = wall_loads(&p, &segs);
        let (sin, cos) = theta.to_radians().sin_cos();
        for (g, w) in segs.iter().zip(&walls) {
            let expected = if g.section.in_hole() {
                0.25 * g.weight_n * sin * g.contact_radius_m
            } else {
                0.0
            };
            assert!(
                (w.torque_n_m - expected).abs() <= 1e-9 * expected.max(1.0),
                "θ {theta}, {}: {} vs {expected}",
                g.label(),
                w.torque_n_m
            );
        }
        // The same total as the plant's steady wall torque (the closed form above).
        let buoy = 1.0 - 1198.0 / 7800.0;
        let w = |od: f64, id: f64| 7800.0 * PI / 4.0 * (od * od - id * id) * G * buoy;
        let (wp, wc) = (w(0.101, 0.0848), w(0.171, 0.0571));
        let plant = 0.25 * sin * (wp * 4000.0 * 0.0505 + wc * 200.0 * 0.0855);
        let tm = torsional(&p, false);
        let chain: f64 = -tm.force.iter().sum::<f64>();
        assert!(
            (chain - plant).abs() < 1e-9 * plant,
            "θ {theta}: {chain} vs {plant}"
        );
        assert_eq!(tm.drift.len(), tm.a.nrows());
        let am = axial(&p);
        for (k, g) in segs.iter().enumerate().filter(|(_, g)| g.section.in_hole()) {
            // No mud flow (quiet): the constant force is the weight's axial part alone.
            assert!(
                (am.force[k] - g.weight_n * cos).abs() < 1e-9 * g.weight_n,
                "θ {theta}, {}",
                g.label()
            );
        }
    }
    // A vertical well: no wall loads, no drift (the paper's chains, unchanged).
    let p = Params::new(Scenario::default()).unwrap();
    assert!(wall_loads(&p, &observer_segments(&p)).is_empty());
    assert!(torsional(&p, false).drift.is_empty());
}

/// The observer in the J well (`scenarios/j-well-observer.toml`: a 60° tangent, realistic
/// surface channels): it runs, and its estimates keep the margins measured for it
/// (docs/observer.md, "In an inclined well": real-time bit speed 0.38 of ω_d, lagged
/// 0.16, WOB 21 kN RMS over 80–100 s; the chains without the wall were 1.2 ω_d and
/// 271 kN off).
#[test]
fn the_observer_estimates_the_bit_in_the_j_well() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/j-well-observer.toml"
    );
    let s = Scenario::from_file(std::path::Path::new(path)).unwrap();
    let r = drillsim::sim::run(&Drillstring::new(&s).unwrap(), |_| {}).unwrap();
    let o = r.observer.as_ref().expect("the observer's scores");
    let lagged = &o.lagged;
    assert!(r.metrics.stick_slip, "the J well stick-slips at 15 rad/s");
    assert!(
        o.rms.bit_speed_over_omega_d < 0.5,
        "real time {}",
        o.rms.bit_speed_over_omega_d
    );
    assert!(
        lagged.rms.bit_speed_over_omega_d < 0.25,
        "lagged {}",
        lagged.rms.bit_speed_over_omega_d
    );
    assert!(o.rms.wob_n < 50e3, "WOB {}", o.rms.wob_n);
    assert!(lagged.stick.f1.unwrap_or(0.0) > 0.7);
}
