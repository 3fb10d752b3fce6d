//! The string: the kelly, then the sections in the hole from the top down. Either the
//! paper's shorthand (`[string.pipe]` and `[string.collar]`, the pipe's length following
//! from the depth) or a list of any sections (`[[string.section]]`), each with its own
//! diameters, material and segmenting. [`StringSpec::sections`] turns either into one list
//! of [`ResolvedSection`]s, the only form the model reads.

use super::Material;
use serde::{Deserialize, Serialize};

/// One section of the string (kelly or collar): length, diameters and segment count.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Section {
    /// Length (m).
    pub length_m: f64,
    /// Outer diameter (m).
    pub outer_diameter_m: f64,
    /// Inner diameter (m).
    pub inner_diameter_m: f64,
    /// Number of lumped segments (≥ 1).
    pub segments: u32,
}

/// The drill pipe: its length follows from the depth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PipeSection {
    /// Outer diameter (m).
    pub outer_diameter_m: f64,
    /// Inner diameter (m).
    pub inner_diameter_m: f64,
    /// Number of lumped segments (≥ 1).
    pub segments: u32,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
/// The string: the kelly, then drill pipe and drill collars (the shorthand) or a list of
/// sections, top to bottom.
pub struct StringSpec {
    /// Measured depth of the bit = the length of the string in the hole, the kelly not
    /// counted (m); sets the pipe length of the shorthand, or the listed section without a
    /// length.
    pub depth_m: f64,
    /// The kelly.
    #[serde(deserialize_with = "partial::kelly")]
    pub kelly: Section,
    /// The drill pipe.
    #[serde(deserialize_with = "partial::pipe")]
    pub pipe: PipeSection,
    /// The drill collars.
    #[serde(deserialize_with = "partial::collar")]
    pub collar: Section,
    /// The sections in the hole, top down, instead of `pipe` and `collar`
    /// (`[[string.section]]`); empty for the shorthand.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub section: Vec<StringSection>,
}

/// The string's sections accept partial tables: a `[string.collar]` with only `length_m`
/// keeps the default diameters and segment count (every table of a scenario is optional
/// field by field).
mod partial {
    use super::{PipeSection, Section, StringSpec};
    use serde::{Deserialize, Deserializer};

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct PartialSection {
        length_m: Option<f64>,
        outer_diameter_m: Option<f64>,
        inner_diameter_m: Option<f64>,
        segments: Option<u32>,
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct PartialPipe {
        outer_diameter_m: Option<f64>,
        inner_diameter_m: Option<f64>,
        segments: Option<u32>,
    }

    fn merge(p: PartialSection, d: Section) -> Section {
        Section {
            length_m: p.length_m.unwrap_or(d.length_m),
            outer_diameter_m: p.outer_diameter_m.unwrap_or(d.outer_diameter_m),
            inner_diameter_m: p.inner_diameter_m.unwrap_or(d.inner_diameter_m),
            segments: p.segments.unwrap_or(d.segments),
        }
    }

    pub fn kelly<'de, D: Deserializer<'de>>(d: D) -> Result<Section, D::Error> {
        Ok(merge(
            PartialSection::deserialize(d)?,
            StringSpec::default().kelly,
        ))
    }

    pub fn collar<'de, D: Deserializer<'de>>(d: D) -> Result<Section, D::Error> {
        Ok(merge(
            PartialSection::deserialize(d)?,
            StringSpec::default().collar,
        ))
    }

    pub fn pipe<'de, D: Deserializer<'de>>(d: D) -> Result<PipeSection, D::Error> {
        let p = PartialPipe::deserialize(d)?;
        let def = StringSpec::default().pipe;
        Ok(PipeSection {
            outer_diameter_m: p.outer_diameter_m.unwrap_or(def.outer_diameter_m),
            inner_diameter_m: p.inner_diameter_m.unwrap_or(def.inner_diameter_m),
            segments: p.segments.unwrap_or(def.segments),
        })
    }
}

impl Default for StringSpec {
    fn default() -> Self {
        StringSpec {
            depth_m: 4200.0,
            kelly: Section {
                length_m: 15.0,
                outer_diameter_m: 0.379,
                inner_diameter_m: 0.0825,
                segments: 1,
            },
            pipe: PipeSection {
                outer_diameter_m: 0.101,
                inner_diameter_m: 0.0848,
                segments: 10,
            },
            collar: Section {
                length_m: 200.0,
                outer_diameter_m: 0.171,
                inner_diameter_m: 0.0571,
                segments: 10,
            },
            section: vec![],
        }
    }
}

impl StringSpec {
    /// The pipe's length (m): the depth less the collars for the shorthand, the pipe
    /// sections' total for a list.
    pub fn pipe_length_m(&self) -> f64 {
        if self.is_listed() {
            return (0..self.section.len())
                .filter(|&k| self.section[k].kind == SectionKind::Pipe)
                .map(|k| self.listed_length_m(k))
                .sum();
        }
        self.depth_m - self.collar.length_m
    }
}

/// What a section is to the model and its analyses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SectionKind {
    /// The kelly, above the rotary table (`[string.kelly]` only).
    Kelly,
    /// Drill pipe, heavy-weight pipe: the long line between the surface and the BHA (the
    /// torsional wave's travel time, the reduced models' spring).
    #[default]
    Pipe,
    /// The bottom-hole assembly: collars, jars, stabilisers, MWD/LWD tools (the reduced
    /// models' lumped inertia, the observer's rigid BHA).
    Collar,
}

