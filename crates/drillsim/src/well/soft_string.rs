//! Static soft-string torque & drag: the string as a cable lying on the wall of the well
//! path (Johancsik, Friesen & Dawson, "Torque and Drag in Directional Wells — Prediction
//! and Measurement", SPE 11380, JPT June 1984), written in vector form.
//!
//! With s the measured depth (increasing down-hole), t the unit tangent, T the effective
//! (buoyed) tension (positive in tension), w the buoyed weight per length and ẑ down, the
//! equilibrium of a string element is d(T t)/ds + w ẑ + f_c = 0, f_c the wall's contact
//! and friction force per length. Across the tangent it gives the normal contact force
//! per length
//!
//!   N' = |T dt/ds + w (ẑ − (ẑ·t) t)|,
//!
//! in the vertical plane |T dθ/ds − w sin θ| (Johancsik's
//! F_n = [(T Δφ sin θ̄)² + (T Δθ + W sin θ̄)²]^½ per length, with his sign of Δθ). Friction
//! μ N' opposes the contact point's sliding velocity u (axial speed v, circumferential ω r_c):
//! its axial part μ N' v/|u| enters the tension, its circumferential part μ N' ω r_c/|u|
//! the torque. Along the tangent and about it:
//!
//!   dT/ds = −w (ẑ·t) + μ N' v/|u|,   dM/ds = −μ N' r_c (ω r_c/|u|),
//!
//! integrated from the bit up by RK4 on steps that end at every survey station (where the
//! curvature jumps) and element boundary. Bending stiffness is ignored, hence the
//! survey's dog-leg limit ([`super::survey::MAX_DOGLEG_DEG_PER_30M`]).

use super::survey::{WellPath, WellPathError};

/// The most integration steps per element [`soft_string`] accepts: a bound on the
/// profile's size, far beyond convergence (a few per 30 m station interval suffice).
pub const MAX_STEPS_PER_ELEMENT: usize = 100_000;

/// A uniform piece of the string (a pipe section, the collars, …).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StringElement {
    /// Length along the hole (m), > 0.
    pub length_m: f64,
    /// Buoyed weight per length (N/m): the pipe's weight in the mud. Any finite value (a
    /// floated casing can be lighter than the mud).
    pub weight_per_length_n_m: f64,
    /// Radius at which the string touches the wall (m), ≥ 0: the tool joints' or the
    /// pipe's outer radius. The friction's circumferential part acts at it.
    pub contact_radius_m: f64,
    /// Friction factor μ between string and wall (cased or open hole), 0–1.
    pub friction_factor: f64,
}

/// What the string is doing: it sets the bit's boundary values and the direction of
/// the sliding that friction opposes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Operation {
    /// Drilling: rotating with the bit on bottom. At the bit T = −WOB (compression),
    /// M = TOB; all friction opposes the rotation (goes to torque).
    RotatingOnBottom {
        /// Weight on bit (N).
        wob_n: f64,
        /// Torque on bit (N m).
        tob_n_m: f64,
    },
    /// Rotating off bottom: T = 0, M = 0 at the bit; all friction goes to torque.
    RotatingOffBottom,
    /// Sliding (motor) drilling: the string moves down without rotating, the bit on
    /// bottom. T = −WOB, M = 0 at the bit (the motor's reactive torque is not modelled);
    /// friction opposes the downward motion.
    SlidingOnBottom {
        /// Weight on bit (N).
        wob_n: f64,
    },
    /// Running in without rotation: T = 0, M = 0 at the bit; friction holds the string
    /// back (subtracts from the hook load going up).
    TrippingIn,
    /// Pulling out without rotation: T = 0, M = 0 at the bit; friction adds to the
    /// hook load going up.
    TrippingOut,
    /// Moving and rotating off bottom at once (reaming in, back-reaming out): T = 0,
    /// M = 0 at the bit; friction is split between drag and torque in proportion to the
    /// contact point's axial speed v and circumferential speed ω r_c. Both zero: the
    /// string is at rest, static friction is undetermined and left out (μ acts as 0).
    Reaming {
        /// Axial speed (m/s), positive down-hole (reaming in), negative pulling out.
        axial_speed_m_s: f64,
        /// Rotary speed (rad/s), positive in the drilling direction.
        rotary_speed_rad_s: f64,
    },
}

