//! The drillstring model against hand calculations: statics, steady twist, the bit–rock
//! law, equilibrium residuals and the power balance of the compiled graph.

mod common;

use drillsim::bitlaws::BitLaw;
use drillsim::model::laws::external;
use drillsim::model::Drillstring;
use drillsim::scenario::{InitialKind, Scenario};
use std::f64::consts::PI;

const G: f64 = 9.81;

fn no_flow() -> Scenario {
    let mut s = Scenario::default();
    s.mud.flow_mean_m3_s = 0.0;
    s.mud.flow_amplitude_m3_s = 0.0;
    s
}

/// Buoyed weight of a tube section from the scenario numbers alone.
fn tube_weight(od: f64, id: f64, length: f64, buoyed: bool) -> f64 {
    let a = PI / 4.0 * (od * od - id * id);
    let b = if buoyed { 1.0 - 1198.0 / 7800.0 } else { 1.0 };
    7800.0 * a * length * G * b
}

/// Also at 1/300/300, whose equilibrium (over 400 unknowns) takes the banded Newton path.
#[test]
fn hook_load_is_buoyed_weight_minus_wob() {
    for (state, segments) in [
        (InitialKind::Steady, 10),
        (InitialKind::Static, 10),
        (InitialKind::Steady, 300),
        (InitialKind::Static, 300),
    ] {
        let mut s = no_flow();
        s.initial.state = state;
        s.string.pipe.segments = segments;
        s.string.collar.segments = segments;
        let m = Drillstring::new(&s).unwrap();
        let init = m.initial_state().unwrap();
        let hook = s.rig.derrick_stiffness_n_m * init.x[m.idx().derrick];
        let weight = 7031.0 * G
            + tube_weight(0.379, 0.0825, 15.0, false)
            + tube_weight(0.101, 0.0848, 4000.0, true)
            + tube_weight(0.171, 0.0571, 200.0, true)
            + 65.0 * G * (1.0 - 1198.0 / 7800.0);
        let expected = weight - 175e3;
        assert!(
            (hook - expected).abs() < 1e-6 * expected,
            "{state:?}, {segments} segments: hook {hook} vs {expected}"
        );
    }
}

#[test]
fn tension_profile_and_neutral_point() {
    let s = no_flow();
    let m = Drillstring::new(&s).unwrap();
    let init = m.initial_state().unwrap();
    let bit_w = 65.0 * G * (1.0 - 1198.0 / 7800.0);
    let collar_w = tube_weight(0.171, 0.0571, 200.0, true);
    let n_seg = m.segments().len();
    let mut neutral_section = None;
    for (i, seg) in m.segments().iter().enumerate() {
        let c = m.handles().axial_spring[i];
        let q = init.x[m.plan().state_index(c).unwrap()];
        let tension = -seg.axial_stiffness_n_m * q;
        // Weight hanging below this spring: the bit and every segment below segment i.
        let below: f64 = m.segments()[i + 1..]
            .iter()
            .map(|g| g.weight_n)
            .sum::<f64>()
            + bit_w;
        let expected = below - 175e3;
        assert!(
            (tension - expected).abs() < 1e-6 * 175e3,
            "spring {i}: {tension} vs {expected}"
        );
        if tension < 0.0 && neutral_section.is_none() {
            neutral_section = Some(seg.section);
        }
        if i + 1 < n_seg
            && m.segments()[i + 1].section.name() == "collar"
            && seg.section.name() == "pipe"
        {
            // The spring at the pipe–collar joint carries the collars and the bit.
            assert!((tension - (collar_w + bit_w - 175e3)).abs() < 1e-6 * 175e3);
        }
    }
    assert_eq!(
        neutral_section.map(|s| s.name()),
        Some("collar"),
        "neutral point must lie in the collars"
    );
}

