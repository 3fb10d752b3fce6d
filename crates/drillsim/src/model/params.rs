//! The validated parameter set: a scenario that passed [`crate::scenario::validate`],
//! with the quantities every part of the model derives from it computed once.
//!
//! This is the only way into the model: [`super::Drillstring`], the drives' designs and
//! the observer take a [`Params`], and a `Params` exists only for a scenario without
//! problems. Its fields are private, so it cannot be changed after validation: a changed
//! set is made by [`Params::changed`], which validates again.
//!
//! Below the front ends the library reads parameters only through a `Params`: each
//! section by its accessor (the validated section), and what a section encodes for the
//! file's sake decoded here once ([`MotorLimits`], [`Params::observer_inputs`]). The
//! scenario itself ([`Params::scenario`]) is for the front ends, which write it back out.

use super::geometry::{self, SectionKind, Segment};
use super::{layers_of, Layer};
use crate::bitlaws::{BitRock, FitSet, Fittable};
use crate::drives::ChannelId;
use crate::scenario::{self as file, Scenario, ScenarioError};

/// The motor's limits, decoded from the file's "0 means none".
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotorLimits {
    /// Armature current limit (A), if any.
    pub current_a: Option<f64>,
    /// Armature voltage limit (V), if any.
    pub voltage_v: Option<f64>,
}

