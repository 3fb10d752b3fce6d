//! The well in a scenario: a survey inline or from a CSV file beside the scenario, hole
//! sections, and the errors that name the station, the section or the field.

use drillsim::model::Params;
use drillsim::scenario::{HoleSection, Scenario};
use drillsim::well::Station;

fn station(md: f64, inc: f64) -> Station {
    Station::new(md, inc, 0.0)
}

fn deviated() -> Scenario {
    let mut s = Scenario::default();
    s.well.survey = vec![
        station(0.0, 0.0),
        station(1000.0, 0.0),
        station(1600.0, 60.0),
        station(4200.0, 60.0),
    ];
    s
}

fn problems(s: Scenario) -> String {
    match Params::new(s) {
        Ok(_) => String::new(),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_survey_file_is_read_relative_to_the_scenario_file() {
    let dir = std::env::temp_dir().join(format!("drillsim-well-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("surveys")).unwrap();
    std::fs::write(
        dir.join("surveys/j.csv"),
        "# a J well\nMD,Inc,Azi\n0,0,0\n1000,0,0\n1600,60,0\n4200,60,0\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("case.toml"),
        "[well]\nsurvey_file = \"surveys/j.csv\"\n",
    )
    .unwrap();
    let from_file = Scenario::from_file(&dir.join("case.toml")).unwrap();
    let p = Params::new(from_file).unwrap();
    let q = Params::new(deviated()).unwrap();
    for md in [500.0, 1300.0, 3000.0] {
        assert_eq!(p.well_path().at(md), q.well_path().at(md));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_wells_are_refused_naming_the_station_section_or_field() {
    type Change = Box<dyn Fn(&mut Scenario)>;
    let cases: Vec<(Change, &str)> = vec![
        (
            Box::new(|s| s.well.survey.truncate(3)),
            "well.survey = 3 stations:",
        ),
        (
            Box::new(|s| s.well.survey[2].inclination_deg = 200.0),
            "well.survey station 3",
        ),
        (
            Box::new(|s| s.well.survey[2].md_m = 900.0),
            "well.survey station 3: measured depth 900 m is not greater than station 2's 1000 m",
        ),
        (Box::new(|s| s.well.survey[2].md_m = 1010.0), "°/30 m"),
        (
            Box::new(|s| s.well.survey_file = Some("x.csv".into())),
            "well.survey_file = x.csv: give the survey inline (well.survey) or as a file, not both",
        ),
        (
            Box::new(|s| {
                s.well.survey.clear();
                s.well.survey_file = Some("/nonexistent/survey.csv".into());
            }),
            "well.survey_file = /nonexistent/survey.csv",
        ),
        (
            Box::new(|s| s.well.friction_factor = 1.5),
            "well.friction_factor = 1.5: must lie in [0, 1]",
        ),
        (
            Box::new(|s| s.well.friction_regularisation_m_s = 0.08),
            "well.friction_regularisation_m_s = 0.08: must be below well.stribeck_velocity_m_s",
        ),
        (
            Box::new(|s| {
                s.well.hole = vec![
                    HoleSection {
                        name: "surface".into(),
                        bottom_md_m: 1500.0,
                        diameter_m: 0.3,
                        friction_factor: 0.2,
                        static_friction_factor: None,
                    },
                    HoleSection {
                        name: "intermediate".into(),
                        bottom_md_m: 1200.0,
                        diameter_m: 0.25,
                        friction_factor: 0.2,
                        static_friction_factor: Some(0.25),
                    },
                ]
            }),
            "well.hole[1].bottom_md_m = 1200: must be deeper than the section above (1500 m)",
        ),
        (
            Box::new(|s| {
                s.well.hole = vec![HoleSection {
                    name: "liner".into(),
                    bottom_md_m: 4150.0,
                    diameter_m: 0.15,
                    friction_factor: 0.2,
                    static_friction_factor: None,
                }]
            }),
            "well.hole[0].diameter_m = 0.15: must exceed the diameter of string.collar (0.171 m)",
        ),
        (
            Box::new(|s| s.well.static_friction_factor = Some(0.2)),
            "well.static_friction_factor = 0.2: must be at least well.friction_factor (0.3)",
        ),
        (
            // Horizontal from 1600 m: the hook carries only the vertical part's weight.
            Box::new(|s| {
                s.well.survey[2].inclination_deg = 90.0;
                s.well.survey[3].inclination_deg = 90.0;
                s.well.survey[2].md_m = 1900.0;
                s.operation.wob_n = 450e3;
            }),
            "operation.wob_n = 450000: must be less than the weight of the string below the hook",
        ),
        (
            Box::new(|s| {
                s.well.hole = vec![HoleSection {
                    name: "tight".into(),
                    bottom_md_m: 1000.0,
                    diameter_m: 0.1015,
                    friction_factor: 0.2,
                    static_friction_factor: None,
                }]
            }),
            "string.pipe.outer_diameter_m = 0.101: leaves an annulus (to well.hole[0].diameter_m = 0.1015)",
        ),
    ];
    for (change, expected) in cases {
        let mut s = deviated();
        change(&mut s);
        let msg = problems(s);
        assert!(msg.contains(expected), "expected «{expected}» in «{msg}»");
    }
}

/// A cased section's diameter sets the annulus of the segments inside it, its factors
/// their friction; the open hole's hold below the shoe.
#[test]
fn hole_sections_set_the_annulus_of_the_segments_inside_them() {
    let mut s = deviated();
    s.well.hole = vec![HoleSection {
        name: "casing".into(),
        bottom_md_m: 2000.0,
        diameter_m: 0.25,
        friction_factor: 0.2,
        static_friction_factor: None,
    }];
    let p = Params::new(s).unwrap();
    let pi = std::f64::consts::PI;
    for (k, g) in p.segments().iter().enumerate().skip(1) {
        let md = p.segment_mid_md_m(k);
        let rw = if md < 2000.0 { 0.125 } else { 0.1 };
        let expected = pi * (rw * rw - g.outer_radius_m.powi(2));
        assert!(
            (g.annulus_area_m2 - expected).abs() < 1e-12,
            "segment {k} at {md} m"
        );
    }
}

/// `--set` reaches the new optional fields, an integer count inside a listed section
/// included, on a scenario that does not have them yet.
#[test]
fn set_reaches_the_optional_well_and_section_fields() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/j-well.toml");
    let mut s = Scenario::from_file(std::path::Path::new(path)).unwrap();
    s.set_all(&[
        "string.section[0].segments=40",
        "well.static_friction_factor=0.4",
        "well.hole[0].static_friction_factor=0.25",
    ])
    .unwrap();
    assert_eq!(s.string.section[0].segments, Some(40));
    assert_eq!(s.well.static_friction_factor, Some(0.4));
    assert_eq!(s.well.hole[0].static_friction_factor, Some(0.25));
    let mut d = Scenario::default();
    d.set_all(&["well.survey_file=surveys/j.csv", "well.hole=[]"])
        .unwrap();
    assert_eq!(d.well.survey_file.as_deref(), Some("surveys/j.csv"));
    let listed = drillsim::scenario::Scenario::default();
    let mut l = listed.clone();
    l.set(r#"string.section=[{name="dp",outer_diameter_m=0.101,inner_diameter_m=0.0848},{name="dc",kind="collar",length_m=200,outer_diameter_m=0.171,inner_diameter_m=0.0571}]"#)
        .unwrap();
    assert_eq!(l.string.section.len(), 2);
    assert!(Params::new(l).is_ok());
}