impl SectionKind {
    /// The kind's name as the scenario spells it.
    pub fn name(self) -> &'static str {
        match self {
            SectionKind::Kelly => "kelly",
            SectionKind::Pipe => "pipe",
            SectionKind::Collar => "collar",
        }
    }
    /// The kelly is in the rig, above the rotary table: no annulus, no mud torque, no
    /// buoyancy.
    pub fn in_hole(self) -> bool {
        self != SectionKind::Kelly
    }
}

/// A section's material: the scenario's `[material]` (steel by default), a named alloy,
/// or one given by its moduli and density.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MaterialName {
    /// The scenario's `[material]` (the paper's steel unless changed).
    #[default]
    Steel,
    /// Aluminium drill pipe (ISO 15546 alloys): E 71 GPa, G 26.7 GPa, ρ 2780 kg/m³.
    Aluminium,
    /// Titanium drill pipe (Ti-6Al-4V): E 114 GPa, G 44 GPa, ρ 4430 kg/m³.
    Titanium,
    /// The section's own `youngs_modulus_pa`, `shear_modulus_pa` and `density_kg_m3`,
    /// all three required.
    Custom,
}

impl MaterialName {
    /// E, G and ρ of the named material; `steel` is the scenario's `[material]`, `custom`
    /// has none of its own.
    pub fn moduli(self, steel: &Material) -> Option<(f64, f64, f64)> {
        match self {
            MaterialName::Steel => Some((
                steel.youngs_modulus_pa,
                steel.shear_modulus_pa,
                steel.density_kg_m3,
            )),
            MaterialName::Aluminium => Some((71e9, 26.7e9, 2780.0)),
            MaterialName::Titanium => Some((114e9, 44e9, 4430.0)),
            MaterialName::Custom => None,
        }
    }
}

/// One section of the string in the hole (`[[string.section]]`, listed from the top down).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StringSection {
    /// The section's name (unique): element and state names, the tables.
    pub name: String,
    /// `pipe` (drill pipe, heavy-weight pipe) or `collar` (a BHA component); every pipe
    /// section lies above every collar section.
    #[serde(default)]
    pub kind: SectionKind,
    /// Length (m). One section may leave it out: it fills the string to `string.depth_m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length_m: Option<f64>,
    /// Outer diameter of the body (m).
    pub outer_diameter_m: f64,
    /// Inner diameter (m); 0 for a solid section.
    pub inner_diameter_m: f64,
    /// Outer diameter of the tool joints (m), where the string touches the wall; the body's
    /// outer diameter when left out.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tool_joint_diameter_m: Option<f64>,
    /// `steel` (the scenario's `[material]`), `aluminium`, `titanium` or `custom`.
    #[serde(default)]
    pub material: MaterialName,
    /// Young's modulus E (Pa): required for `custom`, overrides a named material's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub youngs_modulus_pa: Option<f64>,
    /// Shear modulus G (Pa): required for `custom`, overrides a named material's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shear_modulus_pa: Option<f64>,
    /// Density ρ (kg/m³): required for `custom`, overrides a named material's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density_kg_m3: Option<f64>,
    /// Number of lumped segments; give this or `segment_length_m`, or neither for
    /// [`DEFAULT_SECTION_SEGMENTS`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub segments: Option<u32>,
    /// Target segment length (m): the section gets ⌈length / this⌉ segments.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub segment_length_m: Option<f64>,
}

/// Segments of a listed section that names neither a count nor a length: the paper's
/// lumping of each of its sections (SPEC §1).
pub const DEFAULT_SECTION_SEGMENTS: u32 = 10;

/// Segments of a section on which its material damping is defined (SPEC §3): the
/// `paper-text` lumping, 1 for the kelly, 10 for every other section. A section's total
/// damping then does not depend on its segment count.
pub const REFERENCE_SEGMENTS: [f64; 2] = [1.0, 10.0];

