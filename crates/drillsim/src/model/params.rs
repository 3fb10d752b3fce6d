//! The validated parameter set: a scenario that passed [`crate::scenario::validate`],
//! with the quantities every part of the model derives from it computed once.
//!
//! This is the only way into the model: [`super::Drillstring`], the drives' designs and
//! the observer take a [`Params`], and a `Params` exists only for a scenario without
//! problems. Its fields are private, so it cannot be changed after validation; change
//! the [`Scenario`] and validate again.

use super::geometry::{self, SectionKind, Segment};
use super::{layers_of, Layer};
use crate::scenario::{Scenario, ScenarioError};

/// A validated scenario and its derived quantities (read the scenario's fields through
/// `Deref`).
#[derive(Clone, Debug)]
pub struct Params {
    scenario: Scenario,
    segments: Vec<Segment>,
    layers: Vec<Layer>,
    top_node_inertia_kg_m2: f64,
    surface_inertia_kg_m2: f64,
    well_path: crate::well::WellPath,
}

impl Params {
    /// Validates `scenario` and derives the segments, the formation layers and the
    /// surface inertias. The error lists every problem found
    /// ([`ScenarioError::Problems`] when there is more than one).
    pub fn new(scenario: Scenario) -> Result<Self, ScenarioError> {
        crate::scenario::validate(&scenario)?;
        let segments = geometry::segments(&scenario);
        let layers = layers_of(&scenario)?;
        let well_path = scenario.well.path()?;
        let drive = scenario.motor.drive_inertia();
        let top_node_inertia_kg_m2 = segments[0].inertia_kg_m2 + drive;
        let surface_inertia_kg_m2 = segments
            .iter()
            .filter(|g| g.section == SectionKind::Kelly)
            .map(|g| g.inertia_kg_m2)
            .sum::<f64>()
            + drive;
        Ok(Params {
            scenario,
            segments,
            layers,
            top_node_inertia_kg_m2,
            surface_inertia_kg_m2,
            well_path,
        })
    }

    /// The scenario as validated.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The lumped segments, top (kelly) to bottom (last collar segment).
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// The formation layers: `[rock]` first, then each `[[rock.layer]]`.
    pub fn layers(&self) -> &[Layer] {
        &self.layers
    }

    /// Inertia of the model's top torsional node: the first kelly segment, the rotary
    /// table and the motor's rotor through the gear (J_r + n² J_m) (kg m²).
    pub fn top_node_inertia_kg_m2(&self) -> f64 {
        self.top_node_inertia_kg_m2
    }

    /// The well path (vertical unless the scenario gives a survey).
    pub fn well_path(&self) -> &crate::well::WellPath {
        &self.well_path
    }

    /// Measured depth in the hole (from the rotary table) of the middle of segment `k`
    /// (m); negative for the kelly, above the table.
    pub fn segment_mid_md_m(&self, k: usize) -> f64 {
        let g = &self.segments[k];
        g.top_m - self.scenario.string.kelly.length_m + 0.5 * g.length_m
    }

    /// The surface as one body for the reduced models of the LQR: every kelly segment,
    /// the table and the geared rotor (kg m²). Equals the top node's inertia when the
    /// kelly is one segment.
    pub fn surface_inertia_kg_m2(&self) -> f64 {
        self.surface_inertia_kg_m2
    }
}

impl std::ops::Deref for Params {
    type Target = Scenario;
    fn deref(&self) -> &Scenario {
        &self.scenario
    }
}

impl TryFrom<Scenario> for Params {
    type Error = ScenarioError;
    fn try_from(s: Scenario) -> Result<Self, ScenarioError> {
        Params::new(s)
    }
}
