//! Static torque and drag over the well's depth: the "broomstick" chart
//! (`drillsim torque-drag`). For each friction factor of a list and each bit depth from the
//! bottom-hole assembly's length to the scenario's depth, the soft-string hook load and
//! surface torque ([`mod@crate::well::soft_string`]) for four operations: rotating on bottom,
//! rotating off bottom, tripping in and tripping out; and the tension, torque and contact
//! force along the string at the scenario's depth, at the scenario's own friction factors.
//!
//! - **The string at a shallower bit depth**: the in-hole sections with the top
//!   `depth − bit depth` metres taken off, from the top down: the pipe is shortened, the
//!   bottom-hole assembly (the first `collar` section and everything below it) never is,
//!   since the shallowest bit depth is the assembly's length.
//! - **Weights**: a section's buoyed weight per length is (ρ − ρ_mud) A g, A = π/4 (OD² −
//!   ID²); it touches the wall at half its contact diameter (the tool joints'). The bit's
//!   buoyed weight m_b g (1 − ρ_mud/ρ_steel) is a tiny element of [`BIT_ELEMENT_M`] carved
//!   out of the bottom of the last section, carrying that piece's own weight and the bit's
//!   (so its wall contact and friction are counted too, at the last section's contact
//!   radius).
//! - **Friction factors**: each factor of the list replaces the dynamic friction factor of
//!   every `[[well.hole]]` section and of the open hole; with
//!   [`Options::cased_friction_factor`] the cased sections keep that value and the list
//!   varies the open hole only. The static factors are not used: these are the sliding
//!   (or rotating) states, whose friction is the dynamic one.
//! - **Hook load**: the string's tension at the rotary table plus the kelly's weight in
//!   air and the swivel's (`rig.swivel_mass_kg`): the weight the derrick carries, as the
//!   model's derrick spring does (no mud flow, no travelling block).
//! - **Torque on bit** (rotating on bottom): the model's steady drilling at the
//!   operation's rotary speed and WOB ([`Drillstring::steady_at`]), the bit law's torque at
//!   its steady rate of penetration, held at every bit depth.

use crate::model::{Drillstring, ModelError, Params};
use crate::scenario::{Scenario, ScenarioError, SectionKind, Well};
use crate::well::{soft_string, Operation, SoftStringError, StringElement, WellPath};
use serde::Serialize;

/// The friction factors of the chart by default.
pub const DEFAULT_FRICTION_FACTORS: [f64; 4] = [0.1, 0.2, 0.3, 0.4];
/// The bit depths' step by default (m): a stand of three joints.
pub const DEFAULT_STEP_M: f64 = 30.0;
/// The most bit depths a chart computes.
pub const MAX_DEPTHS: usize = 100_000;
/// The length of the element that carries the bit's weight (m), carved out of the last
/// section's bottom.
pub const BIT_ELEMENT_M: f64 = 0.1;
/// The integration's target step along the string (m): each element gets
/// ⌈length / this⌉ RK4 steps (and the survey stations inside it cut them further).
pub const TARGET_STEP_M: f64 = 5.0;

/// What the chart computes.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[non_exhaustive]
pub struct Options {
    /// Friction factors of the chart, each 0–1, at least one.
    pub friction_factors: Vec<f64>,
    /// The cased sections' friction factor, 0–1; `None`: the list's factor everywhere.
    pub cased_friction_factor: Option<f64>,
    /// Step between bit depths (m), > 0.
    pub step_m: f64,
}

impl Options {
    /// The options from their values (checked by [`torque_drag`]).
    pub fn new(
        friction_factors: Vec<f64>,
        cased_friction_factor: Option<f64>,
        step_m: f64,
    ) -> Self {
        Options {
            friction_factors,
            cased_friction_factor,
            step_m,
        }
    }
}

impl Default for Options {
    /// [`DEFAULT_FRICTION_FACTORS`] everywhere, [`DEFAULT_STEP_M`].
    fn default() -> Self {
        Options::new(DEFAULT_FRICTION_FACTORS.to_vec(), None, DEFAULT_STEP_M)
    }
}

