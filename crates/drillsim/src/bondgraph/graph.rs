//! Graph description: elements, bonds and the signals that modulate elements.
//!
//! A [`Graph`] is built once (by hand or by a model such as the drillstring) and then
//! compiled into a [`Plan`](super::Plan) that evaluates the state equations. Nothing here
//! runs in the integration loop.

use std::fmt;

/// Index of an element in its graph.
pub type ElemId = usize;
/// Index of a bond in its graph.
pub type BondId = usize;

/// A nonlinear constitutive law supplied by the user of the core (for example the
/// bit–rock law of a drillstring). It is called through static dispatch: the graph is
/// generic over the law type, so a model's laws are one `match` in the hot loop.
pub trait Law: Clone + fmt::Debug {
    /// Value of the law. `input` is the element's own causal input (the flow into a
    /// resistance-causal R, 0 for sources and blocks); `signals` are the values of the
    /// element's modulating signals, in the order they were given.
    fn eval(&self, input: f64, signals: &[f64]) -> f64;
}

/// A law type for graphs that need no user law.
#[derive(Clone, Debug)]
pub enum NoLaw {}

impl Law for NoLaw {
    fn eval(&self, _input: f64, _signals: &[f64]) -> f64 {
        match *self {}
    }
}

/// A value an element can be modulated by (an information bond, not a power bond).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Signal {
    /// Effort on a bond.
    Effort(BondId),
    /// Flow on a bond.
    Flow(BondId),
    /// State of an I (momentum), C (displacement) or integrator element.
    State(ElemId),
    /// Output of a signal block.
    Block(ElemId),
    /// An input slot set from outside the graph before each evaluation (a drive
    /// command, a discrete mode).
    External(usize),
    /// Simulation time.
    Time,
}

/// The value of a source element.
#[derive(Clone, Debug)]
pub enum Source<L> {
    Constant(f64),
    /// `gain · signal`: linear in the signal, folded away at compile time.
    Scaled(f64, Signal),
    /// `law(0, signals)`.
    Law(L, Vec<Signal>),
}

/// Constitutive law of a C element, effort as a function of its displacement q.
#[derive(Clone, Copy, Debug)]
pub enum CLaw {
    /// e = k q, energy ½ k q².
    Linear { stiffness: f64 },
    /// e = k max(q, 0), energy ½ k max(q, 0)²: a one-sided contact spring.
    Unilateral { stiffness: f64 },
}

/// Constitutive law of an R element.
#[derive(Clone, Debug)]
pub enum RLaw<L> {
    /// e = r f.
    Linear(f64),
    /// e = c |f| f (turbulent drag).
    Quadratic(f64),
    /// e = law(f, signals): needs resistance causality (flow in).
    Law(L, Vec<Signal>),
}

/// Modulus of a TF (e₂ = n e₁, f₁ = n f₂) or GY (e₂ = r f₁, e₁ = r f₂).
#[derive(Clone, Debug)]
pub enum Modulus<L> {
    Constant(f64),
    /// n = law(0, signals), for example a state-dependent lever.
    Law(L, Vec<Signal>),
}

#[derive(Clone, Debug)]
pub enum Kind<L> {
    Se(Source<L>),
    Sf(Source<L>),
    I {
        inertia: f64,
    },
    C(CLaw),
    R(RLaw<L>),
    TF(Modulus<L>),
    GY(Modulus<L>),
    Zero,
    One,
    /// A signal block: output = law(0, signals). Carries no power.
    Block(L, Vec<Signal>),
    /// A signal state: d(state)/dt = signal. Carries no power.
    Integrator(Signal),
}

impl<L> Kind<L> {
    pub fn symbol(&self) -> &'static str {
        match self {
            Kind::Se(Source::Constant(_)) => "Se",
            Kind::Se(_) => "MSe",
            Kind::Sf(Source::Constant(_)) => "Sf",
            Kind::Sf(_) => "MSf",
            Kind::I { .. } => "I",
            Kind::C(_) => "C",
            Kind::R(RLaw::Law(..)) => "MR",
            Kind::R(_) => "R",
            Kind::TF(Modulus::Constant(_)) => "TF",
            Kind::TF(_) => "MTF",
            Kind::GY(Modulus::Constant(_)) => "GY",
            Kind::GY(_) => "MGY",
            Kind::Zero => "0",
            Kind::One => "1",
            Kind::Block(..) => "block",
            Kind::Integrator(_) => "∫",
        }
    }

    /// Elements joined to the rest of the graph by power bonds.
    pub fn has_ports(&self) -> bool {
        !matches!(self, Kind::Block(..) | Kind::Integrator(_))
    }

    pub(crate) fn signal_list(&self) -> Vec<Signal> {
        match self {
            Kind::Se(s) | Kind::Sf(s) => match s {
                Source::Constant(_) => vec![],
                Source::Scaled(_, sig) => vec![*sig],
                Source::Law(_, sigs) => sigs.clone(),
            },
            Kind::R(RLaw::Law(_, sigs)) | Kind::Block(_, sigs) => sigs.clone(),
            Kind::TF(Modulus::Law(_, sigs)) | Kind::GY(Modulus::Law(_, sigs)) => sigs.clone(),
            Kind::Integrator(sig) => vec![*sig],
            _ => vec![],
        }
    }
}

