//! A string of any sections (`[[string.section]]`): the shorthand reproduced exactly, the
//! statics of a mixed-material string against hand sums from the scenario's numbers, the
//! segmenting rules, and the errors that name the section.

use drillsim::model::Drillstring;
use drillsim::scenario::{MaterialName, Scenario, SectionKind, StringSection};
use std::f64::consts::PI;

const G: f64 = 9.81;
const MUD: f64 = 1198.0;

fn section(name: &str, kind: SectionKind, length: Option<f64>, od: f64, id: f64) -> StringSection {
    StringSection {
        name: name.into(),
        kind,
        length_m: length,
        outer_diameter_m: od,
        inner_diameter_m: id,
        tool_joint_diameter_m: None,
        material: MaterialName::Steel,
        youngs_modulus_pa: None,
        shear_modulus_pa: None,
        density_kg_m3: None,
        segments: None,
        segment_length_m: None,
    }
}

/// The Fig. 10 string written as a list: the pipe fills to the depth.
fn listed_fig10() -> Scenario {
    let mut s = Scenario::default();
    s.string.section = vec![
        section("pipe", SectionKind::Pipe, None, 0.101, 0.0848),
        section("collar", SectionKind::Collar, Some(200.0), 0.171, 0.0571),
    ];
    s
}

/// A BHA of mixed materials: aluminium pipe, steel heavy-weight pipe, a titanium flex
/// section, a custom-material tool and steel collars.
fn mixed() -> Scenario {
    let mut s = Scenario::default();
    s.mud.flow_mean_m3_s = 0.0;
    s.mud.flow_amplitude_m3_s = 0.0;
    s.string.depth_m = 3000.0;
    let mut alu = section("aluminium pipe", SectionKind::Pipe, None, 0.147, 0.121);
    alu.material = MaterialName::Aluminium;
    let hwdp = section("hwdp", SectionKind::Pipe, Some(150.0), 0.127, 0.0762);
    let mut flex = section("flex", SectionKind::Collar, Some(30.0), 0.121, 0.0571);
    flex.material = MaterialName::Titanium;
    let mut mwd = section("mwd", SectionKind::Collar, Some(12.0), 0.171, 0.0714);
    mwd.material = MaterialName::Custom;
    mwd.youngs_modulus_pa = Some(190e9);
    mwd.shear_modulus_pa = Some(74e9);
    mwd.density_kg_m3 = Some(7900.0);
    mwd.segments = Some(2);
    let mut collars = section("collars", SectionKind::Collar, Some(120.0), 0.171, 0.0571);
    collars.segment_length_m = Some(9.0);
    s.string.section = vec![alu, hwdp, flex, mwd, collars];
    s
}

/// (E, G, ρ, length, OD, ID) of `mixed()`'s in-hole sections, from the numbers above.
fn mixed_table() -> [(f64, f64, f64, f64, f64, f64); 5] {
    [
        (71e9, 26.7e9, 2780.0, 3000.0 - 312.0, 0.147, 0.121),
        (207e9, 80e9, 7800.0, 150.0, 0.127, 0.0762),
        (114e9, 44e9, 4430.0, 30.0, 0.121, 0.0571),
        (190e9, 74e9, 7900.0, 12.0, 0.171, 0.0714),
        (207e9, 80e9, 7800.0, 120.0, 0.171, 0.0571),
    ]
}

#[test]
fn the_shorthand_written_as_a_list_is_the_same_model_and_run() {
    let short = Drillstring::new(&Scenario::default()).unwrap();
    let mut listed = listed_fig10();
    listed.simulation.duration_s = 5.0;
    listed.simulation.metrics_window_s = 5.0;
    let list = Drillstring::new(&listed).unwrap();
    assert_eq!(short.segments().len(), list.segments().len());
    for (a, b) in short.segments().iter().zip(list.segments()) {
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
    }
    let mut s = Scenario::default();
    s.simulation.duration_s = 5.0;
    s.simulation.metrics_window_s = 5.0;
    let a = drillsim::sim::run(&Drillstring::new(&s).unwrap(), |_| {}).unwrap();
    let b = drillsim::sim::run(&Drillstring::new(&listed).unwrap(), |_| {}).unwrap();
    assert_eq!(a.rows.len(), b.rows.len());
    assert!(a.rows.iter().zip(&b.rows).all(|(x, y)| x == y));
}

