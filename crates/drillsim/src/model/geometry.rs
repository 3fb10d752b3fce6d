//! Lumped segments of the string (SPEC §1): per-segment mass, inertia, stiffness,
//! Kelvin–Voigt damping and mud coefficients (App. B).

use crate::scenario::{Material, Mud, StringSpec, Well};
use serde::Serialize;
use std::f64::consts::PI;

pub use crate::scenario::SectionKind;

/// One lumped segment: its mass and inertia sit at its top node, its compliance below.
#[derive(Clone, Debug, Serialize)]
pub struct Segment {
    /// What the segment's section is (kelly, pipe, collar).
    pub section: SectionKind,
    /// The section's name (`pipe`, `collar`, or a listed section's own).
    pub section_name: String,
    /// 1-based index within its section.
    pub index: usize,
    /// Distance of the segment's top below the top of the kelly (m).
    pub top_m: f64,
    /// Segment length (m).
    pub length_m: f64,
    /// Outer radius (m).
    pub outer_radius_m: f64,
    /// Inner radius (m).
    pub inner_radius_m: f64,
    /// Radius at which the segment touches the wall (m): its tool joints', else its body's.
    pub contact_radius_m: f64,
    /// Young's modulus of its material (Pa).
    pub youngs_modulus_pa: f64,
    /// Shear modulus of its material (Pa).
    pub shear_modulus_pa: f64,
    /// Density of its material (kg/m³).
    pub density_kg_m3: f64,
    /// Steel cross section (m²).
    pub area_m2: f64,
    /// Polar moment of area J (m⁴).
    pub polar_moment_m4: f64,
    /// Mass (kg).
    pub mass_kg: f64,
    /// Polar inertia (kg m²).
    pub inertia_kg_m2: f64,
    /// Axial stiffness E A / dx (N/m).
    pub axial_stiffness_n_m: f64,
    /// Torsional stiffness G J / dx (N m/rad).
    pub torsional_stiffness_n_m_rad: f64,
    /// Axial Kelvin–Voigt damping (N s/m).
    pub axial_damping_n_s_m: f64,
    /// Torsional Kelvin–Voigt damping (N m s/rad).
    pub torsional_damping_n_m_s_rad: f64,
    /// Buoyed weight (N), positive down.
    pub weight_n: f64,
    /// B2 coefficient α_a ρ_m π (r_w + r_o) dx / 4 (N s²/m²); 0 for the kelly.
    pub annulus_drag: f64,
    /// B3 coefficient α_p ρ_m π r_i dx / 4 (N s²/m²).
    pub bore_drag: f64,
    /// B4 coefficient 2π μ_e r_o³ dx / (r_w − r_o) (N m s/rad); 0 for the kelly.
    pub mud_torque: f64,
    /// Cross sections the mud flows through: bore π r_i², annulus π (r_w² − r_o²) (m²).
    pub bore_area_m2: f64,
    /// Annulus cross section π (r_w² − r_o²) (m²).
    pub annulus_area_m2: f64,
}

impl Segment {
    /// "kelly 1", "pipe 3", ...: the name in element and state names.
    pub fn label(&self) -> String {
        format!("{} {}", self.section_name, self.index)
    }
}

/// The string as lumped segments, top to bottom: each section of
/// [`crate::scenario::StringSpec::sections`] cut into its segment count.
pub(crate) fn segments(
    string: &StringSpec,
    material: &Material,
    well: &Well,
    mud: &Mud,
) -> Vec<Segment> {
    let m = material;
    let mut out = vec![];
    let mut top = 0.0;
    let kelly = string.kelly.length_m;
    for sec in string.sections(material) {
        let kind = sec.kind;
        let (length, od, id, n) = (
            sec.length_m,
            sec.outer_diameter_m,
            sec.inner_diameter_m,
            sec.segments,
        );
        let (e, g_mod, rho) = (
            sec.youngs_modulus_pa,
            sec.shear_modulus_pa,
            sec.density_kg_m3,
        );
        let buoyancy = 1.0 - mud.density_kg_m3 / rho;
        let (ro, ri) = (0.5 * od, 0.5 * id);
        let area = PI / 4.0 * (od * od - id * id);
        let jp = PI / 32.0 * (od.powi(4) - id.powi(4));
        let dx = length / n as f64;
        let dx_ref = length / sec.reference_segments;
        // c = 2ζ√(k m) on the reference segment, scaled so the section's total damping
        // does not change with the segment count (SPEC §3).
        let c_ax = 2.0 * m.damping_ratio * area * (e * rho).sqrt() * dx_ref / dx;
        let c_tor = 2.0 * m.damping_ratio * jp * (g_mod * rho).sqrt() * dx_ref / dx;
        for j in 0..n as usize {
            // The hole around the segment's middle (measured depth from the rotary table).
            let rw = 0.5
                * if kind.in_hole() {
                    well.hole_at(top - kelly + 0.5 * dx).diameter_m
                } else {
                    well.wellbore_diameter_m
                };
            let mass = rho * area * dx;
            let g = well.gravity_m_s2;
            out.push(Segment {
                section: kind,
                section_name: sec.name.clone(),
                index: j + 1,
                top_m: top,
                length_m: dx,
                outer_radius_m: ro,
                inner_radius_m: ri,
                contact_radius_m: 0.5 * sec.contact_diameter_m,
                youngs_modulus_pa: e,
                shear_modulus_pa: g_mod,
                density_kg_m3: rho,
                area_m2: area,
                polar_moment_m4: jp,
                mass_kg: mass,
                inertia_kg_m2: rho * jp * dx,
                axial_stiffness_n_m: e * area / dx,
                torsional_stiffness_n_m_rad: g_mod * jp / dx,
                axial_damping_n_s_m: c_ax,
                torsional_damping_n_m_s_rad: c_tor,
                weight_n: mass * g * if kind.in_hole() { buoyancy } else { 1.0 },
                annulus_drag: if kind.in_hole() {
                    mud.friction_factor_annulus * mud.density_kg_m3 * PI * (rw + ro) * dx / 4.0
                } else {
                    0.0
                },
                bore_drag: mud.friction_factor_bore * mud.density_kg_m3 * PI * ri * dx / 4.0,
                mud_torque: if kind.in_hole() {
                    2.0 * PI * mud.viscosity_pa_s * ro.powi(3) / (rw - ro) * dx
                } else {
                    0.0
                },
                bore_area_m2: PI * ri * ri,
                annulus_area_m2: PI * (rw * rw - ro * ro),
            });
            top += dx;
        }
    }
    out
}

/// Where the middle of the drill pipe lies on a chain of `segs` (node k is the top of
/// segment k): the node k above it and the fraction f of segment k's length below that
/// node. The two-mode LQR's middle node (`controllers::lqr::two_mode_params`).
pub fn middle_of_pipe(segs: &[Segment]) -> (usize, f64) {
    let pipe: Vec<(usize, &Segment)> = segs
        .iter()
        .enumerate()
        .filter(|(_, g)| g.section == SectionKind::Pipe)
        .collect();
    let Some(&(first, top)) = pipe.first() else {
        return (0, 0.0);
    };
    let length: f64 = pipe.iter().map(|(_, g)| g.length_m).sum();
    let mid = top.top_m + length / 2.0;
    for &(k, g) in &pipe {
        if mid <= g.top_m + g.length_m {
            return (k, ((mid - g.top_m) / g.length_m).clamp(0.0, 1.0));
        }
    }
    (first, 0.5)
}