#[test]
fn hook_load_with_mean_mud_flow_includes_drag() {
    let s = Scenario::default();
    let m = Drillstring::new(&s).unwrap();
    let init = m.initial_state().unwrap();
    let hook = s.rig.derrick_stiffness_n_m * init.x[m.idx().derrick];
    // Drag at rest (App. B with V_n = 0): bore pushes down, annulus pushes up.
    let q = 0.022;
    let rw = 0.1;
    let mut drag = 0.0;
    for (od, id, len, hole) in [
        (0.379, 0.0825, 15.0, false),
        (0.101, 0.0848, 4000.0, true),
        (0.171, 0.0571, 200.0, true),
    ] {
        let (ro, ri): (f64, f64) = (od / 2.0, id / 2.0);
        let vp = q / (PI * ri * ri);
        drag += 0.035 * 1198.0 * PI * ri * len / 4.0 * vp * vp;
        if hole {
            let va = q / (PI * (rw * rw - ro * ro));
            drag -= 0.045 * 1198.0 * PI * (rw + ro) * len / 4.0 * va * va;
        }
    }
    let weight = 7031.0 * G
        + tube_weight(0.379, 0.0825, 15.0, false)
        + tube_weight(0.101, 0.0848, 4000.0, true)
        + tube_weight(0.171, 0.0571, 200.0, true)
        + 65.0 * G * (1.0 - 1198.0 / 7800.0);
    let expected = weight + drag - 175e3;
    assert!(
        (hook - expected).abs() < 1e-6 * expected,
        "hook {hook} vs {expected} (drag {drag})"
    );
}

#[test]
fn steady_twist_is_series_compliance_plus_mud_share() {
    for segments in [10, 300] {
        steady_twist_at(segments);
    }
}

fn steady_twist_at(segments: u32) {
    // No cutting: the bit torque at ω_d is the constant friction W r_b μ(ω_d).
    let mut s = no_flow();
    s.rock.cutting_xi = 0.0;
    s.string.pipe.segments = segments;
    s.string.collar.segments = segments;
    let m = Drillstring::new(&s).unwrap();
    let init = m.initial_state().unwrap();
    let w = 15.0_f64;
    let mu = 0.06 * (w.tanh() + 2.0 * w / (1.0 + w * w) + 0.01 * w);
    let tob = 175e3 * 0.1 * mu;
    let mut twist = 0.0;
    let mut expected = 0.0;
    let mut flex = 0.0;
    let ro_rw = |ro: f64| 2.0 * PI * 0.03 * ro.powi(3) / (0.1 - ro);
    for (i, seg) in m.segments().iter().enumerate() {
        twist += init.x[m
            .plan()
            .state_index(m.handles().torsional_spring[i])
            .unwrap()];
        // Mud torque of the segments below spring i (their nodes lie below it).
        let mud: f64 = m.segments()[i + 1..]
            .iter()
            .map(|g| {
                if g.section.in_hole() {
                    ro_rw(g.outer_radius_m) * g.length_m * w
                } else {
                    0.0
                }
            })
            .sum();
        expected += (tob + mud) / seg.torsional_stiffness_n_m_rad;
        flex += 1.0 / seg.torsional_stiffness_n_m_rad;
    }
    assert!(
        (twist - expected).abs() < 1e-6 * expected,
        "twist {twist} vs {expected}"
    );
    // The bit torque's share alone is T / K_t with K_t the series stiffness.
    assert!(tob * flex < twist);
    // Motor current carries table damping plus surface torque; V_ref = n K_m ω + R I.
    let current = init.x[m.idx().flux.unwrap()] / 0.005;
    assert!((init.steady.current_a - current).abs() < 1e-12 * current);
    let t_surface: f64 = tob
        + m.segments()
            .iter()
            .map(|g| {
                if g.section.in_hole() {
                    ro_rw(g.outer_radius_m) * g.length_m * w
                } else {
                    0.0
                }
            })
            .sum::<f64>();
    let i_expected = (425.0 * w + t_surface) / (7.2 * 6.0);
    assert!(
        (current - i_expected).abs() < 1e-6 * i_expected,
        "current {current} vs {i_expected}"
    );
    let v_ref = init.steady.voltage_v;
    assert!((v_ref - (7.2 * 6.0 * w + 0.01 * i_expected)).abs() < 1e-6 * v_ref);
}