/// The operations of the chart.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum TdOperation {
    /// Drilling: rotating with the scenario's WOB and the steady TOB on the bit.
    RotatingOnBottom,
    /// Rotating off bottom: no load on the bit, all friction to torque.
    RotatingOffBottom,
    /// Running in hole without rotation: friction holds the string back.
    TrippingIn,
    /// Pulling out of hole without rotation: friction adds to the hook load.
    TrippingOut,
}

impl TdOperation {
    /// The four operations, in the chart's order.
    pub const ALL: [TdOperation; 4] = [
        TdOperation::RotatingOnBottom,
        TdOperation::RotatingOffBottom,
        TdOperation::TrippingIn,
        TdOperation::TrippingOut,
    ];

    /// The name in the files (`rotating-on-bottom`, …).
    pub fn name(self) -> &'static str {
        match self {
            TdOperation::RotatingOnBottom => "rotating-on-bottom",
            TdOperation::RotatingOffBottom => "rotating-off-bottom",
            TdOperation::TrippingIn => "tripping-in",
            TdOperation::TrippingOut => "tripping-out",
        }
    }

    fn soft_string(self, wob_n: f64, tob_n_m: f64) -> Operation {
        match self {
            TdOperation::RotatingOnBottom => Operation::RotatingOnBottom { wob_n, tob_n_m },
            TdOperation::RotatingOffBottom => Operation::RotatingOffBottom,
            TdOperation::TrippingIn => Operation::TrippingIn,
            TdOperation::TrippingOut => Operation::TrippingOut,
        }
    }
}

/// One line of the chart: an operation at one friction factor, over the bit depths.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[non_exhaustive]
pub struct Curve {
    /// The list's friction factor (the open hole's; every section's without
    /// [`Options::cased_friction_factor`]).
    pub friction_factor: f64,
    /// The operation.
    pub operation: TdOperation,
    /// Hook load at each of [`TorqueDragReport::bit_md_m`] (N).
    pub hook_load_n: Vec<f64>,
    /// Surface torque at each bit depth (N m).
    pub surface_torque_n_m: Vec<f64>,
}

/// The string's state along the hole at the scenario's depth, for one operation.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[non_exhaustive]
pub struct OperationProfile {
    /// The operation.
    pub operation: TdOperation,
    /// Measured depth (m), from the rotary table (0) to the bit.
    pub md_m: Vec<f64>,
    /// Effective tension (N), positive in tension (without the kelly and swivel above).
    pub tension_n: Vec<f64>,
    /// Torque in the string (N m).
    pub torque_n_m: Vec<f64>,
    /// Normal contact force per length (N/m).
    pub normal_force_n_m: Vec<f64>,
}

/// The chart and the profiles.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[non_exhaustive]
pub struct TorqueDragReport {
    /// The scenario's name.
    pub scenario: String,
    /// The scenario's depth: the last bit depth (m).
    pub depth_m: f64,
    /// The options used.
    pub options: Options,
    /// Weight on bit while rotating on bottom (N): `operation.wob_n`.
    pub wob_n: f64,
    /// Torque on bit while rotating on bottom (N m): steady drilling's.
    pub tob_n_m: f64,
    /// The rotary speed of that steady drilling (rad/s).
    pub rotary_speed_rad_s: f64,
    /// Weight above the rotary table added to the string's tension (N): the kelly in
    /// air and the swivel.
    pub surface_weight_n: f64,
    /// The bit's buoyed weight (N).
    pub bit_weight_n: f64,
    /// Length of the bottom-hole assembly (m): the first bit depth.
    pub bha_length_m: f64,
    /// The bit depths (m), shallowest first, the last the scenario's depth.
    pub bit_md_m: Vec<f64>,
    /// One per friction factor × operation, friction factor major.
    pub curves: Vec<Curve>,
    /// Along the string at the scenario's depth and its own friction factors, one per
    /// operation.
    pub profiles: Vec<OperationProfile>,
}

