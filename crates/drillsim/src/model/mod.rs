//! The drillstring model: lumped segments → bond graph → compiled plan, its initial
//! states (SPEC §7) and its named outputs.

mod build;
pub mod equilibrium;
pub mod geometry;
pub mod laws;
mod params;
pub mod provenance;

use crate::bitlaws::{BitRock, LawName, Rgd, YigitChristoforou};
use crate::bondgraph::{Graph, GraphError, Plan, Probe, Signal, Workspace};
use crate::scenario::{Bit, InitialKind, Rock, Scenario, ScenarioError};
pub use build::Handles;
use equilibrium::{Equation, Unknown};
use geometry::Segment;
use laws::{external, DrillLaw};
pub use params::{MotorLimits, Params};

/// Indices of the states the simulation reads directly.
#[derive(Clone, Copy, Debug)]
pub struct StateIndex {
    /// Bit torsional momentum.
    pub bit_momentum: usize,
    /// Top (table) torsional momentum.
    pub table_momentum: usize,
    /// Bit axial momentum.
    pub bit_axial_momentum: usize,
    /// Top (swivel) axial momentum.
    pub top_axial_momentum: usize,
    /// Compression of the bit's contact spring.
    pub contact: usize,
    /// Extension of the derrick spring.
    pub derrick: usize,
    /// Armature flux L·I (motor drives).
    pub flux: Option<usize>,
    /// Wind-up of the STRS virtual spring (STRS).
    pub strs_spring: Option<usize>,
    /// Bit angle φ_b.
    pub bit_angle: usize,
    /// Table angle φ_rt.
    pub table_angle: usize,
    /// Drilled depth: the moving frame's travel (under a law with memory the face is
    /// `face_offset` below it).
    pub drilled_depth: usize,
    /// Under a law with memory (`bitlaws::rgd`): the rock face's offset below the frame.
    pub face_offset: Option<usize>,
    /// Hook position (m, down).
    pub hook_position: usize,
    /// The drive's reference angle θ_ref.
    pub reference_angle: usize,
    /// The autodriller's integral term.
    pub autodriller_integral: usize,
    /// The drive's filter states (`drives::DriveKind::filter_states`), where the run's
    /// drives keep any.
    pub drive_filters: [Option<usize>; crate::drives::MAX_FILTERS],
}

/// Read-outs of the model's named quantities (valid after an evaluation).
#[derive(Clone, Copy, Debug)]
pub struct Probes {
    /// Weight on bit: the contact force (N).
    pub wob: Probe,
    /// Rate of the contact spring's compression (m/s).
    pub penetration_rate: Probe,
    /// Under a law with memory: the face's rate relative to the frame (m/s).
    pub face_rate: Option<Probe>,
    /// Surface (kelly) torque (N m).
    pub surface_torque: Probe,
    /// Torque in the lowest collar segment, on the bit node (N m).
    pub collar_torque: Probe,
    /// Mud torque on the bit (N m).
    pub bit_mud_torque: Probe,
    /// Torque on bit (N m).
    pub tob: Probe,
    /// Rate of penetration (m/s).
    pub rop: Probe,
    /// The drive's external input: motor voltage, or the STRS speed set point.
    pub voltage: Probe,
    /// The drive's torque on the rotary table (N m).
    pub drive_torque: Probe,
    /// Hook velocity relative to the hole bottom (m/s, down).
    pub hook_rate: Probe,
}

/// Initial state: the state vector, the external inputs and the stick flag, with the
/// steady-drilling values at ω_d that drives refer to.
#[derive(Clone, Debug)]
pub struct InitialState {
    /// State vector.
    pub x: Vec<f64>,
    /// External inputs (`laws::external`).
    pub u: Vec<f64>,
    /// Whether the bit starts in the stick state.
    pub stuck: bool,
    /// Steady drilling at ω_d, the drives' reference.
    pub steady: SteadyDrilling,
}