#[test]
fn segment_counts_follow_the_rules_and_boundaries_follow_the_sections() {
    let m = Drillstring::new(&mixed()).unwrap();
    let count = |name: &str| {
        m.segments()
            .iter()
            .filter(|g| g.section_name == name)
            .count()
    };
    assert_eq!(count("kelly"), 1);
    assert_eq!(count("aluminium pipe"), 10, "the default");
    assert_eq!(count("mwd"), 2, "given");
    assert_eq!(count("collars"), 14, "⌈120 / 9⌉");
    // Each section's segments tile it exactly: a boundary at every section's end.
    let mut top = 15.0;
    for (name, (_, _, _, length, _, _)) in ["aluminium pipe", "hwdp", "flex", "mwd", "collars"]
        .iter()
        .zip(mixed_table())
    {
        let segs: Vec<_> = m
            .segments()
            .iter()
            .filter(|g| g.section_name == *name)
            .collect();
        assert!((segs[0].top_m - top).abs() < 1e-9, "{name} starts at {top}");
        let total: f64 = segs.iter().map(|g| g.length_m).sum();
        assert!((total - length).abs() < 1e-9, "{name}: {total} vs {length}");
        top += length;
    }
    assert!((top - 15.0 - 3000.0).abs() < 1e-9);
    assert_eq!(m.segments()[1].section, SectionKind::Pipe);
    assert_eq!(m.segments().last().unwrap().section, SectionKind::Collar);
}

/// Hook load = the kelly and swivel in air plus every section and the bit buoyed by its own
/// material's density, less the WOB: a hand sum over the table.
#[test]
fn hook_load_of_a_mixed_material_string_is_its_buoyed_weight_less_the_wob() {
    let s = mixed();
    let m = Drillstring::new(&s).unwrap();
    let init = m.initial_state().unwrap();
    let hook = s.rig.derrick_stiffness_n_m * init.x[m.idx().derrick];
    let area = |od: f64, id: f64| PI / 4.0 * (od * od - id * id);
    let mut weight = 7031.0 * G + 7800.0 * area(0.379, 0.0825) * 15.0 * G;
    for (_, _, rho, l, od, id) in mixed_table() {
        weight += (rho - MUD) * area(od, id) * l * G;
    }
    weight += 65.0 * G * (1.0 - MUD / 7800.0);
    let expected = weight - 175e3;
    assert!(
        (hook - expected).abs() < 1e-6 * expected,
        "hook {hook} vs {expected}"
    );
}

/// Without mud torque the steady twist is TOB times the series compliance Σ L / (G J) of
/// the sections, whatever the segmenting.
#[test]
fn steady_twist_is_the_series_compliance_of_the_sections() {
    let mut s = mixed();
    s.mud.viscosity_pa_s = 0.0;
    s.bit.mud_torque_n_m_s = 0.0;
    s.rock.cutting_xi = 0.0;
    let w = s.operation.rotary_speed_rad_s;
    let mu = 0.06 * (w.tanh() + 2.0 * w / (1.0 + w * w) + 0.01 * w);
    let tob = 175e3 * 0.1 * mu;
    let jp = |od: f64, id: f64| PI / 32.0 * (od.powi(4) - id.powi(4));
    let mut flex = 15.0 / (80e9 * jp(0.379, 0.0825));
    for (_, g, _, l, od, id) in mixed_table() {
        flex += l / (g * jp(od, id));
    }
    for refine in [1, 3] {
        let mut s = s.clone();
        for sec in &mut s.string.section {
            sec.segments = Some(sec.segment_count(0.0).max(2) * refine);
            sec.segment_length_m = None;
        }
        let m = Drillstring::new(&s).unwrap();
        let init = m.initial_state().unwrap();
        let twist: f64 = m
            .handles()
            .torsional_spring
            .iter()
            .map(|&c| init.x[m.plan().state_index(c).unwrap()])
            .sum();
        assert!(
            (twist - tob * flex).abs() < 1e-6 * twist,
            "refine {refine}: twist {twist} vs {}",
            tob * flex
        );
    }
}