#[test]
fn initial_states_are_equilibria() {
    for state in [InitialKind::Steady, InitialKind::Static] {
        let mut s = Scenario::default();
        s.initial.state = state;
        let m = Drillstring::new(&s).unwrap();
        let init = m.initial_state().unwrap();
        let mut u = init.u.clone();
        u[external::PROFILE] = 0.0;
        let mut ws = m.plan().workspace();
        let mut dx = vec![0.0; m.n_states()];
        m.plan().rhs(0.0, &init.x, &u, &mut ws, &mut dx);
        for (i, &rate) in dx.iter().enumerate() {
            let e = m.plan().state_element(i);
            if matches!(
                m.graph().elements[e].kind,
                drillsim::bondgraph::Kind::Integrator(_)
            ) {
                continue; // angles and drilled depth advance in steady drilling
            }
            let scale = m.nominal_scales()[i];
            assert!(
                rate.abs() < 1e-6 * scale.max(1.0) * 1e3,
                "{state:?}: d/dt {} = {}",
                m.plan().state_name(i),
                rate
            );
        }
        assert!((m.plan().read(m.probes().wob, &ws) - 175e3).abs() < 1e-6 * 175e3);
        assert_eq!(init.stuck, state == InitialKind::Static);
    }
}

#[test]
fn drillstring_graph_power_balance() {
    let s = Scenario::default();
    let m = Drillstring::new(&s).unwrap();
    let init = m.initial_state().unwrap();
    // Random states of the size of the nominal ones, slipping and stuck.
    let scales = m.nominal_scales();
    for stick in [0.0, 1.0] {
        let mut u = init.u.clone();
        u[external::STICK] = stick;
        common::check_power_balance(m.plan(), &u, &scales, 3 + stick as u64);
    }
}

#[test]
fn bit_law_values_match_the_paper_formulas() {
    let br = *Drillstring::new(&Scenario::default())
        .unwrap()
        .bit_rock()
        .yigit_christoforou()
        .unwrap();
    // Computed by hand from Eqs. 6–10 with Table C1 values (W = 175 kN, r_b = 0.1 m).
    let cases = [
        (0.026, 82.12996539697181, 11887.5313968754),
        (1.0, 1860.173863753553, 6465.585742570694),
        (15.0, 1346.8805309732545, 3390.2716328332563),
        (24.0, 1389.3483535528594, 3021.1113684961065),
    ];
    for (w, friction, cutting) in cases {
        let t = br.sliding(175e3, w);
        assert!(
            (t.friction - friction).abs() < 1e-9 * friction,
            "TOB_f({w}) = {}",
            t.friction
        );
        assert!(
            (t.cutting - cutting).abs() < 1e-9 * cutting,
            "TOB_c({w}) = {}",
            t.cutting
        );
        assert!((t.total - friction - cutting).abs() < 1e-9 * cutting);
    }
    // ω_peak and the forward capacity (a dense scan of the sliding law gives 11970.4629).
    assert!((br.omega_peak(175e3) - 0.0258716161361664).abs() < 1e-12);
    assert!((br.capacity(175e3, 1.0) - 11970.462915836932).abs() < 1e-3);
    // Below the threshold force: friction only.
    let t = br.sliding(9e3, 15.0);
    assert_eq!(t.cutting, 0.0);
    assert!(t.friction > 0.0);
    assert_eq!(br.rop(9e3, 15.0), 0.0);
    // Negative speed: friction only, opposing the motion.
    let t = br.sliding(175e3, -2.0);
    assert_eq!(t.cutting, 0.0);
    assert!(t.total < 0.0);
    assert!(
        (t.total + br.sliding(175e3, 2.0).friction).abs() < 1e-9,
        "friction is odd in ω"
    );
    // ROP clamp: below ω₀ = (C2 / (C1 W))² no penetration.
    assert_eq!(br.rop(175e3, 0.005), 0.0);
    assert!(br.rop(175e3, 0.01) > 0.0);
}

