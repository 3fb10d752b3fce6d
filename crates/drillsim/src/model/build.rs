//! The drillstring as a bond graph (the paper's Fig. C1, SPEC §1–5).
//!
//! Mechanical chains use the mobility analogy: a 1-junction per node (common velocity,
//! forces summed), a 0-junction per segment compliance that forms the relative velocity
//! of its two nodes, and a 1-junction below it holding the C and its Kelvin–Voigt R.
//! Axial positive down; a spring's displacement is its compression (negative in tension);
//! a torsional spring's displacement is its twist (upper node ahead of the lower).

use super::laws::{external, DrillLaw, Layered};
use super::Params;
use crate::bitlaws::BitLaw;
use crate::bondgraph::{BondId, CLaw, ElemId, Graph, Kind, RLaw, Signal, Source};

/// Where the model's named quantities live in the graph.
#[derive(Clone, Debug, Default)]
pub struct Handles {
    /// Axial I per node (segment tops, then the bit).
    pub axial_mass: Vec<ElemId>,
    /// Axial C per segment (compression).
    pub axial_spring: Vec<ElemId>,
    /// Bond carrying each axial segment force (compression + damping) into its lower node.
    pub axial_force_bond: Vec<BondId>,
    /// The derrick and cable spring.
    pub derrick: ElemId,
    /// The bit's contact spring on the rock.
    pub contact: ElemId,
    /// A law with memory: the rock face's offset from the moving frame, and the bond of its
    /// rate (the face's advance less the frame's).
    pub face: Option<(ElemId, BondId)>,
    /// Bond whose effort is the contact force (WOB) and whose flow is ḋ.
    pub contact_bond: BondId,
    /// Torsional I per node (segment tops, then the bit).
    pub torsional_inertia: Vec<ElemId>,
    /// Torsional C per segment (twist).
    pub torsional_spring: Vec<ElemId>,
    /// Bond carrying each segment's transmitted torque (twist + damping) into its lower node.
    pub torque_bond: Vec<BondId>,
    /// Mud torque R on the bit node and its bond.
    pub bit_mud_bond: BondId,
    /// The bit–rock torque element.
    pub bit_rock: ElemId,
    /// The bond of the bit–rock torque.
    pub bit_rock_bond: BondId,
    /// The armature inductance (motor drives) or the STRS virtual spring (STRS).
    pub motor_inductance: Option<ElemId>,
    /// The STRS virtual spring (STRS drives).
    pub strs_spring: Option<ElemId>,
    /// Whether the drive is a torque source on the table (its torque the DRIVE input).
    pub torque_source: bool,
    /// Bond whose effort is the drive's torque on the rotary table.
    pub drive_bond: BondId,
    /// Integrator of the bit speed: the bit angle.
    pub bit_angle: ElemId,
    /// Integrator of the table speed: the table angle.
    pub table_angle: ElemId,
    /// Integrator of the rate of penetration: the drilled depth.
    pub drilled_depth: ElemId,
    /// The mud pump's flow block.
    pub pump_flow: ElemId,
    /// The rate-of-penetration block (Eq. 10).
    pub rop: ElemId,
    /// Bond into the hook's flow source (its flow is the hook velocity relative to the
    /// hole bottom) and the integrator of that velocity: the hook position (m, down).
    pub hook_bond: BondId,
    /// Integrator of the hook velocity: the hook position (m, down).
    pub hook_position: ElemId,
    /// Integrators of the controllers: the drive's reference angle and the autodriller's
    /// integral term (block-diagram states beside the bond graph, as in the paper's
    /// 20-sim model).
    pub reference_angle: ElemId,
    /// The autodriller's integral term.
    pub autodriller_integral: ElemId,
    /// Integrators of the drive's filter states, as many as the run's drives declare
    /// (the most of the initial drive and the scheduled ones).
    pub drive_filters: Vec<ElemId>,
}