impl TorqueDragReport {
    /// The curve of `operation` at `friction_factor`.
    pub fn curve(&self, friction_factor: f64, operation: TdOperation) -> Option<&Curve> {
        self.curves
            .iter()
            .find(|c| c.friction_factor == friction_factor && c.operation == operation)
    }
}

/// Errors of the torque & drag chart.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TorqueDragError {
    /// The scenario is invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The model (for the steady torque on bit) could not be built or solved.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The soft-string statics refused the string.
    #[error("bit depth {bit_md_m} m, friction factor {friction_factor}")]
    SoftString {
        /// The bit depth (m).
        bit_md_m: f64,
        /// The friction factor.
        friction_factor: f64,
        /// Why.
        source: SoftStringError,
    },
    /// An option outside its range.
    #[error("torque-drag: {option} {value} is outside {allowed}")]
    Option {
        /// Which option.
        option: &'static str,
        /// The value.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// The friction-factor list is empty.
    #[error("torque-drag: no friction factors")]
    NoFrictionFactors,
}

fn check(o: &Options) -> Result<(), TorqueDragError> {
    if o.friction_factors.is_empty() {
        return Err(TorqueDragError::NoFrictionFactors);
    }
    let factor = |option, value: f64| {
        if (0.0..=1.0).contains(&value) {
            Ok(())
        } else {
            Err(TorqueDragError::Option {
                option,
                value,
                allowed: "0–1",
            })
        }
    };
    for &mu in &o.friction_factors {
        factor("friction factor", mu)?;
    }
    if let Some(mu) = o.cased_friction_factor {
        factor("cased friction factor", mu)?;
    }
    if !(o.step_m.is_finite() && o.step_m > 0.0) {
        return Err(TorqueDragError::Option {
            option: "step",
            value: o.step_m,
            allowed: "(0, ∞) m",
        });
    }
    Ok(())
}

/// A uniform in-hole section: length, buoyed weight per length, contact radius.
#[derive(Clone, Copy, Debug)]
struct Piece {
    length_m: f64,
    weight_per_length_n_m: f64,
    contact_radius_m: f64,
}

/// The string in the hole with the bit at `bit_md_m`: `sections` (top down, ending at
/// `depth_m`) less their top `depth_m − bit_md_m`, the bit element carved out of the
/// bottom, each piece split at the hole sections' bottoms with the friction factor of
/// `well` there.
fn elements(
    sections: &[Piece],
    depth_m: f64,
    bit_md_m: f64,
    bit_weight_n: f64,
    well: &Well,
) -> Vec<StringElement> {
    let mut cut = depth_m - bit_md_m;
    let mut pieces: Vec<Piece> = vec![];
    for p in sections {
        if cut >= p.length_m {
            cut -= p.length_m;
            continue;
        }
        pieces.push(Piece {
            length_m: p.length_m - cut,
            ..*p
        });
        cut = 0.0;
    }
    // The bit element: the last piece's bottom BIT_ELEMENT_M (or half of it, if shorter)
    // with the bit's weight added.
    let last = *pieces.last().expect("the BHA stays in the hole");
    let tip = BIT_ELEMENT_M.min(0.5 * last.length_m);
    if let Some(l) = pieces.last_mut() {
        l.length_m -= tip;
    }
    pieces.push(Piece {
        length_m: tip,
        weight_per_length_n_m: last.weight_per_length_n_m + bit_weight_n / tip,
        contact_radius_m: last.contact_radius_m,
    });
    // Split at the hole sections' bottoms.
    let bounds: Vec<f64> = well.hole.iter().map(|h| h.bottom_md_m).collect();
    let mut out = vec![];
    let mut top = 0.0;
    let n = pieces.len();
    for (i, p) in pieces.into_iter().enumerate() {
        let bottom = if i + 1 == n {
            bit_md_m
        } else {
            top + p.length_m
        };
        let mut a = top;
        for b in bounds
            .iter()
            .copied()
            .filter(|&b| b > top + 1e-9 && b < bottom - 1e-9)
            .chain([bottom])
        {
            out.push(StringElement {
                length_m: b - a,
                weight_per_length_n_m: p.weight_per_length_n_m,
                contact_radius_m: p.contact_radius_m,
                friction_factor: well.hole_at(0.5 * (a + b)).friction_factor,
            });
            a = b;
        }
        top = bottom;
    }
    out
}

