//! Which scenario fields set a model state, for the errors that name one (a step that
//! collapses on a state, a state that blows up or runs away): the user reads the field to
//! change, not only the element's name.

/// The scenario fields behind the state (or element) called `name` in the plan
/// (`"inertia [bit]"`, `"torsional spring [pipe 3]"`, `"rock stiffness"`); empty where none
/// is known.
pub fn fields_of(name: &str) -> Vec<String> {
    let owned = |v: &[&str]| v.iter().map(|f| f.to_string()).collect::<Vec<_>>();
    if let Some((kind, label)) = name.strip_suffix(']').and_then(|n| n.rsplit_once(" [")) {
        // "pipe 3", "drill pipe 3": the section's name is the label less its index.
        let (section, indexed) = match label.rsplit_once(' ') {
            Some((name, k)) if k.parse::<usize>().is_ok() => (name, true),
            _ => (label, false),
        };
        if section == "bit" {
            return owned(match kind {
                "inertia" => &["bit.polar_inertia_kg_m2", "bit.mass_kg", "bit.diameter_m"],
                "mass" => &["bit.mass_kg"],
                _ => &[],
            });
        }
        if !["kelly", "pipe", "collar"].contains(&section) {
            if !indexed {
                return vec![];
            }
            // A listed section's fields are found by its name.
            return vec![format!(
                "the [[string.section]] named \"{section}\" (its outer_diameter_m, inner_diameter_m, material, length_m, segments)"
            )];
        }
        let tube = |field: &str| format!("string.{section}.{field}");
        let mut fields = vec![
            tube("outer_diameter_m"),
            tube("inner_diameter_m"),
            tube("segments"),
        ];
        if section != "pipe" {
            fields.push(tube("length_m"));
        }
        let material: &[&str] = match kind {
            "inertia" | "mass" => &["material.density_kg_m3"],
            "torsional spring" => &["material.shear_modulus_pa"],
            "axial spring" => &["material.youngs_modulus_pa"],
            _ => &[],
        };
        fields.extend(owned(material));
        // The top node carries the rotary table and motor, and the swivel.
        if label == "kelly 1" {
            fields.extend(owned(match kind {
                "inertia" => &[
                    "motor.table_inertia_kg_m2",
                    "motor.rotor_inertia_kg_m2",
                    "motor.gear_ratio",
                ],
                "mass" => &["rig.swivel_mass_kg"],
                _ => &[],
            }));
        }
        return fields;
    }
    owned(match name {
        "rock stiffness" => &["rock.contact_stiffness_n_m", "rock.contact_damping_n_s_m"],
        "derrick spring" => &["rig.derrick_stiffness_n_m"],
        "armature inductance" => &[
            "motor.inductance_h",
            "motor.resistance_ohm",
            "drive.current_loop_rad_s",
        ],
        "STRS virtual spring" => &["drive.stiffness_n_m_rad", "drive.damping_n_m_s_rad"],
        // Critically damped at ω_c on the top node's inertia.
        "recorded speed coupling spring" => &[
            "motor.table_inertia_kg_m2",
            "motor.rotor_inertia_kg_m2",
            "motor.gear_ratio",
        ],
        "rock face offset" => &[
            "rock.rgd_yield_damping_n_s_m",
            "rock.rgd_intrinsic_energy_pa",
            "rock.rgd_cutting_ratio",
            "rock.rgd_blades",
            "rock.contact_stiffness_n_m",
        ],
        _ => &[],
    })
}

/// `name`, and the fields behind it where known: `inertia [bit] (set by
/// bit.polar_inertia_kg_m2, bit.mass_kg, bit.diameter_m)`.
pub fn describe(name: &str) -> String {
    let fields = fields_of(name);
    if fields.is_empty() {
        name.to_string()
    } else {
        format!("{name} (set by {})", fields.join(", "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A listed section's state names the section by its name, spaces and all; a
    /// shorthand one its table.
    #[test]
    fn listed_sections_are_named_by_their_name() {
        let f = fields_of("torsional spring [drill pipe 3]");
        assert_eq!(f.len(), 1);
        assert!(
            f[0].contains("[[string.section]] named \"drill pipe\""),
            "{f:?}"
        );
        assert!(fields_of("torsional spring [pipe 3]")
            .contains(&"string.pipe.outer_diameter_m".to_string()));
        assert!(fields_of("inertia [collar joints 2]")[0].contains("\"collar joints\""));
    }

    /// Every state of the default model that a stiffness, an inertia or a rate sets has its
    /// fields, and each field named is one the scenario has.
    #[test]
    fn the_states_name_real_fields() {
        let s = crate::scenario::Scenario::default();
        let m = crate::model::Drillstring::new(&s).unwrap();
        let root = toml::Value::try_from(&s).unwrap();
        let has = |path: &str| {
            let mut node = &root;
            path.split('.').all(|k| match node.get(k) {
                Some(v) => {
                    node = v;
                    true
                }
                None => false,
            })
        };
        for i in 0..m.n_states() {
            let name = m.plan().state_name(i);
            let fields = fields_of(name);
            let physical = [
                "inertia [",
                "mass [",
                "spring [",
                "rock stiffness",
                "armature",
            ]
            .iter()
            .any(|k| name.contains(k));
            assert!(!physical || !fields.is_empty(), "{name}: no fields");
            for f in &fields {
                // drive.* fields belong to drives that have them (not the default's).
                assert!(f.starts_with("drive.") || has(f), "{name}: {f} is no field");
            }
        }
        assert!(describe("inertia [bit]").contains("bit.polar_inertia_kg_m2"));
    }
}