/// Section accessors: the validated sections of the scenario, read-only.
macro_rules! sections {
    ($($(#[$doc:meta])* $name:ident: $ty:ty;)*) => {
        impl Params {
            $(
                $(#[$doc])*
                #[inline]
                pub fn $name(&self) -> &$ty {
                    &self.scenario.$name
                }
            )*
        }
    };
}

sections! {
    /// The string's sections and segment counts.
    string: file::StringSpec;
    /// The string's default material.
    material: file::Material;
    /// The well: gravity, survey, hole sections.
    well: file::Well;
    /// The rig: derrick, swivel.
    rig: file::Rig;
    /// The bit.
    bit: file::Bit;
    /// The rock, its law and its layers.
    rock: file::Rock;
    /// The mud.
    mud: file::Mud;
    /// The top-drive motor (its limits decoded: [`Params::motor_limits`]).
    motor: file::Motor;
    /// The operating point.
    operation: file::Operation;
    /// The top drive's controller.
    drive: file::DriveSpec;
    /// What the drive measures.
    measurement: file::Measurement;
    /// The initial state.
    initial: file::Initial;
    /// Integration and output.
    simulation: file::Simulation;
    /// The autodriller.
    autodriller: file::Autodriller;
    /// The observer (its inputs decoded: [`Params::observer_inputs`]).
    observer: file::ObserverSpec;
}

/// A validated scenario and its derived quantities (each section through its accessor).
#[derive(Clone, Debug)]
pub struct Params {
    scenario: Scenario,
    motor_limits: MotorLimits,
    observer_inputs: Vec<ChannelId>,
    observer_start: (BitRock, FitSet),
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
        let segments = geometry::segments(
            &scenario.string,
            &scenario.material,
            &scenario.well,
            &scenario.mud,
        );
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
        let motor_limits = MotorLimits {
            current_a: Some(scenario.motor.current_limit_a).filter(|&a| a > 0.0),
            voltage_v: Some(scenario.motor.voltage_limit_v).filter(|&v| v > 0.0),
        };
        // Validation checked every name against the channel list.
        let observer_inputs = scenario
            .observer
            .inputs
            .iter()
            .filter_map(|name| ChannelId::from_name(name))
            .collect();
        let observer_start = observer_start(&scenario)?;
        Ok(Params {
            scenario,
            motor_limits,
            observer_inputs,
            observer_start,
            segments,
            layers,
            top_node_inertia_kg_m2,
            surface_inertia_kg_m2,
            well_path,
        })
    }

    /// The scenario as validated: for the front ends, which write it out or show it. The
    /// library reads the sections through their accessors.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// A changed parameter set: `edit` changes a copy of the scenario, which is validated
    /// again (the derived quantities follow).
    pub fn changed(&self, edit: impl FnOnce(&mut Scenario)) -> Result<Params, ScenarioError> {
        let mut s = self.scenario.clone();
        edit(&mut s);
        Params::new(s)
    }

    /// The scenario's name.
    pub fn name(&self) -> &str {
        &self.scenario.name
    }

    /// Set-point changes over time, in order of time.
    pub fn schedule(&self) -> &[file::ScheduleEntry] {
        &self.scenario.schedule
    }

    /// The motor's current and voltage limits.
    pub fn motor_limits(&self) -> MotorLimits {
        self.motor_limits
    }

    /// The autodriller's own WOB set point, if it has one (the file's 0 means the
    /// operation's `wob_n`).
    pub fn autodriller_wob_n(&self) -> Option<f64> {
        Some(self.scenario.autodriller.wob_n).filter(|&w| w > 0.0)
    }

    /// The channels the observer reads, in the scenario's order.
    pub fn observer_inputs(&self) -> &[ChannelId] {
        &self.observer_inputs
    }

    /// Whether the observer's estimates feed a drive (the initial one or a scheduled one).
    pub fn observer_feeds_drive(&self) -> bool {
        self.scenario.observer_feeds_drive()
    }

    /// The law the observer starts from and the parameters it fits: the `[rock]` law with
    /// each fitted parameter at its start value (`[observer]`'s `fit_parameters`,
    /// `initial_values`, `initial_scale` and, under the paper's law,
    /// `initial_friction_mu0`/`_alpha`), decoded here once.
    pub fn observer_start(&self) -> (BitRock, FitSet) {
        self.observer_start
    }

    /// Whether the observer reads `channel`.
    pub fn observer_reads(&self, channel: ChannelId) -> bool {
        self.observer_inputs.contains(&channel)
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

impl TryFrom<Scenario> for Params {
    type Error = ScenarioError;
    fn try_from(s: Scenario) -> Result<Self, ScenarioError> {
        Params::new(s)
    }
}

/// [`Params::observer_start`] of a validated scenario (the validation checked the names, the
/// counts and the ranges; a failure here is one it let through, named all the same).
fn observer_start(s: &Scenario) -> Result<(BitRock, FitSet), ScenarioError> {
    let o = &s.observer;
    let invalid = |field: &str, value: String, rule: String| ScenarioError::Invalid {
        field: field.into(),
        value,
        rule,
    };
    let mut law = super::bit_rock_of(&s.rock, &s.bit);
    let fit = FitSet::of_scenario(law.fit_parameters(), &o.fit_parameters).map_err(|rule| {
        invalid(
            "observer.fit_parameters",
            format!("{:?}", o.fit_parameters),
            rule,
        )
    })?;
    if !o.initial_values.is_empty() && o.initial_values.len() != fit.len {
        return Err(invalid(
            "observer.initial_values",
            format!("{:?}", o.initial_values),
            format!(
                "{} values for the {} fitted parameters: give one per name of observer.fit_parameters, or none",
                o.initial_values.len(),
                fit.len
            ),
        ));
    }
    let names = law.fit_parameters();
    for (k, &i) in fit.indices().iter().enumerate() {
        // The old keys of the paper's law keep their meaning: > 0 is given.
        let legacy = match names[i].name {
            "rock.friction_mu0" => o.initial_friction_mu0,
            "rock.friction_alpha" => o.initial_friction_alpha,
            _ => 0.0,
        };
        let given = o.initial_values.get(k).copied().unwrap_or(0.0);
        let value = if given > 0.0 {
            given
        } else if legacy > 0.0 {
            legacy
        } else if o.initial_scale == 1.0 {
            law.fit_parameter(i)
        } else {
            law.fit_parameter(i) * o.initial_scale
        };
        law.set_fit_parameter(i, value);
    }
    Ok((law, fit))
}