/// Builds the graph of the validated parameters `p`: its lumped segments and its formation
/// layers (the first is the scenario's `[rock]`).
pub fn build(p: &Params) -> (Graph<DrillLaw>, Handles) {
    let s = p;
    let (segs, layers) = (p.segments(), p.layers());
    let mut g: Graph<DrillLaw> = Graph::new();
    let mut h = Handles::default();
    let n = segs.len();
    let mo = s.motor();
    let mud = s.mud();

    let pump = g.add(
        "mud pump flow Q(t)",
        Kind::Block(
            if mud.flow_mean_m3_s > 0.0 {
                DrillLaw::PumpFlow {
                    ratio: mud.flow_amplitude_m3_s / mud.flow_mean_m3_s,
                    amplitude: 0.0,
                    omega: mud.flow_frequency_rad_s,
                }
            } else {
                DrillLaw::PumpFlow {
                    ratio: 0.0,
                    amplitude: mud.flow_amplitude_m3_s,
                    omega: mud.flow_frequency_rad_s,
                }
            },
            vec![Signal::Time, Signal::External(external::FLOW)],
        ),
    );
    h.pump_flow = pump;

    // ---- Axial chain ----
    let mut ax_nodes = vec![];
    for (i, seg) in segs.iter().enumerate() {
        let label = seg.label();
        let node = g.one(format!("axial node [{label}]"));
        let mut mass = seg.mass_kg;
        let mut weight = seg.weight_n;
        if i == 0 {
            mass += s.rig().swivel_mass_kg;
            weight += s.rig().swivel_mass_kg * s.well().gravity_m_s2;
        }
        let m = g.inertia(format!("mass [{label}]"), mass);
        g.bond(node, m);
        h.axial_mass.push(m);
        // Along the hole only the weight's axial part pulls (cos θ); the part across it
        // presses on the wall (`wall_contact`).
        if seg.section.in_hole() {
            weight *= p.well_path().at(p.segment_mid_md_m(i)).tangent[2];
        }
        let w = g.se(format!("buoyed weight [{label}]"), Source::Constant(weight));
        g.bond(w, node);
        if seg.bore_drag > 0.0 && seg.bore_area_m2 > 0.0 {
            // B3: mud in the bore at V_p = Q / (π r_i²) drags the segment along.
            let j = g.zero(format!("bore flow [{label}]"));
            let v = g.sf(
                format!("bore mud velocity [{label}]"),
                Source::Scaled(1.0 / seg.bore_area_m2, Signal::Block(pump)),
            );
            g.bond(v, j);
            g.bond(j, node);
            let r = g.add(
                format!("bore drag [{label}]"),
                Kind::R(RLaw::Quadratic(seg.bore_drag)),
            );
            g.bond(j, r);
        }
        if seg.annulus_drag > 0.0 {
            // B2: mud rising in the annulus at V_a = Q / (π (r_w² − r_o²)).
            let j = g.zero(format!("annulus flow [{label}]"));
            let v = g.sf(
                format!("annulus mud velocity [{label}]"),
                Source::Scaled(1.0 / seg.annulus_area_m2, Signal::Block(pump)),
            );
            g.bond(v, j);
            g.bond(node, j);
            let r = g.add(
                format!("annulus drag [{label}]"),
                Kind::R(RLaw::Quadratic(seg.annulus_drag)),
            );
            g.bond(j, r);
        }
        ax_nodes.push(node);
    }
    let bit_node = g.one("axial node [bit]");
    let bit_mass = g.inertia("mass [bit]", s.bit().mass_kg);
    g.bond(bit_node, bit_mass);
    h.axial_mass.push(bit_mass);
    let buoy = 1.0 - mud.density_kg_m3 / s.material().density_kg_m3;
    let bit_w = g.se(
        "buoyed weight [bit]",
        Source::Constant(
            s.bit().mass_kg
                * s.well().gravity_m_s2
                * buoy
                * p.well_path().at(s.string().depth_m).tangent[2],
        ),
    );
    g.bond(bit_w, bit_node);
    ax_nodes.push(bit_node);

    for (i, seg) in segs.iter().enumerate() {
        let label = seg.label();
        let rel = g.zero(format!("axial strain rate [{label}]"));
        g.bond(ax_nodes[i], rel);
        let force = g.bond(rel, ax_nodes[i + 1]);
        let comp = g.one(format!("axial compliance [{label}]"));
        g.bond(rel, comp);
        let c = g.spring(format!("axial spring [{label}]"), seg.axial_stiffness_n_m);
        g.bond(comp, c);
        let r = g.damper(format!("axial damping [{label}]"), seg.axial_damping_n_s_m);
        g.bond(comp, r);
        h.axial_spring.push(c);
        h.axial_force_bond.push(force);
    }
    // Cable and derrick spring between the swivel node and the hook. The hook's velocity
    // relative to the hole bottom is a flow source: zero while it is held (it advances
    // with the hole bottom, the paper's quasi-steady drilling), a ramp while the WOB set
    // point moves it, the block speed less the ROP while it is free.
    let hook = g.zero("hook");
    g.bond(ax_nodes[0], hook);
    h.derrick = g.spring("derrick spring", s.rig().derrick_stiffness_n_m);
    g.bond(hook, h.derrick);
    let layer = Signal::External(external::LAYER);

    // ---- Torsional chain ----
    let mut tor_nodes = vec![];
    for (i, seg) in segs.iter().enumerate() {
        let label = seg.label();
        let node = g.one(format!("torsional node [{label}]"));
        let inertia = if i == 0 {
            p.top_node_inertia_kg_m2()
        } else {
            seg.inertia_kg_m2
        };
        let j = g.inertia(format!("inertia [{label}]"), inertia);
        g.bond(node, j);
        h.torsional_inertia.push(j);
        if seg.mud_torque > 0.0 {
            let r = g.damper(format!("mud torque [{label}]"), seg.mud_torque);
            g.bond(node, r);
        }
        tor_nodes.push(node);
    }
    let bit_tnode = g.one("torsional node [bit]");
    let jb = g.inertia("inertia [bit]", s.bit().inertia());
    g.bond(bit_tnode, jb);
    h.torsional_inertia.push(jb);
    tor_nodes.push(bit_tnode);
    for (i, seg) in segs.iter().enumerate() {
        let label = seg.label();
        let rel = g.zero(format!("twist rate [{label}]"));
        g.bond(tor_nodes[i], rel);
        let torque = g.bond(rel, tor_nodes[i + 1]);
        let comp = g.one(format!("torsional compliance [{label}]"));
        g.bond(rel, comp);
        let c = g.spring(
            format!("torsional spring [{label}]"),
            seg.torsional_stiffness_n_m_rad,
        );
        g.bond(comp, c);
        let r = g.damper(
            format!("torsional damping [{label}]"),
            seg.torsional_damping_n_m_s_rad,
        );
        g.bond(comp, r);
        h.torsional_spring.push(c);
        h.torque_bond.push(torque);
    }
    let table = tor_nodes[0];
    let c_rt = g.damper("rotary table damping", mo.table_damping_n_m_s);
    g.bond(table, c_rt);

    // A speed source in series with a spring and a damper in parallel on the table: the
    // STRS's virtual elements, or the stiff coupling through which a recorded speed is
    // imposed (the spring's wind-up is the source's angle less the table's).
    let speed_source = match s.drive().plant() {
        crate::drives::Plant::SpeedSource { stiffness, damping } => Some((
            stiffness,
            damping,
            [
                "STRS speed set point",
                "STRS wind-up rate",
                "STRS virtual elements",
                "STRS virtual spring",
                "STRS virtual damper",
            ],
        )),
        crate::drives::Plant::ImposedSpeed { bandwidth_rad_s: w } => {
            // Critically damped at ω_c on the top node's inertia.
            let j = p.top_node_inertia_kg_m2();
            Some((
                j * w * w,
                2.0 * j * w,
                [
                    "recorded table speed",
                    "recorded speed coupling rate",
                    "recorded speed coupling",
                    "recorded speed coupling spring",
                    "recorded speed coupling damper",
                ],
            ))
        }
        crate::drives::Plant::Motor | crate::drives::Plant::ImposedTorque => None,
    };
    if let Some((stiffness_n_m_rad, damping_n_m_s_rad, names)) = speed_source {
        // ---- Top drive: STRS virtual elements (Fig. 8 d), or a recorded speed ----
        // An ideal speed source (the set point, an external input) in series with the
        // spring and damper in parallel, on the rotary table.
        let source = g.sf(
            names[0],
            Source::Scaled(1.0, Signal::External(external::DRIVE)),
        );
        let rel = g.zero(names[1]);
        g.bond(source, rel);
        h.drive_bond = g.bond(rel, table);
        let comp = g.one(names[2]);
        g.bond(rel, comp);
        let ks = g.spring(names[3], stiffness_n_m_rad);
        g.bond(comp, ks);
        let cs = g.damper(names[4], damping_n_m_s_rad);
        g.bond(comp, cs);
        h.strs_spring = Some(ks);
    } else if s.drive().plant() == crate::drives::Plant::ImposedTorque {
        // ---- Top drive: a recorded torque on the table (an effort source) ----
        let source = g.se(
            "recorded drive torque",
            Source::Scaled(1.0, Signal::External(external::DRIVE)),
        );
        h.drive_bond = g.bond(source, table);
        h.torque_source = true;
    } else {
        // ---- Top drive: DC motor (Eq. 12 rows 1, 3) ----
        let circuit = g.one("armature circuit");
        let v = g.se(
            "motor voltage",
            Source::Scaled(1.0, Signal::External(external::DRIVE)),
        );
        g.bond(v, circuit);
        let l = g.inertia("armature inductance", mo.inductance_h);
        g.bond(circuit, l);
        let rm = g.damper("armature resistance", mo.resistance_ohm);
        g.bond(circuit, rm);
        let gy = g.add(
            "motor constant",
            Kind::GY(crate::bondgraph::Modulus::Constant(
                mo.torque_constant_n_m_a,
            )),
        );
        g.bond(circuit, gy);
        let tf = g.add(
            "gearbox",
            Kind::TF(crate::bondgraph::Modulus::Constant(mo.gear_ratio)),
        );
        let shaft = g.one("motor shaft");
        g.bond(gy, shaft);
        g.bond(shaft, tf);
        h.drive_bond = g.bond(tf, table);
        h.motor_inductance = Some(l);
    }

    // ---- Bit–rock interaction (Eqs. 1–10) ----
    let bit_omega_bond = g.bonds_of(jb)[0];
    h.bit_angle = g.add("bit angle", Kind::Integrator(Signal::Flow(bit_omega_bond)));
    let table_omega_bond = g.bonds_of(h.torsional_inertia[0])[0];
    h.table_angle = g.add(
        "rotary table angle",
        Kind::Integrator(Signal::Flow(table_omega_bond)),
    );

    let contact_j = g.zero("bit penetration rate");
    g.bond(bit_node, contact_j);
    // A law with memory cuts its own bottom: the imposed profile is off in its layers.
    let profile = Layered(
        layers
            .iter()
            .map(|l| match l.bit_rock.blades() {
                Some(_) => (0.0, l.rock.bit_factor),
                None => (l.rock.surface_amplitude_m, l.rock.bit_factor),
            })
            .collect(),
    );
    let surface = g.sf(
        "rock surface rate",
        Source::Law(
            DrillLaw::SurfaceRate(profile.clone()),
            vec![
                Signal::State(h.bit_angle),
                Signal::Flow(bit_omega_bond),
                Signal::External(external::PROFILE),
                layer,
            ],
        ),
    );
    let surface_bond = g.bond(contact_j, surface);
    let contact_1 = g.one("rock contact");
    h.contact_bond = g.bond(contact_j, contact_1);
    h.contact = g.add(
        "rock stiffness",
        Kind::C(CLaw::Unilateral {
            stiffness: s.rock().contact_stiffness_n_m,
        }),
    );
    g.bond(contact_1, h.contact);
    let cd = g.add(
        "rock damping",
        Kind::R(RLaw::Law(
            DrillLaw::ContactDamper {
                damping: Layered(
                    layers
                        .iter()
                        .map(|l| l.rock.contact_damping_n_s_m)
                        .collect(),
                ),
                stiffness: s.rock().contact_stiffness_n_m,
            },
            vec![Signal::State(h.contact), layer],
        )),
    );
    g.bond(contact_1, cd);

    let bit_mud = g.damper("mud torque [bit]", s.bit().mud_torque_n_m_s);
    h.bit_mud_bond = g.bond(bit_tnode, bit_mud);
    let wob = Signal::Effort(h.contact_bond);
    let br = Layered(layers.iter().map(|l| l.bit_rock).collect());
    // The torque and the ROP read the drilled depth, which integrates the ROP: the two
    // laws are added first and given their signals once the depth exists.
    let placeholder = Kind::Block(DrillLaw::HookRate, vec![]);
    h.bit_rock = g.add("bit-rock torque", placeholder.clone());
    h.bit_rock_bond = g.bond(bit_tnode, h.bit_rock);
    h.rop = g.add("rate of penetration", placeholder);
    h.drilled_depth = g.add("drilled depth", Kind::Integrator(Signal::Block(h.rop)));
    // The cut's signals; a memoryless law reads none of them, and a law with memory has its
    // face offset put in below (so the Jacobian's pattern of the paper's law is unchanged).
    let cut = [
        Signal::External(external::PROFILE),
        Signal::External(external::CUT_SURFACE),
        Signal::External(external::CUT_SURFACE),
    ];
    let mut torque_signals = vec![
        wob,
        Signal::Effort(*h.torque_bond.last().expect("at least one segment")),
        Signal::Effort(h.bit_mud_bond),
        Signal::External(external::STICK),
        layer,
    ];
    torque_signals.extend(cut);
    g.set_kind(
        h.bit_rock,
        Kind::R(RLaw::Law(DrillLaw::BitTorque(br.clone()), torque_signals)),
    );
    let mut rop_signals = vec![wob, Signal::Flow(bit_omega_bond), layer];
    rop_signals.extend(cut);
    g.set_kind(h.rop, Kind::Block(DrillLaw::Rop(br.clone()), rop_signals));

    // A law with memory cuts its own face (`bitlaws::rgd`). The frame moves at the law's
    // steady-cut rate, as smooth as the paper's ROP, so its acceleration stays negligible
    // (SPEC §2); the face's own advance, which follows the bit's axial vibration, is a
    // state: its offset from the frame. The face yields under the contact spring's force.
    if layers.iter().any(|l| l.bit_rock.blades().is_some()) {
        let k_c = s.rock().contact_stiffness_n_m;
        let offset = g.add(
            "rock face offset",
            Kind::Integrator(Signal::Flow(surface_bond)),
        );
        h.face = Some((offset, surface_bond));
        let spring = Signal::State(h.contact);
        let omega = Signal::Flow(bit_omega_bond);
        g.set_kind(
            h.rop,
            Kind::Block(
                DrillLaw::FrameRate {
                    laws: br.clone(),
                    stiffness: k_c,
                },
                vec![spring, omega, layer],
            ),
        );
        g.set_kind(
            surface,
            Kind::Sf(Source::Law(
                DrillLaw::FaceRate {
                    laws: br.clone(),
                    profile,
                    stiffness: k_c,
                },
                vec![
                    spring,
                    omega,
                    Signal::External(external::PROFILE),
                    layer,
                    Signal::State(offset),
                    Signal::External(external::CUT_SURFACE),
                    Signal::Block(h.rop),
                    Signal::State(h.bit_angle),
                ],
            )),
        );
        // The torque's cut is the face's: its offset is the depth the law reads.
        if let Kind::R(RLaw::Law(_, signals)) = &mut g.elements[h.bit_rock].kind {
            signals[6] = Signal::State(offset);
        }
    }

    // ---- The hook (after the ROP, which a free hook's relative velocity reads) ----
    let hook_source = g.sf(
        "hook velocity",
        Source::Law(
            DrillLaw::HookRate,
            vec![
                Signal::External(external::HOOK_RATE),
                Signal::External(external::HOOK_FREE),
                Signal::Block(h.rop),
            ],
        ),
    );
    h.hook_bond = g.bond(hook, hook_source);
    h.hook_position = g.add("hook position", Kind::Integrator(Signal::Flow(h.hook_bond)));
    h.reference_angle = g.add(
        "drive reference angle",
        Kind::Integrator(Signal::External(external::REFERENCE_RATE)),
    );
    h.autodriller_integral = g.add(
        "autodriller integral",
        Kind::Integrator(Signal::External(external::AUTODRILLER_RATE)),
    );
    let filters = s
        .schedule()
        .iter()
        .filter_map(|e| e.drive.as_ref())
        .chain([s.drive()])
        .map(|d| d.filter_states())
        .max()
        .unwrap_or(0)
        .min(crate::drives::MAX_FILTERS);
    h.drive_filters = (0..filters)
        .map(|k| {
            g.add(
                format!("drive filter {k}"),
                Kind::Integrator(Signal::External(external::DRIVE_FILTER_RATE + k)),
            )
        })
        .collect();
    if !p.well_path().is_vertical() {
        wall_contact(p, &mut g, &h, &ax_nodes, &tor_nodes);
    }
    debug_assert_eq!(tor_nodes.len(), n + 1);
    (g, h)
}

