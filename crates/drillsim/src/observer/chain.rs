//! The observers' own linear models: the string as a lumped chain (SPEC §1's lumping, with
//! the observer's segment count), torsional with the DC motor and axial with the derrick
//! spring, each with its unknown bit load (torque on bit, WOB) as a random-walk state.
//!
//! Everything nonlinear in the string sits at the bit (SPEC §4) or in the mud drag; the
//! chains are linear apart from the drag, which is linearised about the mean flow at rest.
//! So the models need only what a driller knows (the pipe tally, the BHA, the mud), and the
//! bit–rock law is left to the estimates.

use crate::model::geometry::{segments, Segment};
use crate::model::Params;
use faer::Mat;

/// The coarse chain's model error, as a torque noise on every node: 5 % of 10 kN m.
const MODEL_ERROR: f64 = 0.05;

/// A linear model ż = A z + B u, y = C z, with the indices the observer reads.
#[derive(Clone, Debug)]
pub struct LinearModel {
    /// State matrix A.
    pub a: Mat<f64>,
    /// Input matrix B.
    pub b: Mat<f64>,
    /// Output matrix C.
    pub c: Mat<f64>,
    /// Nominal size of each state (the scaling of the observer's design).
    pub scale: Vec<f64>,
    /// Index of the bit speed (or velocity), the bit load as a combination of states
    /// (torque on bit; WOB = k_c d + c_c (v_b − ṡ)), and the range of the twists (or
    /// compressions).
    pub bit_speed: usize,
    /// The bit load as a combination of states: (state, coefficient).
    pub load: Vec<(usize, f64)>,
    /// Indices of the twists (or compressions).
    pub twists: std::ops::Range<usize>,
    /// Process-noise intensity of each state (its rate's standard deviation squared).
    pub process: Vec<f64>,
    /// The chain: node inertias (masses), spring stiffnesses, ground damping per node and
    /// (axial) the constant force on each node; for the static starts.
    pub inertia: Vec<f64>,
    /// Spring stiffnesses.
    pub stiffness: Vec<f64>,
    /// Ground damping per node.
    pub ground: Vec<f64>,
    /// Constant force on each node (axial: the buoyed weights' axial part less the mud
    /// drag at rest; torsional: the wall's friction torque in an inclined well, < 0).
    pub force: Vec<f64>,
    /// The rate a constant load adds to each state, ż = A z + B u + `drift` (torsional: the
    /// wall friction over each node's inertia); empty when there is none (a vertical
    /// well), so the vertical string's arithmetic is unchanged.
    pub drift: Vec<f64>,
}

impl LinearModel {
    /// Torsional steady state: every node at `speed`, the motor current `current`, the bit
    /// taking what the motor gives less the ground losses, each spring the torque of the
    /// bit plus the losses below it.
    pub fn torsional_steady(&self, speed: f64, current: f64, torque_per_amp: f64) -> Vec<f64> {
        let n = self.inertia.len();
        let mut z = vec![0.0; self.a.nrows()];
        z[0] = current;
        for i in 0..n {
            z[1 + i] = speed;
        }
        let losses: f64 = self.ground.iter().sum::<f64>() * speed;
        let wall: f64 = self.force.iter().sum();
        let tob = torque_per_amp * current - losses + wall;
        z[self.load[0].0] = tob;
        for k in 0..n - 1 {
            let below: f64 = self.ground[k + 1..].iter().sum::<f64>() * speed;
            let wall_below: f64 = self.force[k + 1..].iter().sum();
            z[self.twists.start + k] = (tob + below - wall_below) / self.stiffness[k];
        }
        z
    }

    /// Axial static state at the hook load `hook_load`: at rest, the WOB the model's
    /// forces leave, each spring compressed by the WOB less the forces below it.
    pub fn axial_static(&self, hook_load: f64, derrick_stiffness: f64) -> Vec<f64> {
        let n = self.inertia.len();
        let mut z = vec![0.0; self.a.nrows()];
        let total: f64 = self.force.iter().sum();
        let wob = (total - hook_load).max(0.0);
        // The contact's compression carries the WOB (the first load term is k_c d).
        let (d, kc) = self.load[0];
        z[d] = wob / kc;
        z[self.twists.end] = hook_load / derrick_stiffness;
        for k in 0..n - 1 {
            let below: f64 = self.force[k + 1..].iter().sum();
            z[self.twists.start + k] = (wob - below) / self.stiffness[k];
        }
        z
    }
}

