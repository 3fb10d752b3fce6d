//! The well: its path (a survey, inline or from a CSV file), its hole sections (casing and
//! open hole, each with its diameter and friction factors) and gravity. A vertical hole of
//! one diameter is the default: the paper's well.

use crate::well::{read_csv, Station, WellPath};
use serde::{Deserialize, Serialize};
use std::path::Path;

use super::ScenarioError;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
/// The well.
pub struct Well {
    /// Diameter of the open hole, below the last `[[well.hole]]` section (m).
    pub wellbore_diameter_m: f64,
    /// Gravitational acceleration g (m/s²).
    pub gravity_m_s2: f64,
    /// The survey: stations of measured depth, inclination and azimuth, interpolated by
    /// minimum curvature; empty (and no `survey_file`) for a vertical well.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub survey: Vec<Station>,
    /// A CSV survey (columns md, inclination, azimuth by name), instead of `survey`; a
    /// relative path is relative to the scenario file.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub survey_file: Option<String>,
    /// Dynamic (sliding) friction factor between the string and the open hole.
    pub friction_factor: f64,
    /// Static friction factor of the open hole (breakaway); the dynamic one if left out.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub static_friction_factor: Option<f64>,
    /// The sliding speed over which friction falls from static to dynamic (m/s).
    pub stribeck_velocity_m_s: f64,
    /// The sliding speed below which the wall friction is regularised to viscous (m/s):
    /// the string's contact points creep rather than stick (docs/model.md).
    pub friction_regularisation_m_s: f64,
    /// Cased (or otherwise distinct) hole sections from the top down, each to its bottom
    /// depth; the open hole continues below the last.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub hole: Vec<HoleSection>,
}

impl Default for Well {
    fn default() -> Self {
        Well {
            wellbore_diameter_m: 0.2,
            gravity_m_s2: 9.81,
            survey: vec![],
            survey_file: None,
            friction_factor: 0.3,
            static_friction_factor: None,
            stribeck_velocity_m_s: 0.05,
            friction_regularisation_m_s: 1e-3,
            hole: vec![],
        }
    }
}

/// One hole section (`[[well.hole]]`): a casing from the section above (or the surface)
/// down to `bottom_md_m`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HoleSection {
    /// A name for the tables ("casing 9 5/8").
    #[serde(default)]
    pub name: String,
    /// Measured depth of its bottom (the casing shoe) (m).
    pub bottom_md_m: f64,
    /// Inner diameter (m): the casing's drift, the annulus's outer wall.
    pub diameter_m: f64,
    /// Dynamic friction factor against the string (cased hole: about 0.15–0.25).
    pub friction_factor: f64,
    /// Static friction factor; the dynamic one if left out.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub static_friction_factor: Option<f64>,
}

/// The hole at one depth: its diameter and friction factors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HoleAt {
    /// Diameter (m).
    pub diameter_m: f64,
    /// Dynamic friction factor.
    pub friction_factor: f64,
    /// Static friction factor.
    pub static_friction_factor: f64,
}

impl Well {
    /// Whether the scenario gives a survey (inline or as a file).
    pub fn has_survey(&self) -> bool {
        !self.survey.is_empty() || self.survey_file.is_some()
    }

    /// The well path: the survey (read from `survey_file` if given), or the vertical well.
    pub fn path(&self) -> Result<WellPath, ScenarioError> {
        let invalid = |field: &str, value: String, rule: String| ScenarioError::Invalid {
            field: field.into(),
            value,
            rule,
        };
        let stations = match (&self.survey_file, self.survey.is_empty()) {
            (None, true) => return Ok(WellPath::vertical()),
            (Some(_), false) => {
                return Err(invalid(
                    "well.survey_file",
                    self.survey_file.clone().unwrap_or_default(),
                    "give the survey inline (well.survey) or as a file, not both".into(),
                ))
            }
            (Some(file), true) => read_csv(Path::new(file))
                .map_err(|e| invalid("well.survey_file", file.clone(), e.to_string()))?,
            (None, false) => self.survey.clone(),
        };
        WellPath::new(&stations).map_err(|e| {
            let field = if self.survey_file.is_some() {
                "well.survey_file"
            } else {
                "well.survey"
            };
            invalid(field, format!("{} stations", stations.len()), e.to_string())
        })
    }

    /// The hole at measured depth `md_m`: the first hole section reaching below it, else
    /// the open hole.
    pub fn hole_at(&self, md_m: f64) -> HoleAt {
        let open = HoleAt {
            diameter_m: self.wellbore_diameter_m,
            friction_factor: self.friction_factor,
            static_friction_factor: self.static_friction_factor.unwrap_or(self.friction_factor),
        };
        self.hole
            .iter()
            .find(|h| md_m < h.bottom_md_m)
            .map_or(open, |h| HoleAt {
                diameter_m: h.diameter_m,
                friction_factor: h.friction_factor,
                static_friction_factor: h.static_friction_factor.unwrap_or(h.friction_factor),
            })
    }

    /// Makes a relative `survey_file` relative to the scenario file's folder `dir`.
    pub(super) fn resolve_paths(&mut self, dir: &Path) {
        if let Some(f) = &mut self.survey_file {
            crate::resolve_relative(dir, f);
        }
    }
}