/// The string's hook load and surface torque (and profile) at one bit depth.
struct Run<'a> {
    path: &'a WellPath,
    sections: &'a [Piece],
    depth_m: f64,
    bit_weight_n: f64,
    wob_n: f64,
    tob_n_m: f64,
}

impl Run<'_> {
    fn profile(
        &self,
        well: &Well,
        bit_md_m: f64,
        op: TdOperation,
        mu: f64,
    ) -> Result<crate::well::Profile, TorqueDragError> {
        let e = elements(
            self.sections,
            self.depth_m,
            bit_md_m,
            self.bit_weight_n,
            well,
        );
        let steps = e
            .iter()
            .map(|e| (e.length_m / TARGET_STEP_M).ceil().max(1.0))
            .fold(1.0, f64::max)
            .min(crate::well::MAX_STEPS_PER_ELEMENT as f64) as usize;
        soft_string(
            self.path,
            &e,
            0.0,
            op.soft_string(self.wob_n, self.tob_n_m),
            steps,
        )
        .map_err(|source| TorqueDragError::SoftString {
            bit_md_m,
            friction_factor: mu,
            source,
        })
    }
}

/// The well with friction factor `mu` in the open hole and in every hole section, or
/// `cased` in the hole sections.
fn well_with(well: &Well, mu: f64, cased: Option<f64>) -> Well {
    let mut w = well.clone();
    w.friction_factor = mu;
    for h in &mut w.hole {
        h.friction_factor = cased.unwrap_or(mu);
    }
    w
}

/// The bit depths: from `start` by `step` below `depth`, then `depth`.
fn depths(start: f64, depth: f64, step: f64) -> Result<Vec<f64>, TorqueDragError> {
    let count = ((depth - start) / step).floor() + 2.0;
    if count.is_nan() || count > MAX_DEPTHS as f64 {
        return Err(TorqueDragError::Option {
            option: "step",
            value: step,
            allowed: "steps giving at most 100000 bit depths",
        });
    }
    let mut v: Vec<f64> = (0..count as usize)
        .map(|k| start + k as f64 * step)
        .filter(|&d| d < depth - 1e-6)
        .collect();
    v.push(depth);
    Ok(v)
}