/// Steady drilling at ω_d and the applied WOB (profile-averaged).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct SteadyDrilling {
    /// Motor voltage V_ref (motor drives; 0 for STRS).
    pub voltage_v: f64,
    /// Motor current I_ss (motor drives).
    pub current_a: f64,
    /// Wind-up of the STRS virtual spring θ₀ (STRS).
    pub strs_wind_up_rad: f64,
    /// Total twist of the string, table ahead of bit (rad).
    pub twist_rad: f64,
    /// Torque on bit (N m).
    pub tob_n_m: f64,
    /// Rate of penetration (m/s).
    pub rop_m_s: f64,
}

#[derive(Debug, thiserror::Error)]
/// Failures of building or initialising a model.
#[non_exhaustive]
pub enum ModelError {
    #[error("the drillstring graph does not compile")]
    /// The graph does not compile.
    Graph(#[from] GraphError),
    #[error("initial state")]
    /// No initial equilibrium.
    Equilibrium(#[from] equilibrium::EquilibriumError),
    #[error(transparent)]
    /// The scenario is invalid.
    Scenario(#[from] ScenarioError),
    /// A drive's or an observer's design failed (the Riccati equation).
    #[error("drive or observer design")]
    Design(#[from] crate::linalg::care::CareError),
    /// The eigenvalue solver of a linear analysis failed.
    #[error("eigenvalue solver: {0}")]
    Eigen(String),
    /// An analysis that the scenario's configuration does not admit.
    #[error("{0}")]
    Unsupported(String),
}

/// Where a formation layer begins.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LayerStart {
    /// The scenario's `[rock]`, in force from the start.
    Start,
    /// From a hole depth (m): the start depth plus the drilled depth.
    Depth(f64),
    /// From a time (s).
    Time(f64),
}

/// One formation: its rock parameters and the bit–rock law they give.
#[derive(Clone, Debug)]
pub struct Layer {
    /// The layer's name.
    pub name: String,
    /// Where it begins.
    pub start: LayerStart,
    /// Its rock parameters.
    pub rock: Rock,
    /// The bit–rock law they give.
    pub bit_rock: BitRock,
}

/// The scenario's `[rock]` and its `[[rock.layer]]`s, resolved.
pub(crate) fn layers_of(s: &Scenario) -> Result<Vec<Layer>, ScenarioError> {
    let mut base = s.rock.clone();
    base.layer.clear();
    let mut layers = vec![Layer {
        name: "rock".into(),
        start: LayerStart::Start,
        bit_rock: bit_rock_of(&base, &s.bit),
        rock: base,
    }];
    for (k, l) in s.rock.layer.iter().enumerate() {
        let rock = s.layer_rock(k)?;
        layers.push(Layer {
            name: if l.name.is_empty() {
                format!("layer {}", k + 1)
            } else {
                l.name.clone()
            },
            start: match (l.top_m, l.at_s) {
                (Some(d), _) => LayerStart::Depth(d),
                (None, Some(t)) => LayerStart::Time(t),
                (None, None) => LayerStart::Time(f64::INFINITY),
            },
            bit_rock: bit_rock_of(&rock, &s.bit),
            rock,
        });
    }
    Ok(layers)
}

/// A drillstring built from a validated scenario: its bond graph, the compiled plan and
/// the indices and probes the simulation reads. Read-only once built, and shared: a clone
/// is a new handle on the same model (a run or a stepper keeps one, so it borrows nothing).
#[derive(Clone, Debug)]
pub struct Drillstring {
    data: std::sync::Arc<ModelData>,
}

#[derive(Debug)]
struct ModelData {
    params: Params,
    graph: Graph<DrillLaw>,
    plan: Plan<DrillLaw>,
    handles: Handles,
    idx: StateIndex,
    probes: Probes,
}

/// The bit–rock law of rock `r` under bit `bit`: the one `r.law` names.
pub fn bit_rock_of(r: &Rock, bit: &Bit) -> BitRock {
    let radius = 0.5 * bit.diameter_m;
    match r.law {
        LawName::Rgd => BitRock::Rgd(Rgd {
            radius,
            blades: r.rgd_blades,
            energy: r.rgd_intrinsic_energy_pa,
            zeta: r.rgd_cutting_ratio,
            contact_strength: r.rgd_contact_strength_pa,
            wear_flat: r.rgd_wear_flat_length_m,
            mu_gamma: r.rgd_friction_mu_gamma,
            yield_damping: r.rgd_yield_damping_n_s_m,
            omega_stick: r.stick_speed_rad_s,
            cut: f64::NAN,
        }),
        LawName::User => BitRock::User(
            crate::bitlaws::user::find(&r.user_law)
                .expect("scenario::validate checks that rock.user_law is registered"),
        ),
        _ => BitRock::YigitChristoforou(yigit_christoforou_of(r, bit)),
    }
}

/// The paper's law (Eqs. 3–10) with the parameters of rock `r` under bit `bit`, whichever
/// law `r.law` names.
pub fn yigit_christoforou_of(r: &Rock, bit: &Bit) -> YigitChristoforou {
    YigitChristoforou {
        radius: 0.5 * bit.diameter_m,
        mu0: r.friction_mu0,
        alpha: r.friction_alpha,
        beta: r.friction_beta,
        gamma: r.friction_gamma,
        nu: r.friction_nu,
        xi: r.cutting_xi,
        c1: r.rop_c1,
        c2: r.rop_c2,
        threshold_force: r.threshold_force_n,
        omega_stick: r.stick_speed_rad_s,
    }
}

impl Drillstring {
    /// The model of a scenario, which is validated first ([`Params::new`]): no model is
    /// built from input that `scenario::validate` rejects.
    pub fn new(s: &Scenario) -> Result<Self, ModelError> {
        Self::from_params(Params::new(s.clone())?)
    }

    /// The model of a validated parameter set.
    pub fn from_params(params: Params) -> Result<Self, ModelError> {
        let (graph, h) = build::build(&params);
        let plan = Plan::compile(&graph)?;
        let st = |e| plan.state_index(e).expect("state element");
        let idx = StateIndex {
            bit_momentum: st(*h.torsional_inertia.last().unwrap()),
            table_momentum: st(h.torsional_inertia[0]),
            bit_axial_momentum: st(*h.axial_mass.last().unwrap()),
            top_axial_momentum: st(h.axial_mass[0]),
            contact: st(h.contact),
            derrick: st(h.derrick),
            flux: h.motor_inductance.map(st),
            strs_spring: h.strs_spring.map(st),
            bit_angle: st(h.bit_angle),
            table_angle: st(h.table_angle),
            drilled_depth: st(h.drilled_depth),
            face_offset: h.face.map(|(e, _)| st(e)),
            hook_position: st(h.hook_position),
            reference_angle: st(h.reference_angle),
            autodriller_integral: st(h.autodriller_integral),
            drive_filters: std::array::from_fn(|k| h.drive_filters.get(k).map(|&e| st(e))),
        };
        let probes = Probes {
            wob: plan.probe(Signal::Effort(h.contact_bond)),
            penetration_rate: plan.probe(Signal::Flow(h.contact_bond)),
            face_rate: h.face.map(|(_, b)| plan.probe(Signal::Flow(b))),
            surface_torque: plan.probe(Signal::Effort(h.torque_bond[0])),
            collar_torque: plan.probe(Signal::Effort(*h.torque_bond.last().unwrap())),
            bit_mud_torque: plan.probe(Signal::Effort(h.bit_mud_bond)),
            tob: plan.probe(Signal::Effort(h.bit_rock_bond)),
            rop: plan.probe(Signal::Block(h.rop)),
            voltage: plan.probe(Signal::External(external::DRIVE)),
            drive_torque: plan.probe(Signal::Effort(h.drive_bond)),
            hook_rate: plan.probe(Signal::Flow(h.hook_bond)),
        };
        Ok(Drillstring {
            data: std::sync::Arc::new(ModelData {
                params,
                graph,
                plan,
                handles: h,
                idx,
                probes,
            }),
        })
    }

    /// The validated parameters the model was built from.
    pub fn params(&self) -> &Params {
        &self.data.params
    }

    /// The lumped segments, top to bottom.
    pub fn segments(&self) -> &[Segment] {
        self.data.params.segments()
    }

    /// The formation layers, `[rock]` first.
    pub fn layers(&self) -> &[Layer] {
        self.data.params.layers()
    }

    /// The bit–rock law of the scenario's `[rock]` (the first layer).
    pub fn bit_rock(&self) -> &BitRock {
        &self.data.params.layers()[0].bit_rock
    }

    /// The bond graph as built.
    pub fn graph(&self) -> &Graph<DrillLaw> {
        &self.data.graph
    }

    /// The compiled plan that evaluates the graph.
    pub fn plan(&self) -> &Plan<DrillLaw> {
        &self.data.plan
    }

    /// The graph's elements and bonds the model refers to by role.
    pub fn handles(&self) -> &Handles {
        &self.data.handles
    }

    /// Indices of the states the simulation reads directly.
    pub fn idx(&self) -> &StateIndex {
        &self.data.idx
    }

    /// Read-outs of the named quantities.
    pub fn probes(&self) -> &Probes {
        &self.data.probes
    }

    /// Number of states of the plan.
    pub fn n_states(&self) -> usize {
        self.data.plan.n_states()
    }

    /// Polar inertia of the top node: kelly + rotary table + n² motor rotor.
    pub fn top_inertia(&self) -> f64 {
        self.data.params.top_node_inertia_kg_m2()
    }

    fn inertia_of(&self, state: usize) -> f64 {
        match self.data.graph.elements[self.data.plan.state_element(state)].kind {
            crate::bondgraph::Kind::I { inertia } => inertia,
            _ => unreachable!("not an I state"),
        }
    }

    /// Speed (flow) of an I state.
    pub fn speed(&self, x: &[f64], state: usize) -> f64 {
        x[state] / self.inertia_of(state)
    }

    /// Torque the string applies to the bit node, T_str (SPEC §4).
    pub fn string_torque(&self, ws: &Workspace) -> f64 {
        self.data.plan.read(self.data.probes.collar_torque, ws)
            - self.data.plan.read(self.data.probes.bit_mud_torque, ws)
    }

    /// Initial state of the scenario (SPEC §7), solved from the graph's equilibrium equations.
    pub fn initial_state(&self) -> Result<InitialState, ModelError> {
        let s = self.params();
        self.equilibrium(
            s.initial().state,
            s.operation().rotary_speed_rad_s,
            s.operation().wob_n,
        )
    }

    /// Steady drilling at rotary speed `omega` and WOB `wob`, solved on this model's own
    /// plan (the drives' references and the limit checks read it at other set points than
    /// the scenario's).
    pub fn steady_at(&self, omega: f64, wob: f64) -> Result<SteadyDrilling, ModelError> {
        Ok(self.equilibrium(InitialKind::Steady, omega, wob)?.steady)
    }

    /// The equilibrium a run of kind `kind` starts from, steady drilling at `omega_d` and
    /// `wob` being the reference.
    fn equilibrium(
        &self,
        kind: InitialKind,
        omega_d: f64,
        wob: f64,
    ) -> Result<InitialState, ModelError> {
        let s = self.params();
        let n = self.n_states();
        let mut x = vec![0.0; n];
        let mut u = vec![0.0; external::COUNT];
        u[external::FLOW] = s.mud().flow_mean_m3_s;
        let steady = kind == InitialKind::Steady;
        let on_bottom = kind != InitialKind::OffBottom;
        let omega = if steady { omega_d } else { 0.0 };
        // The rock profile is held still: the equilibrium of the profile-averaged motion.
        u[external::PROFILE] = 0.0;
        // From rest on bottom the bit starts stuck; off bottom nothing holds it.
        u[external::STICK] = if kind == InitialKind::Static {
            1.0
        } else {
            0.0
        };
        let h = &self.data.handles;
        let st = |e| self.data.plan.state_index(e).unwrap();
        for &j in &h.torsional_inertia {
            x[st(j)] = self.inertia_of(st(j)) * omega;
        }
        let mut unknowns = vec![];
        let mut equations = vec![];
        let mut scale = vec![];
        self.axial_equilibrium_equations(
            on_bottom.then_some(wob),
            &mut x,
            &mut unknowns,
            &mut equations,
            &mut scale,
        );
        if steady {
            // Torsional: twists carrying the steady load at ω_d, and the drive's state that
            // holds it: motor current and voltage, the STRS spring's wind-up, or a torque.
            for &c in &h.torsional_spring {
                unknowns.push(Unknown::State(st(c)));
                scale.push(1e-2);
            }
            for &j in &h.torsional_inertia {
                equations.push(Equation::Stationary(st(j)));
            }
            if let Some(flux) = self.data.idx.flux {
                unknowns.push(Unknown::State(flux));
                scale.push(1.0);
                unknowns.push(Unknown::External(external::DRIVE));
                scale.push(100.0);
                equations.push(Equation::Stationary(flux));
            } else if let Some(ks) = self.data.idx.strs_spring {
                u[external::DRIVE] = omega;
                unknowns.push(Unknown::State(ks));
                scale.push(1.0);
            } else if h.torque_source {
                // The drive's torque that holds the steady speed.
                unknowns.push(Unknown::External(external::DRIVE));
                scale.push(1e3);
            }
        }
        equilibrium::solve(
            &self.data.plan,
            &mut x,
            &mut u,
            &unknowns,
            &equations,
            &scale,
        )?;
        let steady_values = if steady {
            let mut ws = self.data.plan.workspace();
            self.data.plan.evaluate(0.0, &x, &u, &mut ws);
            SteadyDrilling {
                voltage_v: if self.data.idx.flux.is_some() {
                    u[external::DRIVE]
                } else {
                    0.0
                },
                current_a: self
                    .data
                    .idx
                    .flux
                    .map_or(0.0, |f| x[f] / s.motor().inductance_h),
                strs_wind_up_rad: self.data.idx.strs_spring.map_or(0.0, |k| x[k]),
                twist_rad: h.torsional_spring.iter().map(|&c| x[st(c)]).sum(),
                tob_n_m: self.data.plan.read(self.data.probes.tob, &ws),
                rop_m_s: self.data.plan.read(self.data.probes.rop, &ws),
            }
        } else {
            self.steady_at(omega_d, wob)?
        };
        if !steady {
            u[external::DRIVE] = 0.0;
        }
        // The table angle starts ahead of the bit angle by the twist, so φ_rt − φ_b is the
        // physical twist (the LQR reads it).
        x[self.data.idx.table_angle] = h.torsional_spring.iter().map(|&c| x[st(c)]).sum();
        x[self.data.idx.reference_angle] = x[self.data.idx.table_angle];
        u[external::PROFILE] = 1.0;
        let stuck = u[external::STICK] > 0.5;
        Ok(InitialState {
            x,
            u,
            stuck,
            steady: steady_values,
        })
    }

    /// The axial part of an equilibrium: spring compressions and derrick stretch (and, on
    /// bottom, the contact penetration) with every node force-balanced; on bottom
    /// (`Some(wob)`) the contact force equals that WOB, off bottom the bit hangs
    /// `initial.off_bottom_m` above the hole bottom.
    fn axial_equilibrium_equations(
        &self,
        on_bottom: Option<f64>,
        x: &mut [f64],
        unknowns: &mut Vec<Unknown>,
        equations: &mut Vec<Equation>,
        scale: &mut Vec<f64>,
    ) {
        let s = self.params();
        let h = &self.data.handles;
        let st = |e| self.data.plan.state_index(e).unwrap();
        for &c in h.axial_spring.iter().chain([&h.derrick]) {
            unknowns.push(Unknown::State(st(c)));
            scale.push(1e-3);
        }
        for &m in &h.axial_mass {
            equations.push(Equation::Stationary(st(m)));
        }
        if let Some(wob) = on_bottom {
            x[self.data.idx.contact] = wob / s.rock().contact_stiffness_n_m;
            unknowns.push(Unknown::State(self.data.idx.contact));
            scale.push(1e-3);
            equations.push(Equation::Equals(self.data.probes.wob, wob));
        } else {
            x[self.data.idx.contact] = -s.initial().off_bottom_m;
        }
    }

    /// Static hook load with the bit off bottom, at rest and the scenario's mean flow: the
    /// weight a driller zeroes the weight indicator on.
    pub fn off_bottom_hook_load(&self) -> Result<f64, ModelError> {
        let mut x = vec![0.0; self.n_states()];
        let mut u = vec![0.0; external::COUNT];
        u[external::FLOW] = self.params().mud().flow_mean_m3_s;
        u[external::STICK] = 1.0;
        let (mut unknowns, mut equations, mut scale) = (vec![], vec![], vec![]);
        self.axial_equilibrium_equations(None, &mut x, &mut unknowns, &mut equations, &mut scale);
        equilibrium::solve(
            &self.data.plan,
            &mut x,
            &mut u,
            &unknowns,
            &equations,
            &scale,
        )?;
        Ok(self.params().rig().derrick_stiffness_n_m * x[self.data.idx.derrick])
    }

    /// Static stiffness from the hook to the rock, k_s: derrick, every axial segment and the
    /// contact in series. Lowering the hook by Δh on bottom raises the static WOB by k_s Δh
    /// (weights and the drag of the mud at rest do not depend on position).
    pub fn hook_stiffness(&self) -> f64 {
        let s = self.params();
        let compliance: f64 = 1.0 / s.rig().derrick_stiffness_n_m
            + self
                .segments()
                .iter()
                .map(|g| 1.0 / g.axial_stiffness_n_m)
                .sum::<f64>()
            + 1.0 / s.rock().contact_stiffness_n_m;
        1.0 / compliance
    }

    /// Hook position (relative to the hole bottom, from its start) at which the static WOB
    /// is zero: W_static(h) = k_s (h − h_0) on bottom.
    pub fn hook_position_at_zero_wob(&self) -> f64 {
        let s = self.params();
        if s.initial().state == InitialKind::OffBottom {
            s.initial().off_bottom_m
        } else {
            -s.operation().wob_n / self.hook_stiffness()
        }
    }

    /// Nominal magnitude of each state, for the integrator's absolute tolerance.
    pub fn nominal_scales(&self) -> Vec<f64> {
        let s = self.params();
        let omega = s.operation().rotary_speed_rad_s.max(1.0);
        let force = s.operation().wob_n.max(1e4);
        let torque = 5e3;
        let mut scale = vec![1.0; self.n_states()];
        for (i, si) in scale.iter_mut().enumerate() {
            let e = self.data.plan.state_element(i);
            *si = match &self.data.graph.elements[e].kind {
                crate::bondgraph::Kind::I { inertia } => {
                    if self.data.handles.axial_mass.contains(&e) {
                        inertia * 0.1
                    } else if Some(e) == self.data.handles.motor_inductance {
                        inertia * torque / (s.motor().gear_ratio * s.motor().torque_constant_n_m_a)
                    } else {
                        inertia * omega
                    }
                }
                crate::bondgraph::Kind::C(law) => {
                    let k = match law {
                        crate::bondgraph::CLaw::Linear { stiffness }
                        | crate::bondgraph::CLaw::Unilateral { stiffness } => *stiffness,
                    };
                    if self.data.handles.torsional_spring.contains(&e)
                        || Some(e) == self.data.handles.strs_spring
                    {
                        torque / k
                    } else {
                        force / k
                    }
                }
                _ if e == self.data.handles.hook_position => 0.1,
                _ if e == self.data.handles.autodriller_integral => 0.01,
                _ => 1.0,
            };
        }
        scale
    }
}
