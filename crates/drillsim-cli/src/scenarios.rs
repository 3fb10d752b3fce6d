//! The scenarios of `scenarios/` built into the binary, and the changes every front end
//! makes to a scenario (a preset, `--set`, then validation).

use drillsim::scenario::{validate, Scenario};

/// The scenarios of `scenarios/`, built into the binary: a name (`fig11`) that is not a
/// file in the working directory means the built-in one, so the commands work from any
/// folder.
pub const BUILT_IN: &[(&str, &str)] = &[
    ("fig10", include_str!("../../../scenarios/fig10.toml")),
    (
        "fig10-observer",
        include_str!("../../../scenarios/fig10-observer.toml"),
    ),
    ("fig11", include_str!("../../../scenarios/fig11.toml")),
    (
        "fig11-observer",
        include_str!("../../../scenarios/fig11-observer.toml"),
    ),
    (
        "fig11-z-torque",
        include_str!("../../../scenarios/fig11-z-torque.toml"),
    ),
    ("fig12", include_str!("../../../scenarios/fig12.toml")),
    ("fig13", include_str!("../../../scenarios/fig13.toml")),
    ("j-well", include_str!("../../../scenarios/j-well.toml")),
    (
        "mitigate-rpm",
        include_str!("../../../scenarios/mitigate-rpm.toml"),
    ),
    (
        "mitigate-wob",
        include_str!("../../../scenarios/mitigate-wob.toml"),
    ),
    (
        "offbottom-startup",
        include_str!("../../../scenarios/offbottom-startup.toml"),
    ),
    (
        "observer-formation",
        include_str!("../../../scenarios/observer-formation.toml"),
    ),
    ("lab-rig", include_str!("../../../scenarios/lab-rig.toml")),
    ("rgd", include_str!("../../../scenarios/rgd.toml")),
    (
        "rgd-observer",
        include_str!("../../../scenarios/rgd-observer.toml"),
    ),
    (
        "j-well-observer",
        include_str!("../../../scenarios/j-well-observer.toml"),
    ),
    ("stall", include_str!("../../../scenarios/stall.toml")),
    ("stand", include_str!("../../../scenarios/stand.toml")),
    ("table-c1", include_str!("../../../scenarios/table-c1.toml")),
];

/// Applies a preset and `--set` changes to `s`, then validates it. A scenario changed by
/// `--set` says so in its description (the titles and headers).
pub fn change(s: &mut Scenario, preset: Option<&str>, sets: &[String]) -> anyhow::Result<()> {
    if let Some(p) = preset {
        s.apply_preset(p)?;
    }
    s.set_all(sets)?;
    if !sets.is_empty() {
        s.description = format!("{} [changed: {}]", s.description, sets.join(", "));
    }
    validate(s)?;
    Ok(())
}

/// The built-in scenario of that name (`fig10`), if there is one.
pub fn named(name: &str) -> Option<&'static str> {
    BUILT_IN.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}