/// The chain's springs in A: spring k (stiffness, damping) between nodes k and k+1 carries
/// F_k = k q_k + c (v_k − v_{k+1}) out of node k into node k+1 (a twist's torque, or a
/// compression's force), and q̇_k = v_k − v_{k+1}. Speeds start at row `speed`, the spring
/// states at `spring`.
fn couple(a: &mut Mat<f64>, speed: usize, spring: usize, springs: &[(f64, f64)], inertia: &[f64]) {
    for (k, &(stiffness, damping)) in springs.iter().enumerate() {
        for (node, sign) in [(k, -1.0), (k + 1, 1.0)] {
            let j = inertia[node];
            a[(speed + node, spring + k)] += sign * stiffness / j;
            a[(speed + node, speed + k)] += sign * damping / j;
            a[(speed + node, speed + k + 1)] -= sign * damping / j;
        }
        a[(spring + k, speed + k)] = 1.0;
        a[(spring + k, speed + k + 1)] = -1.0;
    }
}

/// The observer's segments: the scenario's string with the observer's segment counts and
/// its model scales.
pub fn observer_segments(s: &Params) -> Vec<Segment> {
    let o = s.observer();
    let mut string = s.string().clone();
    string.kelly.segments = 1;
    string.pipe.segments = o.pipe_segments;
    string.collar.segments = o.collar_segments;
    distribute_segments(&mut string, o.pipe_segments, o.collar_segments);
    let mut segs = segments(&string, s.material(), s.well(), s.mud());
    for g in &mut segs {
        g.inertia_kg_m2 *= s.observer().inertia_scale;
        g.mass_kg *= s.observer().inertia_scale;
        g.torsional_stiffness_n_m_rad *= s.observer().stiffness_scale;
        g.axial_stiffness_n_m *= s.observer().stiffness_scale;
    }
    segs
}

/// A listed string's observer chain: each kind's segments shared among its sections by
/// length (at least one each), so the pipe gets about `pipe` segments and the BHA `collar`.
fn distribute_segments(st: &mut crate::scenario::StringSpec, pipe: u32, collar: u32) {
    use crate::scenario::SectionKind;
    let lengths: Vec<f64> = (0..st.section.len())
        .map(|k| st.listed_length_m(k))
        .collect();
    for (kind, count) in [(SectionKind::Pipe, pipe), (SectionKind::Collar, collar)] {
        let total: f64 = (0..lengths.len())
            .filter(|&k| st.section[k].kind == kind)
            .map(|k| lengths[k])
            .sum();
        for (k, sec) in st.section.iter_mut().enumerate() {
            if sec.kind == kind {
                sec.segments = Some(((count as f64 * lengths[k] / total).round() as u32).max(1));
                sec.segment_length_m = None;
            }
        }
    }
}