#[derive(Clone, Debug)]
pub struct Element<L> {
    pub name: String,
    pub kind: Kind<L>,
}

/// A power bond; the half arrow points from `from` to `to` (positive power flows that way).
#[derive(Clone, Copy, Debug)]
pub struct Bond {
    pub from: ElemId,
    pub to: ElemId,
}

impl Bond {
    pub fn other(&self, e: ElemId) -> ElemId {
        if self.from == e {
            self.to
        } else {
            self.from
        }
    }
}

/// Errors found while building or compiling a graph. Each names the elements involved.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GraphError {
    #[error("element '{element}' ({symbol}) must have {expected} bond(s), has {found}")]
    PortCount {
        element: String,
        symbol: &'static str,
        expected: &'static str,
        found: usize,
    },
    #[error("{what} of element '{element}' must be finite and {rule}, got {value}")]
    BadParameter {
        element: String,
        what: &'static str,
        rule: &'static str,
        value: f64,
    },
    #[error(
        "bond {bond} of '{element}' must point {direction} (TF/GY port 1 points in, port 2 out)"
    )]
    BondDirection {
        element: String,
        bond: BondId,
        direction: &'static str,
    },
    #[error("signal {signal:?} used by '{element}' refers to nothing that exists")]
    BadSignal { element: String, signal: Signal },
    #[error("causal conflict at '{junction}' ({symbol}): {detail}")]
    CausalConflict {
        junction: String,
        symbol: &'static str,
        detail: String,
    },
    #[error("derivative causality at '{element}' ({symbol}): its {imposed} is fixed by the rest of the graph (through '{via}'); merge it with the element that fixes it")]
    DerivativeCausality {
        element: String,
        symbol: &'static str,
        imposed: &'static str,
        via: String,
    },
    #[error("algebraic loop: the causality of R element(s) {elements} is not fixed by sources and storage elements")]
    AlgebraicLoop { elements: String },
    #[error("algebraic loop through the evaluation of {chain}")]
    EvaluationLoop { chain: String },
    #[error("R element '{element}' with a nonlinear law needs flow in (resistance causality), but the graph gives it effort")]
    NonInvertibleR { element: String },
    #[error("element '{element}' has no bond: nothing to compute")]
    Unconnected { element: String },
}

/// A bond graph under construction.
#[derive(Clone, Debug)]
pub struct Graph<L> {
    pub elements: Vec<Element<L>>,
    pub bonds: Vec<Bond>,
}

impl<L: Law> Default for Graph<L> {
    fn default() -> Self {
        Self::new()
    }
}

impl<L: Law> Graph<L> {
    pub fn new() -> Self {
        Graph {
            elements: Vec::new(),
            bonds: Vec::new(),
        }
    }

    pub fn add(&mut self, name: impl Into<String>, kind: Kind<L>) -> ElemId {
        self.elements.push(Element {
            name: name.into(),
            kind,
        });
        self.elements.len() - 1
    }

    /// Adds a bond with power positive from `from` to `to`.
    pub fn bond(&mut self, from: ElemId, to: ElemId) -> BondId {
        self.bonds.push(Bond { from, to });
        self.bonds.len() - 1
    }

    // Builder shorthands for the common elements.
    pub fn se(&mut self, name: impl Into<String>, s: Source<L>) -> ElemId {
        self.add(name, Kind::Se(s))
    }
    pub fn sf(&mut self, name: impl Into<String>, s: Source<L>) -> ElemId {
        self.add(name, Kind::Sf(s))
    }
    pub fn inertia(&mut self, name: impl Into<String>, inertia: f64) -> ElemId {
        self.add(name, Kind::I { inertia })
    }
    pub fn spring(&mut self, name: impl Into<String>, stiffness: f64) -> ElemId {
        self.add(name, Kind::C(CLaw::Linear { stiffness }))
    }
    pub fn damper(&mut self, name: impl Into<String>, r: f64) -> ElemId {
        self.add(name, Kind::R(RLaw::Linear(r)))
    }
    pub fn zero(&mut self, name: impl Into<String>) -> ElemId {
        self.add(name, Kind::Zero)
    }
    pub fn one(&mut self, name: impl Into<String>) -> ElemId {
        self.add(name, Kind::One)
    }