#[test]
fn stick_state_holds_below_capacity_and_releases_above() {
    let br = *Drillstring::new(&Scenario::default())
        .unwrap()
        .bit_rock()
        .yigit_christoforou()
        .unwrap();
    let cap = br.capacity(175e3, 1.0);
    // Stuck: holds while |T_str| < capacity.
    assert!(br.stick_switch(175e3, 0.0, 0.9 * cap, true) > 0.0);
    assert!(br.stick_switch(175e3, 0.0, 1.01 * cap, true) < 0.0);
    // Backward capacity is the friction at −ω_band.
    let back = br.capacity(175e3, -1.0);
    assert!((back - br.sliding(175e3, -br.band(175e3)).total.abs()).abs() < 1e-12);
    assert!(br.stick_switch(175e3, 0.0, -0.9 * back, true) > 0.0);
    assert!(br.stick_switch(175e3, 0.0, -1.1 * back, true) < 0.0);
    // Slipping: sticks only inside the band and below capacity (the simulation tests the
    // string torque at rest, as here).
    let slip = |w: f64, t: f64| br.entry_switch(175e3, w, t);
    assert!(slip(1.0, 0.5 * cap) > 0.0);
    assert!(slip(0.01, 0.5 * cap) < 0.0);
    assert!(slip(0.01, 1.5 * cap) > 0.0);
    assert!(slip(-0.01, -0.5 * back) < 0.0);
    // The hysteresis: released above the capacity, re-stuck only a fraction η below it.
    let eta = drillsim::bitlaws::RESTICK_MARGIN;
    assert!(br.stick_switch(175e3, 0.0, (1.0 - eta / 2.0) * cap, true) > 0.0);
    assert!(slip(0.01, (1.0 - eta / 2.0) * cap) > 0.0);
    assert!(slip(0.01, (1.0 - 2.0 * eta) * cap) < 0.0);
    // A stuck bit takes the string torque; off bottom nothing holds it.
    assert_eq!(br.torque(175e3, 0.0, 1234.0, true).total, 1234.0);
    assert_eq!(br.capacity(0.0, 1.0), 0.0);
}

#[test]
fn no_model_is_built_from_invalid_input_and_every_problem_is_reported() {
    // A string without collars and a negative WOB: the model refuses to build, and the
    // error names both fields (validate reports every problem, not the first).
    let mut s = drillsim::scenario::Scenario::default();
    s.string.collar.segments = 0;
    s.operation.wob_n = -1.0;
    let Err(err) = drillsim::model::Drillstring::new(&s) else {
        panic!("must not build")
    };
    let text = err.to_string();
    assert!(text.contains("2 problems"), "{text}");
    assert!(
        text.contains("string.collar.segments") && text.contains("operation.wob_n"),
        "{text}"
    );
    // One problem stays one message.
    let mut s = drillsim::scenario::Scenario::default();
    s.string.collar.segments = 0;
    let text = drillsim::scenario::validate(&s).unwrap_err().to_string();
    assert!(text.starts_with("string.collar.segments = 0:"), "{text}");
}

#[test]
fn a_metrics_window_longer_than_the_run_and_a_zero_output_interval_are_errors() {
    let mut s = drillsim::scenario::Scenario::default();
    s.simulation.metrics_window_s = 500.0;
    let text = drillsim::scenario::validate(&s).unwrap_err().to_string();
    assert!(
        text.starts_with("simulation.metrics_window_s = 500: is longer than the run"),
        "{text}"
    );
    let mut s = drillsim::scenario::Scenario::default();
    s.simulation.output_interval_s = 0.0;
    // One problem, said once.
    let text = drillsim::scenario::validate(&s).unwrap_err().to_string();
    assert_eq!(
        text,
        "simulation.output_interval_s = 0: must be a finite number > 0"
    );
}