/// Torsional chain with the motor: z = [I, ω_0 … ω_{n−1}, θ_0 … θ_{n−2}, T_b]; u = \[V\];
/// y = [table speed, current] and, with `surface_torque`, the kelly's torque.
pub fn torsional(s: &Params, surface_torque: bool) -> LinearModel {
    let segs = observer_segments(s);
    let mo = s.motor();
    let n = segs.len() + 1;
    let nz = 2 * n + 1;
    let (iw, it, ib) = (1, 1 + n, 2 * n);
    let mut inertia: Vec<f64> = segs.iter().map(|g| g.inertia_kg_m2).collect();
    inertia[0] += mo.drive_inertia() * s.observer().inertia_scale;
    inertia.push(s.bit().inertia() * s.observer().inertia_scale);
    let mut ground: Vec<f64> = segs.iter().map(|g| g.mud_torque).collect();
    ground[0] += mo.table_damping_n_m_s;
    ground.push(s.bit().mud_torque_n_m_s);
    let walls = wall_loads(s, &segs);
    let nk = mo.gear_ratio * mo.torque_constant_n_m_a;
    let mut a = Mat::<f64>::zeros(nz, nz);
    a[(0, 0)] = -mo.resistance_ohm / mo.inductance_h;
    a[(0, iw)] = -nk / mo.inductance_h;
    a[(iw, 0)] = nk / inertia[0];
    for i in 0..n {
        a[(iw + i, iw + i)] -= ground[i] / inertia[i];
    }
    let springs: Vec<(f64, f64)> = segs
        .iter()
        .map(|g| (g.torsional_stiffness_n_m_rad, g.torsional_damping_n_m_s_rad))
        .collect();
    couple(&mut a, iw, it, &springs, &inertia);
    a[(iw + n - 1, ib)] = -1.0 / inertia[n - 1];
    let mut b = Mat::<f64>::zeros(nz, 1);
    b[(0, 0)] = 1.0 / mo.inductance_h;
    let rows = if surface_torque { 3 } else { 2 };
    let mut c = Mat::<f64>::zeros(rows, nz);
    c[(0, iw)] = 1.0;
    c[(1, 0)] = 1.0;
    if surface_torque {
        c[(2, it)] = segs[0].torsional_stiffness_n_m_rad;
        c[(2, iw)] = segs[0].torsional_damping_n_m_s_rad;
        c[(2, iw + 1)] = -segs[0].torsional_damping_n_m_s_rad;
    }
    let omega = s.operation().rotary_speed_rad_s.max(1.0);
    let torque = 1e4;
    let mut scale = vec![0.0; nz];
    let mut process = vec![0.0; nz];
    scale[0] = torque / nk;
    process[0] = (10.0f64).powi(2);
    for i in 0..n {
        scale[iw + i] = omega;
        // Model error of the coarse chain, as an angular acceleration noise.
        process[iw + i] = (MODEL_ERROR * torque / inertia[i]).powi(2);
    }
    for (k, g) in segs.iter().enumerate() {
        scale[it + k] = torque / g.torsional_stiffness_n_m_rad;
        process[it + k] = (1e-3 * omega).powi(2);
    }
    scale[ib] = torque;
    process[ib] = s.observer().tob_rate(s.observer_feeds_drive()).powi(2);
    LinearModel {
        a,
        b,
        c,
        scale,
        bit_speed: iw + n - 1,
        load: vec![(ib, 1.0)],
        twists: it..it + n - 1,
        process,
        stiffness: segs.iter().map(|g| g.torsional_stiffness_n_m_rad).collect(),
        force: if walls.is_empty() {
            vec![0.0; n]
        } else {
            walls.iter().map(|w| -w.torque_n_m).chain([0.0]).collect()
        },
        drift: if walls.is_empty() {
            vec![]
        } else {
            let mut d = vec![0.0; nz];
            for (i, w) in walls.iter().enumerate() {
                d[iw + i] = -w.torque_n_m / inertia[i];
            }
            d
        },
        inertia,
        ground,
    }
}