impl Operation {
    /// The bit's tension and torque, and the string's axial and rotary speeds (only their
    /// ratio matters; a named operation gives unit speeds).
    fn boundary_and_motion(self) -> ([f64; 2], [f64; 2]) {
        match self {
            Operation::RotatingOnBottom { wob_n, tob_n_m } => ([-wob_n, tob_n_m], [0.0, 1.0]),
            Operation::RotatingOffBottom => ([0.0; 2], [0.0, 1.0]),
            Operation::SlidingOnBottom { wob_n } => ([-wob_n, 0.0], [1.0, 0.0]),
            Operation::TrippingIn => ([0.0; 2], [1.0, 0.0]),
            Operation::TrippingOut => ([0.0; 2], [-1.0, 0.0]),
            Operation::Reaming {
                axial_speed_m_s,
                rotary_speed_rad_s,
            } => ([0.0; 2], [axial_speed_m_s, rotary_speed_rad_s]),
        }
    }

    fn numbers(self) -> Vec<(&'static str, f64)> {
        match self {
            Operation::RotatingOnBottom { wob_n, tob_n_m } => {
                vec![("wob_n", wob_n), ("tob_n_m", tob_n_m)]
            }
            Operation::SlidingOnBottom { wob_n } => vec![("wob_n", wob_n)],
            Operation::Reaming {
                axial_speed_m_s,
                rotary_speed_rad_s,
            } => vec![
                ("axial_speed_m_s", axial_speed_m_s),
                ("rotary_speed_rad_s", rotary_speed_rad_s),
            ],
            _ => Vec::new(),
        }
    }
}

/// The tension, torque and contact force along the string, **top down**: index 0 is the
/// top of the first element (the hook load and the surface torque), the last index the
/// bit. The points are the integration's step ends (every survey station and element
/// boundary among them).
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    /// Measured depth (m).
    pub md_m: Vec<f64>,
    /// Effective tension (N), positive in tension.
    pub tension_n: Vec<f64>,
    /// Torque in the string (N m).
    pub torque_n_m: Vec<f64>,
    /// Normal contact force per length N' (N/m). At a survey station, the value on the
    /// arc below it (the bit's: on the arc above).
    pub normal_force_n_m: Vec<f64>,
}

impl Profile {
    /// The tension at the top of the string (N): the hook load without the travelling
    /// block and whatever else hangs above the elements.
    pub fn hook_load_n(&self) -> f64 {
        self.tension_n.first().copied().unwrap_or(0.0)
    }

    /// The torque at the top of the string (N m): the surface torque.
    pub fn surface_torque_n_m(&self) -> f64 {
        self.torque_n_m.first().copied().unwrap_or(0.0)
    }
}