#[test]
fn a_solid_section_runs() {
    let mut s = mixed();
    s.string.section[2].inner_diameter_m = 0.0;
    s.simulation.duration_s = 2.0;
    s.simulation.metrics_window_s = 1.0;
    let r = drillsim::sim::run(&Drillstring::new(&s).unwrap(), |_| {}).unwrap();
    assert!(r.rows.iter().all(|row| row.iter().all(|v| v.is_finite())));
}

fn problems(s: &Scenario) -> String {
    match Drillstring::new(s) {
        Ok(_) => String::new(),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_sections_are_refused_naming_the_section_and_the_rule() {
    type Change = Box<dyn Fn(&mut Scenario)>;
    let cases: Vec<(Change, &str)> = vec![
        (
            Box::new(|s| s.string.section[0].length_m = Some(2000.0)),
            "string.depth_m = 3000: must equal the listed sections' total length (2312 m)",
        ),
        (
            Box::new(|s| s.string.section[1].length_m = None),
            "string.section[1].length_m = (none): is needed: only one section may leave out its length",
        ),
        (
            Box::new(|s| s.string.depth_m = 300.0),
            "string.section[0].length_m = (none): fills the string to string.depth_m = 300 m, but the other sections already take 312 m",
        ),
        (
            Box::new(|s| s.string.section[3].kind = SectionKind::Pipe),
            "string.section[3].kind = pipe: must lie above every collar section (string.section[2] is a collar)",
        ),
        (
            Box::new(|s| s.string.section[4].kind = SectionKind::Kelly),
            "string.section[4].kind = kelly: must be \"pipe\" or \"collar\"",
        ),
        (
            Box::new(|s| s.string.section[3].density_kg_m3 = None),
            "string.section[3].density_kg_m3 = (none): is needed",
        ),
        (
            Box::new(|s| s.string.section[2].inner_diameter_m = 0.2),
            "string.section[2].inner_diameter_m = 0.2: must be less than string.section[2].outer_diameter_m",
        ),
        (
            Box::new(|s| s.string.section[2].tool_joint_diameter_m = Some(0.1)),
            "string.section[2].tool_joint_diameter_m = 0.1: must lie in [outer_diameter_m = 0.121",
        ),
        (
            Box::new(|s| s.string.section[2].tool_joint_diameter_m = Some(0.2)),
            "string.section[2].tool_joint_diameter_m = 0.2: must be less than well.wellbore_diameter_m",
        ),
        (
            Box::new(|s| s.string.section[4].name = "hwdp".into()),
            "string.section[4].name = hwdp: must be unique: string.section[1] has the same name",
        ),
        (
            Box::new(|s| s.string.section[4].segment_length_m = Some(0.01)),
            "string.section[4].segment_length_m = 0.01: makes 12000 segments of the section's 120 m: at most 2000",
        ),
        (
            Box::new(|s| s.string.pipe.segments = 20),
            "string.section = 5 sections: replaces [string.pipe] and [string.collar]",
        ),
    ];
    for (change, expected) in cases {
        let mut s = mixed();
        change(&mut s);
        let msg = problems(&s);
        assert!(msg.contains(expected), "expected «{expected}» in «{msg}»");
    }
}

#[test]
fn a_listed_string_reads_from_toml_and_round_trips() {
    let text = r#"
        [well]
        wellbore_diameter_m = 0.311
        [string]
        depth_m = 2500
        [[string.section]]
        name = "dp"
        outer_diameter_m = 0.127
        inner_diameter_m = 0.1086
        tool_joint_diameter_m = 0.168
        [[string.section]]
        name = "dc"
        kind = "collar"
        length_m = 150
        outer_diameter_m = 0.2032
        inner_diameter_m = 0.0714
        material = "custom"
        youngs_modulus_pa = 200e9
        shear_modulus_pa = 77e9
        density_kg_m3 = 7850
        segment_length_m = 15
    "#;
    let s = Scenario::from_toml(text, "test").unwrap();
    let m = Drillstring::new(&s).unwrap();
    let dp: Vec<_> = m
        .segments()
        .iter()
        .filter(|g| g.section_name == "dp")
        .collect();
    assert!((dp[0].contact_radius_m - 0.084).abs() < 1e-12);
    assert!((dp.iter().map(|g| g.length_m).sum::<f64>() - 2350.0).abs() < 1e-9);
    let back = Scenario::from_toml(&s.to_toml(), "round trip").unwrap();
    assert_eq!(s, back);
}