/// Axial chain with the derrick spring and the bit on the rock:
/// z = [v_0 … v_{n−1}, e_0 … e_{n−2}, s_d, d, ṡ]; u = [1, δQ, v_block]; y = [hook load].
/// The bit sits on the contact spring and damper of Eq. 1 (compression d, WOB =
/// k_c d + c_c (v_b − ṡ)); the rock surface's speed ṡ (the ROP plus the bit's profile, Eq. 2)
/// is the unknown input, a random walk. The constant input carries the buoyed weights and the
/// mud drag at rest; δQ = Q − Q_m is the pump's pulsation (the rig knows its pumps); the
/// block speed is measured at the drawworks. A bit off bottom is outside the model: its WOB
/// estimate goes below zero, which is what the bounce detection looks for.
pub fn axial(s: &Params) -> LinearModel {
    let segs = observer_segments(s);
    let n = segs.len() + 1;
    let nz = 2 * n + 2;
    let (iv, ie, id, ic, ir) = (0, n, 2 * n - 1, 2 * n, 2 * n + 1);
    let q = s.mud().flow_mean_m3_s;
    let mut mass: Vec<f64> = segs.iter().map(|g| g.mass_kg).collect();
    mass[0] += s.rig().swivel_mass_kg;
    mass.push(s.bit().mass_kg * s.observer().inertia_scale);
    let mut force = vec![0.0; n];
    let mut damping = vec![0.0; n];
    let mut pulse = vec![0.0; n];
    let walls = wall_loads(s, &segs);
    let omega_d = s.operation().rotary_speed_rad_s.abs().max(1.0);
    for (i, g) in segs.iter().enumerate() {
        force[i] = g.weight_n * axial_part(s, i, g);
        if let Some(w) = walls.get(i) {
            // The wall's drag μ N v / |v_c| about steady rotation (|v_c| ≈ ω r_c): a
            // damping; its torque is the torsional chain's constant load.
            if w.contact_radius_m > 0.0 {
                damping[i] += w.torque_n_m / (w.contact_radius_m.powi(2) * omega_d);
            }
        }
        if g.annulus_drag > 0.0 {
            // B2 about v = 0: −a |V_a + v| (V_a + v) ≈ −a V_a² − 2 a V_a (v + δQ/A_a).
            let va = q / g.annulus_area_m2;
            force[i] -= g.annulus_drag * va * va;
            damping[i] += 2.0 * g.annulus_drag * va;
            pulse[i] -= 2.0 * g.annulus_drag * va / g.annulus_area_m2;
        }
        if g.bore_drag > 0.0 && g.bore_area_m2 > 0.0 {
            // B3: +b |V_p − v| (V_p − v) ≈ b V_p² + 2 b V_p (δQ/A_p − v).
            let vp = q / g.bore_area_m2;
            force[i] += g.bore_drag * vp * vp;
            damping[i] += 2.0 * g.bore_drag * vp;
            pulse[i] += 2.0 * g.bore_drag * vp / g.bore_area_m2;
        }
    }
    force[0] += s.rig().swivel_mass_kg * s.well().gravity_m_s2;
    let buoy = 1.0 - s.mud().density_kg_m3 / s.material().density_kg_m3;
    let bit_md = segs.last().map_or(0.0, |g| g.top_m + g.length_m) - s.string().kelly.length_m;
    force[n - 1] =
        s.bit().mass_kg * s.well().gravity_m_s2 * buoy * s.well_path().at(bit_md).tangent[2];
    let kd = s.rig().derrick_stiffness_n_m;
    let mut a = Mat::<f64>::zeros(nz, nz);
    let mut b = Mat::<f64>::zeros(nz, 3);
    for i in 0..n {
        a[(iv + i, iv + i)] -= damping[i] / mass[i];
        b[(iv + i, 0)] = force[i] / mass[i];
        b[(iv + i, 1)] = pulse[i] / mass[i];
    }
    let springs: Vec<(f64, f64)> = segs
        .iter()
        .map(|g| (g.axial_stiffness_n_m, g.axial_damping_n_s_m))
        .collect();
    couple(&mut a, iv, ie, &springs, &mass);
    a[(iv, id)] = -kd / mass[0];
    a[(id, iv)] = 1.0;
    b[(id, 2)] = -1.0;
    // The contact on the bit node: −k_c d − c_c (v_b − ṡ); ḋ = v_b − ṡ.
    let (kc, cc) = (
        s.rock().contact_stiffness_n_m,
        s.rock().contact_damping_n_s_m,
    );
    let mb = mass[n - 1];
    a[(iv + n - 1, ic)] -= kc / mb;
    a[(iv + n - 1, iv + n - 1)] -= cc / mb;
    a[(iv + n - 1, ir)] += cc / mb;
    a[(ic, iv + n - 1)] = 1.0;
    a[(ic, ir)] = -1.0;
    let mut c = Mat::<f64>::zeros(1, nz);
    c[(0, id)] = kd;
    let wob = s.operation().wob_n.max(1e4);
    let mut scale = vec![0.0; nz];
    let mut process = vec![0.0; nz];
    for i in 0..n {
        scale[iv + i] = 0.1;
        process[iv + i] = (0.02 * wob / mass[i]).powi(2);
    }
    for (k, g) in segs.iter().enumerate() {
        scale[ie + k] = wob / g.axial_stiffness_n_m;
        process[ie + k] = 1e-8;
    }
    scale[id] = 1e6 / kd;
    process[id] = 1e-8;
    scale[ic] = wob / kc;
    process[ic] = 1e-12;
    scale[ir] = 0.01;
    process[ir] = s.observer().surface_acceleration_m_s2.powi(2);
    LinearModel {
        a,
        b,
        c,
        scale,
        bit_speed: iv + n - 1,
        load: vec![(ic, kc), (iv + n - 1, cc), (ir, -cc)],
        twists: ie..ie + n - 1,
        process,
        stiffness: segs.iter().map(|g| g.axial_stiffness_n_m).collect(),
        inertia: mass,
        ground: damping,
        force,
        drift: vec![],
    }
}