#[test]
fn the_top_inertia_is_derived_once_and_is_the_graphs() {
    // A kelly of two segments: the model's top node holds the first kelly segment plus the
    // table and the geared rotor; the LQR's surface body holds both kelly segments.
    let mut s = Scenario::default();
    s.string.kelly.segments = 2;
    let p = drillsim::model::Params::new(s.clone()).unwrap();
    let drive =
        s.motor.table_inertia_kg_m2 + s.motor.gear_ratio.powi(2) * s.motor.rotor_inertia_kg_m2;
    let kelly = |i: usize| p.segments()[i].inertia_kg_m2;
    assert!((p.top_node_inertia_kg_m2() - (kelly(0) + drive)).abs() < 1e-12);
    assert!((p.surface_inertia_kg_m2() - (kelly(0) + kelly(1) + drive)).abs() < 1e-12);
    let reduced = drillsim::controllers::lqr::reduced_params(&p);
    assert_eq!(reduced.top_inertia, p.surface_inertia_kg_m2());
    // The graph's top inertia element is the same number: unit speed gives momentum J.
    let m = drillsim::model::Drillstring::from_params(p).unwrap();
    let mut x = vec![0.0; m.n_states()];
    x[m.idx().table_momentum] = m.top_inertia();
    assert!((m.speed(&x, m.idx().table_momentum) - 1.0).abs() < 1e-15);
    // A scenario that fails validation has no parameter set.
    s.string.collar.segments = 0;
    assert!(drillsim::model::Params::new(s).is_err());
}

#[test]
fn the_last_row_is_at_the_end_and_the_window_holds_enough_rows() {
    // 1.005 s at 0.01 s: rows at 0, 0.01, …, 1.00 and the end, 1.005.
    let mut s = Scenario::default();
    s.simulation.duration_s = 1.005;
    s.simulation.metrics_window_s = 0.5;
    let r = drillsim::sim::run(&drillsim::model::Drillstring::new(&s).unwrap(), |_| {}).unwrap();
    assert_eq!(r.rows.len(), 102);
    assert_eq!(r.rows.last().unwrap()[0], 1.005);
    assert!((r.rows[100][0] - 1.0).abs() < 1e-12);
    // An output interval longer than a tenth of the window left the metrics without rows
    // (null in summary.json): an error now.
    s.simulation.output_interval_s = 0.1;
    let text = drillsim::scenario::validate(&s).unwrap_err().to_string();
    assert!(
        text.starts_with("simulation.output_interval_s = 0.1: must be at most a tenth"),
        "{text}"
    );
}

#[test]
fn one_drive_rule_for_files_and_set_in_any_order() {
    use drillsim::scenario::DriveSpec;
    // `[drive]` without a kind is the conventional drive.
    let s = Scenario::from_toml("[drive]\n", "t").unwrap();
    assert_eq!(s.drive, DriveSpec::default());
    assert_eq!(s.drive.name(), "conventional");
    // A field the drive does not use is an error naming the drive and its fields, in a
    // file and through --set alike (it was dropped silently from a file).
    let e = Scenario::from_toml(
        "[drive]\nkind = \"conventional\"\nstiffness_n_m_rad = 5.0\n",
        "t",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("drive.stiffness_n_m_rad: the conventional drive does not use it"),
        "{e}"
    );
    let e = Scenario::default()
        .set("drive.stiffness_n_m_rad=5")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("the conventional drive does not use it (its fields: none)"),
        "{e}"
    );
    // --set in either order gives the same drive.
    let mut a = Scenario::default();
    a.set_all(&["drive.stiffness_n_m_rad=1000", "drive.kind=strs"])
        .unwrap();
    let mut b = Scenario::default();
    b.set_all(&["drive.kind=strs", "drive.stiffness_n_m_rad=1000"])
        .unwrap();
    assert_eq!(a.drive, b.drive);
    assert_eq!(
        a.drive,
        DriveSpec::Strs(drillsim::drives::strs::Strs {
            stiffness_n_m_rad: 1000.0,
            damping_n_m_s_rad: 700.0
        })
    );
    // An optional field, absent while unset, takes --set like any other.
    let mut c = Scenario::default();
    c.set("simulation.max_step_s=2e-3").unwrap();
    assert_eq!(c.simulation.max_step_s, Some(2e-3));
    c.set("simulation.max_step_s=1e-4").unwrap();
    assert_eq!(c.simulation.max_step_s, Some(1e-4));
    // A typo is reported at its own line, not at the table's.
    let e = Scenario::from_toml("[drive]\nkind = \"strs\"\n\nstifness_n_m_rad = 5.0\n", "t")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("line 4") && e.contains("unknown field `stifness_n_m_rad`"),
        "{e}"
    );
}