/// Along-string friction in an inclined or curved hole (docs/model.md "Along-string
/// friction"): on each segment in the hole, a torque R on its torsional node and a drag R
/// on its axial node, both reading the segment's normal force from its spring's tension
/// and the path's geometry at its middle. The sliding speed is the node's relative to the
/// hole bottom's frame: the ROP (mm/s) is left out, as the soft-string statics' "rotating
/// on bottom" leaves it, which keeps each node's friction local (a banded Jacobian for the
/// equilibrium and the implicit solver). A vertical hole has none (the graph is the
/// paper's).
fn wall_contact(
    p: &Params,
    g: &mut Graph<DrillLaw>,
    h: &Handles,
    ax_nodes: &[ElemId],
    tor_nodes: &[ElemId],
) {
    let well = p.well();
    for (i, seg) in p.segments().iter().enumerate() {
        if !seg.section.in_hole() {
            continue;
        }
        let md = p.segment_mid_md_m(i);
        let at = p.well_path().at(md);
        let (t, kappa) = (at.tangent, at.curvature);
        // The weight's part across the hole, W⊥ = W (ẑ − t_z t).
        let w = seg.weight_n;
        let w_perp = [-w * t[2] * t[0], -w * t[2] * t[1], w * (1.0 - t[2] * t[2])];
        let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let k = seg.axial_stiffness_n_m;
        let dx = seg.length_m;
        let hole = well.hole_at(md);
        let contact = super::laws::WallContact {
            a: (k * dx).powi(2) * dot(kappa, kappa),
            b: -2.0 * k * dx * dot(kappa, w_perp),
            c: dot(w_perp, w_perp),
            radius: seg.contact_radius_m,
            kinetic: hole.friction_factor,
            excess: hole.static_friction_factor - hole.friction_factor,
            stribeck: well.stribeck_velocity_m_s,
            regularisation: well.friction_regularisation_m_s,
        };
        // A segment in a vertical, straight stretch of the well does not touch the wall.
        if contact.a == 0.0 && contact.b == 0.0 && contact.c == 0.0 {
            continue;
        }
        let label = seg.label();
        let axial_flow = Signal::Flow(g.bonds_of(h.axial_mass[i])[0]);
        let spin = Signal::Flow(g.bonds_of(h.torsional_inertia[i])[0]);
        let spring = Signal::State(h.axial_spring[i]);
        // One block gives both the torque and the drag (the factor computed once); the
        // two Rs take its outputs as their efforts.
        let friction = g.add(
            format!("wall friction [{label}]"),
            Kind::Block(
                DrillLaw::WallFriction(contact),
                vec![axial_flow, spin, spring],
            ),
        );
        let torque = g.add(
            format!("wall friction torque [{label}]"),
            Kind::R(RLaw::Signal(Signal::Output(friction, 0))),
        );
        g.bond(tor_nodes[i], torque);
        let drag = g.add(
            format!("wall friction drag [{label}]"),
            Kind::R(RLaw::Signal(Signal::Output(friction, 1))),
        );
        g.bond(ax_nodes[i], drag);
    }
}