/// The torque & drag chart of `scenario` (validated here: a bad one gets the scenario's
/// errors) with `options` (module docs).
pub fn torque_drag(
    scenario: &Scenario,
    options: &Options,
) -> Result<TorqueDragReport, TorqueDragError> {
    check(options)?;
    let params = Params::new(scenario.clone())?;
    let s = scenario;
    let path = params.well_path().clone();
    let model = Drillstring::from_params(params)?;
    let (omega, wob) = (s.operation.rotary_speed_rad_s, s.operation.wob_n);
    let tob = model.steady_at(omega, wob)?.tob_n_m;
    let g = s.well.gravity_m_s2;
    let rho_mud = s.mud.density_kg_m3;
    let all = s.string.sections(&s.material);
    let mut surface_weight_n = s.rig.swivel_mass_kg * g;
    let mut sections = vec![];
    let mut bha_length_m = 0.0;
    let mut in_bha = false;
    for sec in &all {
        let area = std::f64::consts::PI / 4.0
            * (sec.outer_diameter_m.powi(2) - sec.inner_diameter_m.powi(2));
        if !sec.kind.in_hole() {
            surface_weight_n += sec.density_kg_m3 * area * sec.length_m * g;
            continue;
        }
        in_bha |= sec.kind == SectionKind::Collar;
        if in_bha {
            bha_length_m += sec.length_m;
        }
        sections.push(Piece {
            length_m: sec.length_m,
            weight_per_length_n_m: (sec.density_kg_m3 - rho_mud) * area * g,
            contact_radius_m: 0.5 * sec.contact_diameter_m,
        });
    }
    let bit_weight_n = s.bit.mass_kg * g * (1.0 - rho_mud / s.material.density_kg_m3);
    let depth_m = s.string.depth_m;
    // Without a collar section the chart starts one step down (or at the depth).
    let start = if bha_length_m > 0.0 {
        bha_length_m
    } else {
        options.step_m.min(depth_m)
    };
    let bit_md_m = depths(start, depth_m, options.step_m)?;
    let run = Run {
        path: &path,
        sections: &sections,
        depth_m,
        bit_weight_n,
        wob_n: wob,
        tob_n_m: tob,
    };
    let mut curves = vec![];
    for &mu in &options.friction_factors {
        let well = well_with(&s.well, mu, options.cased_friction_factor);
        for op in TdOperation::ALL {
            let mut c = Curve {
                friction_factor: mu,
                operation: op,
                hook_load_n: Vec::with_capacity(bit_md_m.len()),
                surface_torque_n_m: Vec::with_capacity(bit_md_m.len()),
            };
            for &d in &bit_md_m {
                let p = run.profile(&well, d, op, mu)?;
                c.hook_load_n.push(p.hook_load_n() + surface_weight_n);
                c.surface_torque_n_m.push(p.surface_torque_n_m());
            }
            curves.push(c);
        }
    }
    let mut profiles = vec![];
    for op in TdOperation::ALL {
        let p = run.profile(&s.well, depth_m, op, s.well.friction_factor)?;
        profiles.push(OperationProfile {
            operation: op,
            md_m: p.md_m,
            tension_n: p.tension_n,
            torque_n_m: p.torque_n_m,
            normal_force_n_m: p.normal_force_n_m,
        });
    }
    Ok(TorqueDragReport {
        scenario: s.name.clone(),
        depth_m,
        options: options.clone(),
        wob_n: wob,
        tob_n_m: tob,
        rotary_speed_rad_s: omega,
        surface_weight_n,
        bit_weight_n,
        bha_length_m,
        bit_md_m,
        curves,
        profiles,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::well::Station;

    fn no_flow(mut s: Scenario) -> Scenario {
        s.mud.flow_mean_m3_s = 0.0;
        s.mud.flow_amplitude_m3_s = 0.0;
        s
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs().max(1e-300)
    }

    fn j_well() -> Scenario {
        Scenario::from_file(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../scenarios/j-well.toml"
        )))
        .unwrap()
    }

    /// Vertical, no friction to speak of, WOB on bottom and no mud flow: the hook load at
    /// the scenario's depth is the model's derrick spring force in its steady state, two
    /// derivations of the same weight (the model's lumped segments and the soft string).
    #[test]
    fn vertical_hook_load_is_the_models() {
        let s = no_flow(Scenario::default());
        let m = Drillstring::new(&s).unwrap();
        let init = m.initial_state().unwrap();
        let model_hook = s.rig.derrick_stiffness_n_m * init.x[m.idx().derrick];
        let o = Options::new(vec![0.0, 0.3], None, 1000.0);
        let r = torque_drag(&s, &o).unwrap();
        assert_eq!(*r.bit_md_m.last().unwrap(), s.string.depth_m);
        assert_eq!(r.bit_md_m[0], s.string.collar.length_m);
        assert!(rel(r.tob_n_m, init.steady.tob_n_m) < 1e-12);
        for mu in [0.0, 0.3] {
            let on = r.curve(mu, TdOperation::RotatingOnBottom).unwrap();
            let hook = *on.hook_load_n.last().unwrap();
            assert!(rel(hook, model_hook) < 1e-6, "{mu}: {hook} vs {model_hook}");
            // No wall contact in a vertical hole: the torque is the bit's, off bottom
            // nothing, and every operation but drilling carries the whole weight.
            assert!(rel(*on.surface_torque_n_m.last().unwrap(), r.tob_n_m) < 1e-12);
            for op in [
                TdOperation::RotatingOffBottom,
                TdOperation::TrippingIn,
                TdOperation::TrippingOut,
            ] {
                let c = r.curve(mu, op).unwrap();
                let h = *c.hook_load_n.last().unwrap();
                assert!(rel(h, model_hook + s.operation.wob_n) < 1e-6, "{op:?}");
                assert_eq!(*c.surface_torque_n_m.last().unwrap(), 0.0);
            }
        }
    }

    /// A hole straight at 30° from the surface: tripping out carries Σ w L (cos θ + μ sin θ)
    /// plus the kelly and swivel, tripping in Σ w L (cos θ − μ sin θ), rotating off bottom
    /// Σ w L cos θ with the torque Σ μ w L sin θ r_c, at every bit depth.
    #[test]
    fn straight_inclined_hole_matches_the_closed_forms() {
        let mut s = no_flow(Scenario::default());
        s.well.survey = vec![
            Station::new(0.0, 30.0, 0.0),
            Station::new(5000.0, 30.0, 0.0),
        ];
        let o = Options::new(DEFAULT_FRICTION_FACTORS.to_vec(), None, 700.0);
        let r = torque_drag(&s, &o).unwrap();
        let g = s.well.gravity_m_s2;
        let (rho, rho_mud) = (s.material.density_kg_m3, s.mud.density_kg_m3);
        let area = |od: f64, id: f64| std::f64::consts::PI / 4.0 * (od * od - id * id);
        let (p, c, k) = (&s.string.pipe, &s.string.collar, &s.string.kelly);
        let w_pipe = (rho - rho_mud) * area(p.outer_diameter_m, p.inner_diameter_m) * g;
        let w_collar = (rho - rho_mud) * area(c.outer_diameter_m, c.inner_diameter_m) * g;
        let above = rho * area(k.outer_diameter_m, k.inner_diameter_m) * k.length_m * g
            + s.rig.swivel_mass_kg * g;
        assert!(rel(r.surface_weight_n, above) < 1e-12);
        let bit = s.bit.mass_kg * g * (1.0 - rho_mud / rho);
        let (sin, cos) = 30f64.to_radians().sin_cos();
        assert_eq!(r.bit_md_m.len(), 7); // 200, 900, …, 3700, 4200
        for mu in DEFAULT_FRICTION_FACTORS {
            for (i, &d) in r.bit_md_m.iter().enumerate() {
                let (lp, lc) = (d - c.length_m, c.length_m);
                let weight = w_pipe * lp + w_collar * lc + bit;
                let torque = mu
                    * sin
                    * (w_pipe * lp * 0.5 * p.outer_diameter_m
                        + (w_collar * lc + bit) * 0.5 * c.outer_diameter_m);
                let at = |op| r.curve(mu, op).unwrap();
                let out = at(TdOperation::TrippingOut).hook_load_n[i];
                assert!(
                    rel(out, weight * (cos + mu * sin) + above) < 1e-9,
                    "{mu} {d}"
                );
                let inn = at(TdOperation::TrippingIn).hook_load_n[i];
                assert!(rel(inn, weight * (cos - mu * sin) + above) < 1e-9);
                let rot = at(TdOperation::RotatingOffBottom);
                assert!(rel(rot.hook_load_n[i], weight * cos + above) < 1e-9);
                assert!(rel(rot.surface_torque_n_m[i], torque) < 1e-9);
                // On bottom the WOB comes off the hook; a straight string in compression
                // is not pressed on the wall, so the torque adds only the TOB.
                let on = at(TdOperation::RotatingOnBottom);
                assert!(rel(on.hook_load_n[i], weight * cos + above - s.operation.wob_n) < 1e-9);
                assert!(rel(on.surface_torque_n_m[i], torque + r.tob_n_m) < 1e-9);
            }
        }
    }

    /// In the J well: tripping out rises and tripping in falls with the friction factor at
    /// every bit depth below the kick-off, the torques rise; the profiles end at the bit.
    #[test]
    fn j_well_is_monotone_in_the_friction_factor() {
        let s = j_well();
        let o = Options::new(DEFAULT_FRICTION_FACTORS.to_vec(), None, 300.0);
        let r = torque_drag(&s, &o).unwrap();
        assert_eq!(r.bha_length_m, 160.0);
        assert_eq!(r.bit_md_m[0], 160.0);
        assert_eq!(*r.bit_md_m.last().unwrap(), 2500.0);
        assert_eq!(r.curves.len(), 16);
        for w in DEFAULT_FRICTION_FACTORS.windows(2) {
            let (lo, hi) = (w[0], w[1]);
            let pair = |op| (r.curve(lo, op).unwrap(), r.curve(hi, op).unwrap());
            for (i, &d) in r.bit_md_m.iter().enumerate() {
                if d <= 600.0 {
                    continue; // vertical or barely built: no contact worth comparing
                }
                let (a, b) = pair(TdOperation::TrippingOut);
                assert!(b.hook_load_n[i] > a.hook_load_n[i], "out {d}");
                let (a, b) = pair(TdOperation::TrippingIn);
                assert!(b.hook_load_n[i] < a.hook_load_n[i], "in {d}");
                for op in [
                    TdOperation::RotatingOffBottom,
                    TdOperation::RotatingOnBottom,
                ] {
                    let (a, b) = pair(op);
                    assert!(
                        b.surface_torque_n_m[i] > a.surface_torque_n_m[i],
                        "{op:?} {d}"
                    );
                }
            }
        }
        // Deeper is heavier pulling out, and tripping in ≤ rotating off bottom ≤ tripping
        // out at every depth and factor.
        for &mu in &DEFAULT_FRICTION_FACTORS {
            let out = r.curve(mu, TdOperation::TrippingOut).unwrap();
            assert!(out.hook_load_n.windows(2).all(|w| w[1] > w[0]));
            let rot = r.curve(mu, TdOperation::RotatingOffBottom).unwrap();
            let inn = r.curve(mu, TdOperation::TrippingIn).unwrap();
            for i in 0..r.bit_md_m.len() {
                assert!(inn.hook_load_n[i] <= rot.hook_load_n[i] + 1e-6);
                assert!(rot.hook_load_n[i] <= out.hook_load_n[i] + 1e-6);
            }
        }
        assert_eq!(r.profiles.len(), 4);
        for p in &r.profiles {
            assert_eq!(p.md_m[0], 0.0);
            assert_eq!(*p.md_m.last().unwrap(), 2500.0);
        }
        // The scenario's own factors in the profile: the cased hole's 0.2 above 1000 m,
        // the open hole's 0.3 below; the list's 0.3 everywhere gives more pulling out.
        let out = &r.profiles[3];
        let list = r.curve(0.3, TdOperation::TrippingOut).unwrap();
        assert!(out.tension_n[0] + r.surface_weight_n < *list.hook_load_n.last().unwrap());
    }

    /// `cased_friction_factor` holds the cased sections: at a bit depth inside the casing
    /// every factor of the list gives the same hook load.
    #[test]
    fn cased_friction_holds_the_casing() {
        let s = j_well();
        let o = Options::new(DEFAULT_FRICTION_FACTORS.to_vec(), Some(0.2), 100.0);
        let r = torque_drag(&s, &o).unwrap();
        let i = r.bit_md_m.iter().position(|&d| d == 960.0).unwrap();
        let j = r.bit_md_m.len() - 1;
        let at = |mu| {
            r.curve(mu, TdOperation::TrippingOut)
                .unwrap()
                .hook_load_n
                .clone()
        };
        let (a, b) = (at(0.1), at(0.4));
        assert!(rel(a[i], b[i]) < 1e-12, "{} {}", a[i], b[i]);
        assert!(b[j] > a[j]);
    }

    /// docs/analysis.md's table and README.md: the J well at TD, each number to half a unit
    /// of its last printed digit (kN, kN·m).
    #[test]
    fn j_well_numbers_in_the_docs() {
        let s = j_well();
        let r = torque_drag(&s, &Options::default()).unwrap();
        assert_eq!(r.bit_md_m.len(), 79);
        let near = |got: f64, want: f64, half: f64, what: &str| {
            assert!(
                (got - want).abs() <= half,
                "{what}: {got}, the docs say {want}"
            )
        };
        let td = |mu, op| {
            let c = r.curve(mu, op).unwrap();
            (
                c.hook_load_n.last().unwrap() * 1e-3,
                c.surface_torque_n_m.last().unwrap() * 1e-3,
            )
        };
        use TdOperation::*;
        let table = [
            (
                RotatingOnBottom,
                [485.3; 4],
                Some([9.19, 13.40, 17.61, 21.83]),
            ),
            (
                RotatingOffBottom,
                [660.3; 4],
                Some([5.68, 11.35, 17.03, 22.70]),
            ),
            (TrippingIn, [597.8, 545.0, 500.6, 461.1], None),
            (TrippingOut, [734.1, 820.8, 922.4, 1041.3], None),
        ];
        for (op, hooks, torques) in table {
            for (k, mu) in DEFAULT_FRICTION_FACTORS.into_iter().enumerate() {
                let (h, m) = td(mu, op);
                near(h, hooks[k], 0.05, &format!("{op:?} {mu} hook"));
                if let Some(t) = torques {
                    near(m, t[k], 0.005, &format!("{op:?} {mu} torque"));
                }
            }
        }
        // The scenario's own factors (0.2 cased, 0.3 open): the profiles' tops.
        let own: Vec<(f64, f64)> = r
            .profiles
            .iter()
            .map(|p| {
                (
                    (p.tension_n[0] + r.surface_weight_n) * 1e-3,
                    p.torque_n_m[0] * 1e-3,
                )
            })
            .collect();
        for (k, (hook, torque)) in [(485.3, 17.03), (660.3, 15.16), (509.8, 0.0), (879.9, 0.0)]
            .into_iter()
            .enumerate()
        {
            near(own[k].0, hook, 0.05, "own factors: hook");
            near(own[k].1, torque, 0.005, "own factors: torque");
        }
        near(r.tob_n_m * 1e-3, 4.98, 0.005, "TOB");
        near(r.surface_weight_n * 1e-3, 192.3, 0.05, "kelly and swivel");
    }

    #[test]
    fn bad_options_and_scenarios_are_refused_by_name() {
        let s = Scenario::default();
        let err = |o: &Options| crate::error_chain(&torque_drag(&s, o).unwrap_err());
        let mut o = Options::new(vec![], None, DEFAULT_STEP_M);
        assert_eq!(err(&o), "torque-drag: no friction factors");
        o.friction_factors = vec![0.2, 1.5];
        assert_eq!(err(&o), "torque-drag: friction factor 1.5 is outside 0–1");
        o.friction_factors = vec![0.2];
        o.cased_friction_factor = Some(-0.1);
        assert_eq!(
            err(&o),
            "torque-drag: cased friction factor -0.1 is outside 0–1"
        );
        o.cased_friction_factor = None;
        for step in [0.0, -3.0, f64::NAN] {
            o.step_m = step;
            assert_eq!(
                err(&o),
                format!("torque-drag: step {step} is outside (0, ∞) m")
            );
        }
        o.step_m = 1e-3;
        assert!(err(&o).contains("at most 100000 bit depths"));
        let mut bad = Scenario::default();
        bad.string.collar.length_m = -5.0;
        let e = crate::error_chain(&torque_drag(&bad, &Options::default()).unwrap_err());
        assert!(e.contains("string.collar.length_m"), "{e}");
    }
}