    /// The bonds of every element, in insertion order: one pass over the bonds.
    pub fn port_lists(&self) -> Vec<Vec<BondId>> {
        let mut ports = vec![vec![]; self.elements.len()];
        for (b, bond) in self.bonds.iter().enumerate() {
            if let Some(p) = ports.get_mut(bond.from) {
                p.push(b);
            }
            if bond.to != bond.from {
                if let Some(p) = ports.get_mut(bond.to) {
                    p.push(b);
                }
            }
        }
        ports
    }

    /// Bonds attached to element `e`, in insertion order.
    pub fn bonds_of(&self, e: ElemId) -> Vec<BondId> {
        (0..self.bonds.len())
            .filter(|&b| self.bonds[b].from == e || self.bonds[b].to == e)
            .collect()
    }

    pub fn find(&self, name: &str) -> Option<ElemId> {
        self.elements.iter().position(|el| el.name == name)
    }

    /// The single bond of a one-port element.
    pub fn port(&self, e: ElemId) -> BondId {
        self.bonds_of(e)[0]
    }

    /// Structural checks that do not need causality: port counts, parameters, signals.
    pub(crate) fn check(&self) -> Result<(), GraphError> {
        for (b, bond) in self.bonds.iter().enumerate() {
            for e in [bond.from, bond.to] {
                if e >= self.elements.len() {
                    return Err(GraphError::BadSignal {
                        element: format!("bond {b}"),
                        signal: Signal::Effort(b),
                    });
                }
            }
        }
        let ports = self.port_lists();
        for (id, el) in self.elements.iter().enumerate() {
            let n = ports[id].len();
            let port_err = |expected| GraphError::PortCount {
                element: el.name.clone(),
                symbol: el.kind.symbol(),
                expected,
                found: n,
            };
            match &el.kind {
                Kind::Se(_) | Kind::Sf(_) | Kind::I { .. } | Kind::C(_) | Kind::R(_) => {
                    if n != 1 {
                        return Err(port_err("exactly 1"));
                    }
                }
                Kind::TF(_) | Kind::GY(_) => {
                    if n != 2 {
                        return Err(port_err("exactly 2"));
                    }
                    let bs = &ports[id];
                    if self.bonds[bs[0]].to != id {
                        return Err(GraphError::BondDirection {
                            element: el.name.clone(),
                            bond: bs[0],
                            direction: "in",
                        });
                    }
                    if self.bonds[bs[1]].from != id {
                        return Err(GraphError::BondDirection {
                            element: el.name.clone(),
                            bond: bs[1],
                            direction: "out",
                        });
                    }
                }
                Kind::Zero | Kind::One => {
                    if n < 2 {
                        return Err(port_err("at least 2"));
                    }
                }
                Kind::Block(..) | Kind::Integrator(_) => {
                    if n != 0 {
                        return Err(port_err("no"));
                    }
                }
            }
            let bad = |what, rule, value: f64| GraphError::BadParameter {
                element: el.name.clone(),
                what,
                rule,
                value,
            };
            match &el.kind {
                Kind::I { inertia } if !(inertia.is_finite() && *inertia > 0.0) => {
                    return Err(bad("inertia", "> 0", *inertia))
                }
                Kind::C(CLaw::Linear { stiffness } | CLaw::Unilateral { stiffness })
                    if !(stiffness.is_finite() && *stiffness > 0.0) =>
                {
                    return Err(bad("stiffness", "> 0", *stiffness))
                }
                Kind::R(RLaw::Linear(r) | RLaw::Quadratic(r)) if !(r.is_finite() && *r >= 0.0) => {
                    return Err(bad("resistance", ">= 0", *r))
                }
                Kind::TF(Modulus::Constant(m)) | Kind::GY(Modulus::Constant(m))
                    if !(m.is_finite() && *m != 0.0) =>
                {
                    return Err(bad("modulus", "non-zero", *m))
                }
                _ => {}
            }
            for sig in el.kind.signal_list() {
                let ok = match sig {
                    Signal::Effort(b) | Signal::Flow(b) => b < self.bonds.len(),
                    Signal::State(e) => {
                        matches!(
                            self.elements.get(e).map(|x| &x.kind),
                            Some(Kind::I { .. } | Kind::C(_) | Kind::Integrator(_))
                        )
                    }
                    Signal::Block(e) => {
                        matches!(self.elements.get(e).map(|x| &x.kind), Some(Kind::Block(..)))
                    }
                    Signal::External(_) | Signal::Time => true,
                };
                if !ok {
                    return Err(GraphError::BadSignal {
                        element: el.name.clone(),
                        signal: sig,
                    });
                }
            }
        }
        Ok(())
    }
}
