//! The drillstring model: lumped segments → bond graph → compiled plan, its initial
//! states (SPEC §7) and its named outputs.

pub mod bit_rock;
mod build;
pub mod equilibrium;
pub mod geometry;
pub mod laws;

use crate::bondgraph::{Graph, GraphError, Plan, Probe, Signal, Workspace};
use crate::scenario::{InitialKind, Scenario};
use bit_rock::BitRock;
pub use build::Handles;
use equilibrium::{Equation, Unknown};
use geometry::Segment;
use laws::{external, DrillLaw};

/// Indices of the states the simulation reads directly.
#[derive(Clone, Copy, Debug)]
pub struct StateIndex {
    pub bit_momentum: usize,
    pub table_momentum: usize,
    pub bit_axial_momentum: usize,
    pub top_axial_momentum: usize,
    pub contact: usize,
    pub derrick: usize,
    pub flux: usize,
    pub bit_angle: usize,
    pub table_angle: usize,
    pub drilled_depth: usize,
}

/// Read-outs of the model's named quantities (valid after an evaluation).
#[derive(Clone, Copy, Debug)]
pub struct Probes {
    pub wob: Probe,
    pub penetration_rate: Probe,
    pub surface_torque: Probe,
    pub collar_torque: Probe,
    pub bit_mud_torque: Probe,
    pub tob: Probe,
    pub rop: Probe,
    pub voltage: Probe,
}

/// Initial state: the state vector, the external inputs and the stick flag.
#[derive(Clone, Debug)]
pub struct InitialState {
    pub x: Vec<f64>,
    pub u: Vec<f64>,
    pub stuck: bool,
    /// Steady motor voltage for ω_d (the conventional drive's V_ref).
    pub v_ref: f64,
}