/// Inputs [`soft_string`] refuses.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SoftStringError {
    /// No elements.
    #[error("soft string: no string elements")]
    NoElements,
    /// An element's value outside its range.
    #[error("soft string: element {index} (from the top): {field} {value} is outside {allowed}")]
    Element {
        /// The element, 1-based from the top.
        index: usize,
        /// Which value.
        field: &'static str,
        /// The value.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// The top's measured depth is negative or not finite.
    #[error("soft string: top measured depth {0} m is outside [0, ∞)")]
    Top(f64),
    /// A value of the operation is not finite.
    #[error("soft string: operation's {field} {value} is not a finite number")]
    Operation {
        /// Which value.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// Steps per element outside 1..=[`MAX_STEPS_PER_ELEMENT`].
    #[error("soft string: {0} steps per element is outside 1–{MAX_STEPS_PER_ELEMENT}")]
    Steps(usize),
    /// The well path does not reach the bit.
    #[error("soft string: the well path does not reach the bit")]
    Path(#[from] WellPathError),
}

fn check_inputs(
    path: &WellPath,
    elements: &[StringElement],
    top_md_m: f64,
    op: Operation,
    steps: usize,
) -> Result<f64, SoftStringError> {
    if elements.is_empty() {
        return Err(SoftStringError::NoElements);
    }
    if !(top_md_m.is_finite() && top_md_m >= 0.0) {
        return Err(SoftStringError::Top(top_md_m));
    }
    if !(1..=MAX_STEPS_PER_ELEMENT).contains(&steps) {
        return Err(SoftStringError::Steps(steps));
    }
    for (field, value) in op.numbers() {
        if !value.is_finite() {
            return Err(SoftStringError::Operation { field, value });
        }
    }
    for (i, e) in elements.iter().enumerate() {
        let checks: [(&'static str, f64, bool, &'static str); 4] = [
            ("length_m", e.length_m, e.length_m > 0.0, "(0, ∞) m"),
            (
                "weight_per_length_n_m",
                e.weight_per_length_n_m,
                true,
                "the finite numbers",
            ),
            (
                "contact_radius_m",
                e.contact_radius_m,
                e.contact_radius_m >= 0.0,
                "[0, ∞) m",
            ),
            (
                "friction_factor",
                e.friction_factor,
                (0.0..=1.0).contains(&e.friction_factor),
                "0–1",
            ),
        ];
        for (field, value, ok, allowed) in checks {
            if !(ok && value.is_finite()) {
                return Err(SoftStringError::Element {
                    index: i + 1,
                    field,
                    value,
                    allowed,
                });
            }
        }
    }
    let bit_md_m = top_md_m + elements.iter().map(|e| e.length_m).sum::<f64>();
    if !bit_md_m.is_finite() {
        return Err(SoftStringError::Top(bit_md_m));
    }
    path.check_reaches(bit_md_m)?;
    Ok(bit_md_m)
}

/// The soft-string tension, torque and contact force of `elements_top_down` hanging in
/// `path` from `top_md_m` down, in operation `op`, integrated by RK4 from the bit up with
/// `steps_per_element` equal steps per element (each further cut at the survey stations
/// inside it). The profile is top down ([`Profile`]).
///
/// Refused: no elements; an element's length ≤ 0, a negative contact radius, a friction
/// factor outside 0–1, any NaN or infinite number; a negative top; steps outside
/// 1–[`MAX_STEPS_PER_ELEMENT`]; a path that ends above the bit
/// ([`WellPath::check_reaches`]).
pub fn soft_string(
    path: &WellPath,
    elements_top_down: &[StringElement],
    top_md_m: f64,
    op: Operation,
    steps_per_element: usize,
) -> Result<Profile, SoftStringError> {
    let bit_md_m = check_inputs(path, elements_top_down, top_md_m, op, steps_per_element)?;
    let (bit, motion) = op.boundary_and_motion();
    Ok(integrate(
        path,
        elements_top_down,
        top_md_m,
        bit_md_m,
        bit,
        motion,
        steps_per_element,
    ))
}

/// The step ends, deepest first: the element boundaries, `steps` equal cuts of each
/// element, and the survey stations strictly inside the string.
fn grid(
    path: &WellPath,
    elements: &[StringElement],
    top_md_m: f64,
    bit_md_m: f64,
    steps: usize,
) -> Vec<f64> {
    let mut points = Vec::with_capacity(elements.len() * steps + path.stations().len() + 1);
    let mut top = top_md_m;
    for (i, e) in elements.iter().enumerate() {
        // The last element ends at the bit exactly, not at a sum rounded differently.
        let bottom = if i + 1 == elements.len() {
            bit_md_m
        } else {
            top + e.length_m
        };
        points.extend((0..steps).map(|j| top + (bottom - top) * j as f64 / steps as f64));
        top = bottom;
    }
    points.push(bit_md_m);
    points.extend(
        path.stations()
            .iter()
            .map(|s| s.md_m)
            .filter(|&md| md > top_md_m && md < bit_md_m),
    );
    points.sort_by(|a, b| b.total_cmp(a));
    // A station within a micrometre of a cut is that cut: no step of zero length.
    points.dedup_by(|a, b| (*a - *b).abs() < 1e-6);
    points
}

/// The right-hand side: (dT/ds, dM/ds) and N' at a point of the path.
fn rhs(
    p: &super::survey::PathPoint,
    e: &StringElement,
    split: [f64; 2],
    tension_n: f64,
) -> ([f64; 2], f64) {
    let w = e.weight_per_length_n_m;
    let t = p.tangent;
    let k = p.curvature;
    // T dt/ds + w (ẑ − (ẑ·t) t): what the wall must hold across the tangent.
    let mut n = [0.0; 3];
    for (i, ni) in n.iter_mut().enumerate() {
        let z = if i == 2 { 1.0 } else { 0.0 };
        *ni = tension_n * k[i] + w * (z - t[2] * t[i]);
    }
    let normal = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    let friction = e.friction_factor * normal;
    (
        [
            -w * t[2] + friction * split[0],
            -friction * e.contact_radius_m * split[1],
        ],
        normal,
    )
}

/// The wall force's component along the arc's normal n̂ (toward its centre), whose sign
/// tells which side of the arc the string lies on: T κ + w n̂·ẑ (n̂ ⊥ t, so n̂·ẑ⊥ = n̂·ẑ).
/// NaN on a straight step (no normal), so that no crossing is seen there.
fn in_plane(p: &super::survey::PathPoint, e: &StringElement, tension_n: f64) -> f64 {
    let k = p.curvature;
    let kappa = (k[0] * k[0] + k[1] * k[1] + k[2] * k[2]).sqrt();
    tension_n * kappa + e.weight_per_length_n_m * k[2] / kappa
}

/// One classical RK4 step of length `h` (negative: upward) from `s` on arc `k`.
fn rk4(
    path: &WellPath,
    k: usize,
    e: &StringElement,
    split: [f64; 2],
    s: f64,
    y: [f64; 2],
    h: f64,
) -> [f64; 2] {
    let (p0, pm, p1) = (
        path.in_segment(k, s),
        path.in_segment(k, s + 0.5 * h),
        path.in_segment(k, s + h),
    );
    let (k1, _) = rhs(&p0, e, split, y[0]);
    let (k2, _) = rhs(&pm, e, split, y[0] + 0.5 * h * k1[0]);
    let (k3, _) = rhs(&pm, e, split, y[0] + 0.5 * h * k2[0]);
    let (k4, _) = rhs(&p1, e, split, y[0] + h * k3[0]);
    let mut out = y;
    for i in 0..2 {
        out[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    out
}

/// RK4 from the bit (`bit` = [T, M] there) up to the top; `motion` = [v, ω].
fn integrate(
    path: &WellPath,
    elements: &[StringElement],
    top_md_m: f64,
    bit_md_m: f64,
    bit: [f64; 2],
    motion: [f64; 2],
    steps: usize,
) -> Profile {
    let points = grid(path, elements, top_md_m, bit_md_m, steps);
    // The elements' tops, top first, to find each step's element by its midpoint.
    let mut tops: Vec<f64> = Vec::with_capacity(elements.len());
    let mut top = top_md_m;
    for e in elements {
        tops.push(top);
        top += e.length_m;
    }
    // The friction's split between drag and torque: the contact point's axial and
    // circumferential speeds over its total speed (0 and 0 when it does not move: static
    // friction is undetermined in this model and is left out).
    let split = |e: &StringElement| {
        let [v, omega] = motion;
        let u = v.hypot(omega * e.contact_radius_m);
        if u > 0.0 {
            [v / u, omega * e.contact_radius_m / u]
        } else {
            [0.0, 0.0]
        }
    };

    let n = points.len();
    let mut profile = Profile {
        md_m: Vec::with_capacity(n),
        tension_n: Vec::with_capacity(n),
        torque_n_m: Vec::with_capacity(n),
        normal_force_n_m: Vec::with_capacity(n),
    };
    let mut y = bit;
    let mut push = |md: f64, y: [f64; 2], normal: f64| {
        profile.md_m.push(md);
        profile.tension_n.push(y[0]);
        profile.torque_n_m.push(y[1]);
        profile.normal_force_n_m.push(normal);
    };
    for (j, w) in points.windows(2).enumerate() {
        let (s0, s1) = (w[0], w[1]); // s1 < s0: upward
        let h = s1 - s0;
        let mid = 0.5 * (s0 + s1);
        let e = &elements[tops.partition_point(|&t| t <= mid).saturating_sub(1)];
        let sp = split(e);
        // The step's own arc for all its stages: its ends may sit on stations, where the
        // neighbouring arcs' curvature would be read otherwise.
        let k = path.segment(mid);
        let step = |s: f64, y: [f64; 2], h: f64| rk4(path, k, e, sp, s, y, h);
        if j == 0 {
            let (_, n0) = rhs(&path.in_segment(k, s0), e, sp, y[0]);
            push(s0, y, n0);
        }
        let mut y1 = step(s0, y, h);
        // Where the in-plane wall force T κ + w n̂·ẑ changes sign the string crosses from
        // the low side of the arc to the high side and N' has a kink (|·| of a zero in
        // a vertical-plane arc): RK4 across it falls to low order, so the step is cut at
        // the crossing, found by bisection on the fraction of the step.
        let g = |s: f64, y: [f64; 2]| in_plane(&path.in_segment(k, s), e, y[0]);
        let g0 = g(s0, y);
        if g0 * g(s1, y1) < 0.0 {
            let (mut lo, mut hi) = (0.0, 1.0);
            for _ in 0..48 {
                let a = 0.5 * (lo + hi);
                if g0 * g(s0 + a * h, step(s0, y, a * h)) > 0.0 {
                    lo = a;
                } else {
                    hi = a;
                }
            }
            let a = 0.5 * (lo + hi);
            let y_cross = step(s0, y, a * h);
            y1 = step(s0 + a * h, y_cross, (1.0 - a) * h);
        }
        y = y1;
        // N' at the step's upper end, on the arc below it (as `WellPath::at` reads).
        let (_, n1) = rhs(&path.at(s1), e, sp, y[0]);
        push(s1, y, n1);
    }
    for v in [
        &mut profile.md_m,
        &mut profile.tension_n,
        &mut profile.torque_n_m,
        &mut profile.normal_force_n_m,
    ] {
        v.reverse();
    }
    profile
}

#[cfg(test)]
mod tests {
    use super::super::survey::Station;
    use super::*;
    use std::f64::consts::PI;

    fn st(md_m: f64, inclination_deg: f64, azimuth_deg: f64) -> Station {
        Station::new(md_m, inclination_deg, azimuth_deg)
    }

    fn el(length_m: f64, w: f64, r: f64, mu: f64) -> StringElement {
        StringElement {
            length_m,
            weight_per_length_n_m: w,
            contact_radius_m: r,
            friction_factor: mu,
        }
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs().max(1e-300)
    }

    #[test]
    fn vertical_hole_has_no_contact_and_carries_the_weight_below() {
        let path = WellPath::vertical();
        let string = [el(2500.0, 290.0, 0.08, 0.3), el(200.0, 1600.0, 0.1, 0.3)];
        let (wob, tob) = (100e3, 8e3);
        let p = soft_string(
            &path,
            &string,
            0.0,
            Operation::RotatingOnBottom {
                wob_n: wob,
                tob_n_m: tob,
            },
            10,
        )
        .unwrap();
        assert_eq!(p.md_m[0], 0.0);
        assert_eq!(*p.md_m.last().unwrap(), 2700.0);
        for i in 0..p.md_m.len() {
            let s = p.md_m[i];
            let below = if s >= 2500.0 {
                1600.0 * (2700.0 - s)
            } else {
                1600.0 * 200.0 + 290.0 * (2500.0 - s)
            };
            assert!((p.tension_n[i] - (below - wob)).abs() < 1e-6, "{s}");
            assert_eq!(p.normal_force_n_m[i], 0.0);
            assert_eq!(p.torque_n_m[i], tob);
        }
        assert!((p.hook_load_n() - (2500.0 * 290.0 + 200.0 * 1600.0 - wob)).abs() < 1e-6);
        assert_eq!(p.surface_torque_n_m(), tob);
    }

    #[test]
    fn straight_inclined_hole_matches_the_closed_forms() {
        let theta = 60f64.to_radians();
        let path = WellPath::new(&[st(0.0, 60.0, 45.0), st(3000.0, 60.0, 45.0)]).unwrap();
        let (l, w, r, mu) = (2000.0, 300.0, 0.085, 0.25);
        let string = [el(l, w, r, mu)];
        let run = |op| soft_string(&path, &string, 500.0, op, 4).unwrap();
        let (s, c) = theta.sin_cos();

        let out = run(Operation::TrippingOut);
        for &n in &out.normal_force_n_m {
            assert!(rel(n, w * s) < 1e-12);
        }
        assert!(rel(out.hook_load_n(), w * l * (c + mu * s)) < 1e-12);
        assert_eq!(out.surface_torque_n_m(), 0.0);
        let inn = run(Operation::TrippingIn);
        assert!(rel(inn.hook_load_n(), w * l * (c - mu * s)) < 1e-12);
        let rot = run(Operation::RotatingOffBottom);
        assert!(rel(rot.hook_load_n(), w * l * c) < 1e-12);
        assert!(rel(rot.surface_torque_n_m(), mu * w * s * r * l) < 1e-12);
        // On bottom: the compression does not press a straight string on the wall.
        let drill = run(Operation::RotatingOnBottom {
            wob_n: 50e3,
            tob_n_m: 5e3,
        });
        assert!(rel(drill.hook_load_n(), w * l * c - 50e3) < 1e-12);
        assert!(rel(drill.surface_torque_n_m(), 5e3 + mu * w * s * r * l) < 1e-12);
        let slide = run(Operation::SlidingOnBottom { wob_n: 50e3 });
        assert!(rel(slide.hook_load_n(), w * l * (c - mu * s) - 50e3) < 1e-12);
        // Reaming: the friction split by the contact point's speeds.
        let (v, omega): (f64, f64) = (0.2, 12.0);
        let u = v.hypot(omega * r);
        let ream = run(Operation::Reaming {
            axial_speed_m_s: v,
            rotary_speed_rad_s: omega,
        });
        assert!(rel(ream.hook_load_n(), w * l * (c - mu * s * v / u)) < 1e-12);
        assert!(
            rel(
                ream.surface_torque_n_m(),
                mu * w * s * r * l * omega * r / u
            ) < 1e-12
        );
        // Its limits are the named operations.
        for (v, omega, named) in [(1.0, 0.0, &inn), (-3.0, 0.0, &out), (0.0, 5.0, &rot)] {
            let p = run(Operation::Reaming {
                axial_speed_m_s: v,
                rotary_speed_rad_s: omega,
            });
            assert!(rel(p.hook_load_n(), named.hook_load_n()) < 1e-12);
            assert!((p.surface_torque_n_m() - named.surface_torque_n_m()).abs() < 1e-9);
        }
    }

    /// Vertical to 500 m, a 3°/30 m build to 90° at 1400 m, horizontal to 2400 m.
    fn build_path() -> WellPath {
        WellPath::new(&[
            st(0.0, 0.0, 0.0),
            st(500.0, 0.0, 0.0),
            st(1400.0, 90.0, 0.0),
            st(2400.0, 90.0, 0.0),
        ])
        .unwrap()
    }

    /// A weightless string with tension T₀ at the bottom, pulled through a bend of β:
    /// T_top = T₀ e^{μβ} (the capstan); pushed in, T₀ e^{−μβ}. N' = T/R in the bend.
    #[test]
    fn weightless_string_in_a_bend_is_the_capstan() {
        let path = build_path();
        let (mu, t0) = (0.3, 50e3);
        let string = [el(2400.0, 0.0, 0.08, mu)];
        let r = 900.0 / (PI / 2.0);
        for (v, want) in [
            (-1.0, t0 * (mu * PI / 2.0).exp()),
            (1.0, t0 * (-mu * PI / 2.0).exp()),
        ] {
            let p = integrate(&path, &string, 0.0, 2400.0, [t0, 0.0], [v, 0.0], 240);
            assert!(
                rel(p.hook_load_n(), want) < 1e-11,
                "{} vs {want}",
                p.hook_load_n()
            );
            for i in 0..p.md_m.len() {
                let s = p.md_m[i];
                let want_n = if (500.0..1400.0).contains(&s) {
                    p.tension_n[i] / r
                } else {
                    0.0
                };
                assert!((p.normal_force_n_m[i] - want_n).abs() < 1e-9, "{s}");
            }
        }
        // The error of RK4 falls like h⁴ on a smooth bend (the string in the bend only,
        // so that every refinement halves every step).
        let bend = [el(900.0, 0.0, 0.08, mu)];
        let err = |n| {
            let p = integrate(&path, &bend, 500.0, 1400.0, [t0, 0.0], [-1.0, 0.0], n);
            rel(p.hook_load_n(), t0 * (mu * PI / 2.0).exp())
        };
        let (e1, e2, e4) = (err(1), err(2), err(4));
        assert!(e1 > 10.0 * e2 && e2 > 10.0 * e4, "{e1} {e2} {e4}");
    }

    /// A heavy string through the build, where the string crosses from the low side to
    /// the high side of the bend (N' passes through 0): no closed form, but the hook load
    /// and the surface torque converge at RK4's order as the steps halve (the elements
    /// end at the stations, so every refinement halves every step).
    #[test]
    fn discretisation_converges() {
        let path = build_path();
        let string = [
            el(500.0, 290.0, 0.08, 0.3),
            el(900.0, 290.0, 0.08, 0.3),
            el(400.0, 290.0, 0.08, 0.3),
            el(600.0, 1500.0, 0.1, 0.3),
        ];
        let drill = Operation::RotatingOnBottom {
            wob_n: 80e3,
            tob_n_m: 6e3,
        };
        for op in [Operation::TrippingOut, Operation::TrippingIn, drill] {
            let run = |n| soft_string(&path, &string, 0.0, op, n).unwrap();
            let fine = run(1024);
            let errs: Vec<f64> = [1, 2, 4, 8, 16, 32]
                .iter()
                .map(|&n| {
                    let p = run(n);
                    rel(p.hook_load_n(), fine.hook_load_n())
                        + (p.surface_torque_n_m() - fine.surface_torque_n_m()).abs()
                            / fine.surface_torque_n_m().abs().max(1.0)
                })
                .collect();
            // One step over the whole bend is not yet in RK4's asymptotic range (its error
            // can be smaller by luck than two steps'); from two steps on, ×1/8 or better.
            for w in errs[1..].windows(2) {
                assert!(w[1] < w[0] / 8.0, "{op:?}: {errs:?}");
            }
            assert!(
                errs[5] < 1e-8 && errs[5] < errs[0] / 1e4,
                "{op:?}: {errs:?}"
            );
        }
        // The drilling case does cross: the in-plane wall force changes sign in the bend.
        let p = soft_string(&path, &string, 0.0, drill, 64).unwrap();
        let sides: Vec<f64> = (0..p.md_m.len())
            .filter(|&i| p.md_m[i] > 500.0 && p.md_m[i] < 1400.0)
            .map(|i| in_plane(&path.at(p.md_m[i]), &string[1], p.tension_n[i]))
            .collect();
        assert!(sides.iter().any(|&g| g > 0.0) && sides.iter().any(|&g| g < 0.0));
    }

    /// Johancsik's own cell recursion (SPE 11380: ΔT = W cos θ̄ ± μ F_n, ΔM = μ F_n r,
    /// F_n = [(T Δφ sin θ̄)² + (T Δθ + W sin θ̄)²]^½) on a path that builds and turns at
    /// once: the vector form's N' is his F_n per length, azimuth term included. His
    /// recursion is first order in the cell length, so the gap must fall about 4× with 4×
    /// the cells, not only be small.
    #[test]
    fn agrees_with_the_johancsik_cell_recursion_in_a_build_and_turn() {
        let path = WellPath::new(&[
            st(0.0, 0.0, 0.0),
            st(300.0, 0.0, 60.0),
            st(900.0, 40.0, 60.0),
            st(1500.0, 60.0, 120.0),
            st(2100.0, 60.0, 120.0),
        ])
        .unwrap();
        let (w, r, mu) = (350.0, 0.09, 0.25);
        let string = [el(2100.0, w, r, mu)];
        // (hook load, surface torque) by the cell recursion; `out`: pulling out, else rotating.
        let cells = |n: usize, out: bool| {
            let ds = 2100.0 / n as f64;
            let (mut t, mut m) = (0.0, 0.0);
            for i in (0..n).rev() {
                let (up, low) = (path.at(i as f64 * ds), path.at((i + 1) as f64 * ds));
                let theta = 0.5 * (up.inclination_rad + low.inclination_rad);
                let d_theta = up.inclination_rad - low.inclination_rad;
                let d_phi = up.azimuth_rad - low.azimuth_rad;
                let weight = w * ds;
                let f_n = ((t * d_phi * theta.sin()).powi(2)
                    + (t * d_theta + weight * theta.sin()).powi(2))
                .sqrt();
                t += weight * theta.cos();
                if out {
                    t += mu * f_n;
                } else {
                    m += mu * f_n * r;
                }
            }
            (t, m)
        };
        let out = soft_string(&path, &string, 0.0, Operation::TrippingOut, 64).unwrap();
        let rot = soft_string(&path, &string, 0.0, Operation::RotatingOffBottom, 64).unwrap();
        let gaps = |n| {
            let ((t_out, _), (t_rot, m_rot)) = (cells(n, true), cells(n, false));
            [
                rel(out.hook_load_n(), t_out),
                rel(rot.hook_load_n(), t_rot),
                rel(rot.surface_torque_n_m(), m_rot),
            ]
        };
        let (coarse, fine) = (gaps(4200), gaps(16800));
        for i in 0..3 {
            assert!(
                fine[i] < 1e-4 && fine[i] < coarse[i] / 3.0,
                "{coarse:?} {fine:?}"
            );
        }
    }

    #[test]
    fn bad_inputs_are_refused_by_name() {
        let path = build_path();
        let good = el(1000.0, 300.0, 0.08, 0.3);
        let err = |string: &[StringElement], top: f64, op: Operation, n: usize| {
            crate::error_chain(&soft_string(&path, string, top, op, n).unwrap_err())
        };
        let op = Operation::TrippingOut;
        assert_eq!(err(&[], 0.0, op, 4), "soft string: no string elements");
        assert_eq!(
            err(&[good, el(0.0, 1.0, 0.1, 0.2)], 0.0, op, 4),
            "soft string: element 2 (from the top): length_m 0 is outside (0, ∞) m"
        );
        assert_eq!(
            err(&[el(10.0, f64::NAN, 0.1, 0.2)], 0.0, op, 4),
            "soft string: element 1 (from the top): weight_per_length_n_m NaN is outside the \
             finite numbers"
        );
        assert_eq!(
            err(&[el(10.0, 1.0, -0.1, 0.2)], 0.0, op, 4),
            "soft string: element 1 (from the top): contact_radius_m -0.1 is outside [0, ∞) m"
        );
        assert_eq!(
            err(&[el(10.0, 1.0, 0.1, 1.5)], 0.0, op, 4),
            "soft string: element 1 (from the top): friction_factor 1.5 is outside 0–1"
        );
        assert_eq!(
            err(&[good], -1.0, op, 4),
            "soft string: top measured depth -1 m is outside [0, ∞)"
        );
        assert_eq!(
            err(&[good], 0.0, op, 0),
            "soft string: 0 steps per element is outside 1–100000"
        );
        assert_eq!(
            err(
                &[good],
                0.0,
                Operation::SlidingOnBottom {
                    wob_n: f64::INFINITY
                },
                4
            ),
            "soft string: operation's wob_n inf is not a finite number"
        );
        assert_eq!(
            err(&[good, good, good], 0.0, op, 4),
            "soft string: the well path does not reach the bit: well.survey ends at measured \
             depth 2400 m, shallower than the string's depth 3000 m: give stations down to the bit"
        );
    }
}