/// The wall contact of one observer segment in an inclined well, at steady drilling.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallLoad {
    /// The wall's friction torque on the segment while it rotates (N m, > 0): μ N r_c.
    pub torque_n_m: f64,
    /// The contact radius r_c (m).
    pub contact_radius_m: f64,
}

/// The axial part t_z of the weight of observer segment `i` (1 above the table).
fn axial_part(s: &Params, _i: usize, g: &Segment) -> f64 {
    if g.section.in_hole() && !s.well_path().is_vertical() {
        let md = g.top_m - s.string().kelly.length_m + 0.5 * g.length_m;
        s.well_path().at(md).tangent[2]
    } else {
        1.0
    }
}

/// The wall loads of the observer's segments `segs` in steady drilling at the operating
/// point: the soft string's normal force N = |T κ dx + W⊥| (the model's, docs/model.md
/// "Along-string friction") with the tension T of the weights' axial parts below less the
/// WOB, and the kinetic friction factor of the hole there. Empty in a vertical well.
/// The observer knows what a driller's torque & drag model knows: the survey, the pipe
/// tally and the friction factors; it takes the load as constant about steady rotation
/// (a segment that stops is outside its model, as a bit off bottom is).
pub fn wall_loads(s: &Params, segs: &[Segment]) -> Vec<WallLoad> {
    if s.well_path().is_vertical() {
        return vec![];
    }
    let kelly = s.string().kelly.length_m;
    let buoy = 1.0 - s.mud().density_kg_m3 / s.material().density_kg_m3;
    let bit_md = segs.last().map_or(0.0, |g| g.top_m + g.length_m) - kelly;
    let bit_weight =
        s.bit().mass_kg * s.well().gravity_m_s2 * buoy * s.well_path().at(bit_md).tangent[2];
    let axial: Vec<f64> = segs
        .iter()
        .enumerate()
        .map(|(i, g)| g.weight_n * axial_part(s, i, g))
        .collect();
    let mut below = bit_weight - s.operation().wob_n;
    let mut out = vec![
        WallLoad {
            torque_n_m: 0.0,
            contact_radius_m: 0.0
        };
        segs.len()
    ];
    for i in (0..segs.len()).rev() {
        let g = &segs[i];
        // Tension at the segment's middle (N, > 0 in tension).
        let tension = below + 0.5 * axial[i];
        below += axial[i];
        if !g.section.in_hole() {
            continue;
        }
        let md = g.top_m - kelly + 0.5 * g.length_m;
        let at = s.well_path().at(md);
        let (t, kappa) = (at.tangent, at.curvature);
        let w = g.weight_n;
        let w_perp = [-w * t[2] * t[0], -w * t[2] * t[1], w * (1.0 - t[2] * t[2])];
        let dx = g.length_m;
        let n_vec = [
            tension * kappa[0] * dx + w_perp[0],
            tension * kappa[1] * dx + w_perp[1],
            tension * kappa[2] * dx + w_perp[2],
        ];
        let normal = (n_vec[0].powi(2) + n_vec[1].powi(2) + n_vec[2].powi(2)).sqrt();
        let mu = s.well().hole_at(md).friction_factor;
        out[i] = WallLoad {
            torque_n_m: mu * normal * g.contact_radius_m,
            contact_radius_m: g.contact_radius_m,
        };
    }
    out
}