#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("the drillstring graph does not compile: {0}")]
    Graph(#[from] GraphError),
    #[error("initial state: {0}")]
    Equilibrium(#[from] equilibrium::EquilibriumError),
}

/// A drillstring built from a scenario.
#[derive(Clone, Debug)]
pub struct Drillstring {
    pub scenario: Scenario,
    pub segments: Vec<Segment>,
    pub bit_rock: BitRock,
    pub graph: Graph<DrillLaw>,
    pub plan: Plan<DrillLaw>,
    pub handles: Handles,
    pub idx: StateIndex,
    pub probes: Probes,
}

pub fn bit_rock_of(s: &Scenario) -> BitRock {
    let r = &s.rock;
    BitRock {
        radius: 0.5 * s.bit.diameter_m,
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
    /// Builds and compiles the model of a validated scenario.
    pub fn new(s: &Scenario) -> Result<Self, ModelError> {
        let segments = geometry::segments(s);
        let bit_rock = bit_rock_of(s);
        let (graph, h) = build::build(s, &segments, bit_rock);
        let plan = Plan::compile(&graph)?;
        let st = |e| plan.state_index(e).expect("state element");
        let idx = StateIndex {
            bit_momentum: st(*h.torsional_inertia.last().unwrap()),
            table_momentum: st(h.torsional_inertia[0]),
            bit_axial_momentum: st(*h.axial_mass.last().unwrap()),
            top_axial_momentum: st(h.axial_mass[0]),
            contact: st(h.contact),
            derrick: st(h.derrick),
            flux: st(h.motor_inductance.expect("motor")),
            bit_angle: st(h.bit_angle),
            table_angle: st(h.table_angle),
            drilled_depth: st(h.drilled_depth),
        };
        let probes = Probes {
            wob: plan.probe(Signal::Effort(h.contact_bond)),
            penetration_rate: plan.probe(Signal::Flow(h.contact_bond)),
            surface_torque: plan.probe(Signal::Effort(h.torque_bond[0])),
            collar_torque: plan.probe(Signal::Effort(*h.torque_bond.last().unwrap())),
            bit_mud_torque: plan.probe(Signal::Effort(h.bit_mud_bond)),
            tob: plan.probe(Signal::Effort(h.bit_rock_bond)),
            rop: plan.probe(Signal::Block(h.rop)),
            voltage: plan.probe(Signal::External(external::DRIVE)),
        };
        Ok(Drillstring {
            scenario: s.clone(),
            segments,
            bit_rock,
            graph,
            plan,
            handles: h,
            idx,
            probes,
        })
    }

    pub fn n_states(&self) -> usize {
        self.plan.n_states()
    }

    /// Polar inertia of the top node: kelly + rotary table + n² motor rotor.
    pub fn top_inertia(&self) -> f64 {
        let m = &self.scenario.motor;
        self.segments[0].inertia_kg_m2
            + m.table_inertia_kg_m2
            + m.gear_ratio * m.gear_ratio * m.rotor_inertia_kg_m2
    }

    fn inertia_of(&self, state: usize) -> f64 {
        match self.graph.elements[self.plan.state_element(state)].kind {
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
        self.plan.read(self.probes.collar_torque, ws)
            - self.plan.read(self.probes.bit_mud_torque, ws)
    }

    /// Initial state of the scenario (SPEC §7), solved from the graph's equilibrium equations.
    pub fn initial_state(&self) -> Result<InitialState, ModelError> {
        let s = &self.scenario;
        let n = self.n_states();
        let mut x = vec![0.0; n];
        let mut u = vec![0.0; external::COUNT];
        let steady = s.initial.state == InitialKind::Steady;
        let omega = if steady {
            s.operation.rotary_speed_rad_s
        } else {
            0.0
        };
        // The rock profile is held still: the equilibrium of the profile-averaged motion.
        u[external::PROFILE] = 0.0;
        u[external::STICK] = if steady && omega > 0.0 { 0.0 } else { 1.0 };
        let h = &self.handles;
        let st = |e| self.plan.state_index(e).unwrap();
        for &j in &h.torsional_inertia {
            x[st(j)] = self.inertia_of(st(j)) * omega;
        }
        let wob = s.operation.wob_n;
        x[self.idx.contact] = wob / s.rock.contact_stiffness_n_m;

        let mut unknowns = vec![];
        let mut equations = vec![];
        let mut scale = vec![];
        // Axial: spring compressions, derrick stretch and contact penetration, with every
        // node force-balanced and the contact force equal to the applied WOB.
        for &c in h.axial_spring.iter().chain([&h.derrick, &h.contact]) {
            unknowns.push(Unknown::State(st(c)));
            scale.push(1e-3);
        }
        for &m in &h.axial_mass {
            equations.push(Equation::Stationary(st(m)));
        }
        equations.push(Equation::Equals(self.probes.wob, wob));
        if steady {
            // Torsional: twists and motor current carrying the steady load at ω_d, and the
            // voltage that holds the current.
            for &c in &h.torsional_spring {
                unknowns.push(Unknown::State(st(c)));
                scale.push(1e-2);
            }
            unknowns.push(Unknown::State(self.idx.flux));
            scale.push(1.0);
            unknowns.push(Unknown::External(external::DRIVE));
            scale.push(100.0);
            for &j in &h.torsional_inertia {
                equations.push(Equation::Stationary(st(j)));
            }
            equations.push(Equation::Stationary(self.idx.flux));
        }
        equilibrium::solve(&self.plan, &mut x, &mut u, &unknowns, &equations, &scale)?;
        let v_ref = if steady {
            u[external::DRIVE]
        } else {
            self.steady_voltage()?
        };
        u[external::PROFILE] = 1.0;
        let stuck = u[external::STICK] > 0.5;
        Ok(InitialState { x, u, stuck, v_ref })
    }

    /// Motor voltage of steady drilling at ω_d (V_ref of the conventional drive).
    pub fn steady_voltage(&self) -> Result<f64, ModelError> {
        let mut s = self.scenario.clone();
        s.initial.state = InitialKind::Steady;
        let m = Drillstring::new(&s)?;
        Ok(m.initial_state()?.v_ref)
    }

    /// Nominal magnitude of each state, for the integrator's absolute tolerance.
    pub fn nominal_scales(&self) -> Vec<f64> {
        let s = &self.scenario;
        let omega = s.operation.rotary_speed_rad_s.max(1.0);
        let force = s.operation.wob_n.max(1e4);
        let torque = 5e3;
        let mut scale = vec![1.0; self.n_states()];
        for i in 0..self.n_states() {
            let e = self.plan.state_element(i);
            scale[i] = match &self.graph.elements[e].kind {
                crate::bondgraph::Kind::I { inertia } => {
                    if self.handles.axial_mass.contains(&e) {
                        inertia * 0.1
                    } else if Some(e) == self.handles.motor_inductance {
                        inertia * torque / (s.motor.gear_ratio * s.motor.torque_constant_n_m_a)
                    } else {
                        inertia * omega
                    }
                }
                crate::bondgraph::Kind::C(law) => {
                    let k = match law {
                        crate::bondgraph::CLaw::Linear { stiffness }
                        | crate::bondgraph::CLaw::Unilateral { stiffness } => *stiffness,
                    };
                    if self.handles.torsional_spring.contains(&e) {
                        torque / k
                    } else {
                        force / k
                    }
                }
                _ => 1.0,
            };
        }
        scale
    }
}