#[test]
fn a_singular_equilibrium_names_the_unknown_and_its_fields() {
    use drillsim::model::equilibrium::{solve, Equation, Unknown};
    // The bit's torsional momentum is asked to settle by moving the derrick's stretch,
    // which it does not depend on: the Newton matrix has a zero column.
    let m = Drillstring::new(&Scenario::default()).unwrap();
    let init = m.initial_state().unwrap();
    let (mut x, mut u) = (init.x.clone(), init.u.clone());
    let e = solve(
        m.plan(),
        &mut x,
        &mut u,
        &[Unknown::State(m.idx().derrick)],
        &[Equation::Stationary(m.idx().bit_momentum)],
        &[1e-3],
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("derrick") && e.contains("rig.derrick_stiffness_n_m"),
        "{e}"
    );
}

#[test]
fn a_bore_or_annulus_too_narrow_for_the_mud_is_refused_naming_the_field() {
    let mut s = Scenario::default();
    s.set("string.collar.inner_diameter_m=1e-6").unwrap();
    let e = Drillstring::new(&s).unwrap_err().to_string();
    assert!(
        e.contains("string.collar.inner_diameter_m") && e.contains("m/s"),
        "{e}"
    );
    let mut s = Scenario::default();
    s.set("well.wellbore_diameter_m=0.1712").unwrap();
    let e = Drillstring::new(&s).unwrap_err().to_string();
    assert!(
        e.contains("string.collar.outer_diameter_m") && e.contains("annulus"),
        "{e}"
    );
    // A solid collar is a real one: no bore, no bore flow.
    let mut s = Scenario::default();
    s.set("string.collar.inner_diameter_m=0").unwrap();
    assert!(Drillstring::new(&s).is_ok());
}

#[test]
fn steady_drilling_is_re_solved_on_the_same_model_at_any_set_point() {
    // From rest the reference is steady drilling at the set point, solved on the model
    // itself: the same as a steady start's, and another set point gives its own.
    let steady = Drillstring::new(&Scenario::default()).unwrap();
    let mut s = Scenario::default();
    s.initial.state = InitialKind::Static;
    let from_rest = Drillstring::new(&s).unwrap();
    let a = steady.initial_state().unwrap().steady;
    let b = from_rest.initial_state().unwrap().steady;
    assert_eq!(a, b);
    let faster = from_rest.steady_at(24.0, 150e3).unwrap();
    let mut s24 = Scenario::default();
    s24.set_all(&["operation.rotary_speed_rad_s=24", "operation.wob_n=150e3"])
        .unwrap();
    let c = Drillstring::new(&s24)
        .unwrap()
        .initial_state()
        .unwrap()
        .steady;
    assert!(
        (faster.tob_n_m / c.tob_n_m - 1.0).abs() < 1e-9,
        "{faster:?} vs {c:?}"
    );
    assert!((faster.current_a / c.current_a - 1.0).abs() < 1e-9);
}