/// One section as the model reads it: every default applied, lengths and segment counts
/// decided.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ResolvedSection {
    /// Where it is in the scenario (`string.pipe`, `string.section[2]`): error messages.
    pub field: String,
    /// The section's name: `kelly`, `pipe`, `collar` for the shorthand.
    pub name: String,
    /// What the section is.
    pub kind: SectionKind,
    /// Length (m).
    pub length_m: f64,
    /// Outer diameter (m).
    pub outer_diameter_m: f64,
    /// Inner diameter (m).
    pub inner_diameter_m: f64,
    /// Diameter at which the string touches the wall (m): the tool joints', else the body's.
    pub contact_diameter_m: f64,
    /// Young's modulus (Pa).
    pub youngs_modulus_pa: f64,
    /// Shear modulus (Pa).
    pub shear_modulus_pa: f64,
    /// Density (kg/m³).
    pub density_kg_m3: f64,
    /// Lumped segments.
    pub segments: u32,
    /// Segments of the lumping the material damping is defined on (SPEC §3).
    pub reference_segments: f64,
}

impl StringSection {
    /// E, G and ρ: the named material's, each overridden where the section gives one.
    /// `None` for a value neither gives (a `custom` material without it).
    pub fn moduli(&self, steel: &Material) -> (Option<f64>, Option<f64>, Option<f64>) {
        let named = self.material.moduli(steel);
        (
            self.youngs_modulus_pa.or(named.map(|m| m.0)),
            self.shear_modulus_pa.or(named.map(|m| m.1)),
            self.density_kg_m3.or(named.map(|m| m.2)),
        )
    }

    /// The segment count: given, from the target length, or the default.
    pub fn segment_count(&self, length_m: f64) -> u32 {
        match (self.segments, self.segment_length_m) {
            (Some(n), _) => n,
            (None, Some(dx)) if dx > 0.0 && length_m.is_finite() => {
                (length_m / dx).ceil().clamp(1.0, u32::MAX as f64) as u32
            }
            _ => DEFAULT_SECTION_SEGMENTS,
        }
    }
}

impl StringSpec {
    /// Whether the string is given as a list of sections rather than the shorthand.
    pub fn is_listed(&self) -> bool {
        !self.section.is_empty()
    }

    /// The length of the listed section `k` (m): its own, or for the one without a length
    /// the depth less the others.
    pub fn listed_length_m(&self, k: usize) -> f64 {
        self.section[k].length_m.unwrap_or_else(|| {
            self.depth_m - self.section.iter().filter_map(|s| s.length_m).sum::<f64>()
        })
    }

    /// The sections top down: the kelly, then the pipe and collars of the shorthand or the
    /// listed sections. Assumes a validated scenario (a missing modulus reads as NaN).
    pub fn sections(&self, material: &Material) -> Vec<ResolvedSection> {
        let steel = (
            material.youngs_modulus_pa,
            material.shear_modulus_pa,
            material.density_kg_m3,
        );
        let shorthand = |field: &str, kind: SectionKind, length: f64, od: f64, id: f64, n: u32| {
            ResolvedSection {
                field: field.into(),
                name: kind.name().into(),
                kind,
                length_m: length,
                outer_diameter_m: od,
                inner_diameter_m: id,
                contact_diameter_m: od,
                youngs_modulus_pa: steel.0,
                shear_modulus_pa: steel.1,
                density_kg_m3: steel.2,
                segments: n,
                reference_segments: REFERENCE_SEGMENTS[usize::from(kind.in_hole())],
            }
        };
        let k = &self.kelly;
        let mut out = vec![shorthand(
            "string.kelly",
            SectionKind::Kelly,
            k.length_m,
            k.outer_diameter_m,
            k.inner_diameter_m,
            k.segments,
        )];
        if !self.is_listed() {
            let (p, c) = (&self.pipe, &self.collar);
            out.push(shorthand(
                "string.pipe",
                SectionKind::Pipe,
                self.pipe_length_m(),
                p.outer_diameter_m,
                p.inner_diameter_m,
                p.segments,
            ));
            out.push(shorthand(
                "string.collar",
                SectionKind::Collar,
                c.length_m,
                c.outer_diameter_m,
                c.inner_diameter_m,
                c.segments,
            ));
            return out;
        }
        for (i, s) in self.section.iter().enumerate() {
            let length = self.listed_length_m(i);
            let (e, g, rho) = s.moduli(material);
            out.push(ResolvedSection {
                field: format!("string.section[{i}]"),
                name: s.name.clone(),
                kind: s.kind,
                length_m: length,
                outer_diameter_m: s.outer_diameter_m,
                inner_diameter_m: s.inner_diameter_m,
                contact_diameter_m: s.tool_joint_diameter_m.unwrap_or(s.outer_diameter_m),
                youngs_modulus_pa: e.unwrap_or(f64::NAN),
                shear_modulus_pa: g.unwrap_or(f64::NAN),
                density_kg_m3: rho.unwrap_or(f64::NAN),
                segments: s.segment_count(length),
                reference_segments: REFERENCE_SEGMENTS[1],
            });
        }
        out
    }
}
