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

    /// Number of values the law gives: 1 for most. A law of a [`Kind::Block`] may give
    /// several (read with [`Signal::Output`]), for example the efforts of several Rs
    /// ([`RLaw::Signal`]) that share one costly factor: it is then evaluated once, by
    /// [`eval_outputs`](Self::eval_outputs), never by `eval`.
    fn outputs(&self) -> usize {
        1
    }

    /// The values of a law that gives several, into `out` (as long as
    /// [`outputs`](Self::outputs)).
    fn eval_outputs(&self, input: f64, signals: &[f64], out: &mut [f64]) {
        out[0] = self.eval(input, signals);
    }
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
    /// Output of a signal block (its first, if its law gives several).
    Block(ElemId),
    /// Output `j` of a signal block whose law gives several ([`Law::outputs`]);
    /// `Output(e, 0)` is `Block(e)`.
    Output(ElemId, usize),
    /// An input slot set from outside the graph before each evaluation (a drive
    /// command, a discrete mode).
    External(usize),
    /// Simulation time.
    Time,
}

/// The value of a source element.
#[derive(Clone, Debug)]
pub enum Source<L> {
    /// A constant value.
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
    Linear {
        /// k (effort per displacement).
        stiffness: f64,
    },
    /// e = k max(q, 0), energy ½ k max(q, 0)²: a one-sided contact spring.
    Unilateral {
        /// k (effort per displacement), in contact.
        stiffness: f64,
    },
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
    /// e = signal: the effort computed elsewhere, by a block that reads this R's flow
    /// (one output of a law that gives the efforts of several Rs at once); needs
    /// resistance causality (flow in).
    Signal(Signal),
}

/// Modulus of a TF (e₂ = n e₁, f₁ = n f₂) or GY (e₂ = r f₁, e₁ = r f₂).
#[derive(Clone, Debug)]
pub enum Modulus<L> {
    /// A constant modulus.
    Constant(f64),
    /// n = law(0, signals), for example a state-dependent lever.
    Law(L, Vec<Signal>),
}

#[derive(Clone, Debug)]
/// The kind of a bond-graph element and its parameters.
pub enum Kind<L> {
    /// Effort source.
    Se(Source<L>),
    /// Flow source.
    Sf(Source<L>),
    /// Inertia (a state: momentum p, flow p / inertia).
    I {
        /// Inertia, mass or polar moment (> 0).
        inertia: f64,
    },
    /// Capacitance (a state: displacement q).
    C(CLaw),
    /// Resistor: dissipates power.
    R(RLaw<L>),
    /// Transformer (two ports).
    TF(Modulus<L>),
    /// Gyrator (two ports).
    GY(Modulus<L>),
    /// Common-effort junction: equal efforts, flows sum to zero.
    Zero,
    /// Common-flow junction: equal flows, efforts sum to zero.
    One,
    /// A signal block: output = law(0, signals). Carries no power.
    Block(L, Vec<Signal>),
    /// A signal state: d(state)/dt = signal. Carries no power.
    Integrator(Signal),
}

impl<L> Kind<L> {
    /// The element's bond-graph symbol (Se, Sf, I, C, R, TF, GY, 0, 1, Blk, Int).
    pub fn symbol(&self) -> &'static str {
        match self {
            Kind::Se(Source::Constant(_)) => "Se",
            Kind::Se(_) => "MSe",
            Kind::Sf(Source::Constant(_)) => "Sf",
            Kind::Sf(_) => "MSf",
            Kind::I { .. } => "I",
            Kind::C(_) => "C",
            Kind::R(RLaw::Law(..) | RLaw::Signal(_)) => "MR",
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
            Kind::R(RLaw::Signal(sig)) => vec![*sig],
            Kind::TF(Modulus::Law(_, sigs)) | Kind::GY(Modulus::Law(_, sigs)) => sigs.clone(),
            Kind::Integrator(sig) => vec![*sig],
            _ => vec![],
        }
    }
}

#[derive(Clone, Debug)]
/// A named element of a graph.
pub struct Element<L> {
    /// The name error messages and state names use.
    pub name: String,
    /// What the element is.
    pub kind: Kind<L>,
}

/// A power bond; the half arrow points from `from` to `to` (positive power flows that way).
#[derive(Clone, Copy, Debug)]
pub struct Bond {
    /// The element the half arrow starts from.
    pub from: ElemId,
    /// The element the half arrow points to.
    pub to: ElemId,
}

impl Bond {
    /// The end of the bond that is not `e`.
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
    /// An element has the wrong number of bonds.
    PortCount {
        /// The element's name.
        element: String,
        /// Its symbol.
        symbol: &'static str,
        /// The bond count its kind needs.
        expected: &'static str,
        /// The bond count it has.
        found: usize,
    },
    #[error("{what} of element '{element}' must be finite and {rule}, got {value}")]
    /// A parameter is not finite or breaks its rule.
    BadParameter {
        /// The element's name.
        element: String,
        /// Which parameter.
        what: &'static str,
        /// What it must be.
        rule: &'static str,
        /// The value given.
        value: f64,
    },
    #[error(
        "bond {bond} of '{element}' must point {direction} (TF/GY port 1 points in, port 2 out)"
    )]
    /// A two-port's bond points the wrong way.
    BondDirection {
        /// The element's name.
        element: String,
        /// The bond.
        bond: BondId,
        /// The direction it must point.
        direction: &'static str,
    },
    #[error("signal {signal:?} used by '{element}' refers to nothing that exists")]
    /// A signal refers to an element, bond or input that does not exist.
    BadSignal {
        /// The element that reads it.
        element: String,
        /// The signal.
        signal: Signal,
    },
    #[error("causal conflict at '{junction}' ({symbol}): {detail}")]
    /// A junction receives two efforts (0) or two flows (1).
    CausalConflict {
        /// The junction's name.
        junction: String,
        /// Its symbol.
        symbol: &'static str,
        /// What conflicts.
        detail: String,
    },
    #[error("derivative causality at '{element}' ({symbol}): its {imposed} is fixed by the rest of the graph (through '{via}'); merge it with the element that fixes it")]
    /// A storage element would be in derivative causality.
    DerivativeCausality {
        /// The element's name.
        element: String,
        /// Its symbol.
        symbol: &'static str,
        /// What the graph imposes on it (effort or flow).
        imposed: &'static str,
        /// The element through which it is imposed.
        via: String,
    },
    #[error("algebraic loop: the causality of R element(s) {elements} is not fixed by sources and storage elements")]
    /// Resistors whose causality no source or store fixes.
    AlgebraicLoop {
        /// Their names.
        elements: String,
    },
    #[error("algebraic loop through the evaluation of {chain}")]
    /// Signals that depend on each other in a cycle.
    EvaluationLoop {
        /// The cycle, element by element.
        chain: String,
    },
    #[error("R element '{element}' with a nonlinear law needs flow in (resistance causality), but the graph gives it effort")]
    /// A nonlinear resistor in conductance causality.
    NonInvertibleR {
        /// The element's name.
        element: String,
    },
    #[error("element '{element}' has no bond: nothing to compute")]
    /// An element without any bond.
    Unconnected {
        /// The element's name.
        element: String,
    },
}

/// A bond graph under construction.
#[derive(Clone, Debug)]
pub struct Graph<L> {
    /// The elements, indexed by [`ElemId`].
    pub elements: Vec<Element<L>>,
    /// The bonds, indexed by [`BondId`].
    pub bonds: Vec<Bond>,
}

impl<L: Law> Default for Graph<L> {
    fn default() -> Self {
        Self::new()
    }
}

impl<L: Law> Graph<L> {
    /// An empty graph.
    pub fn new() -> Self {
        Graph {
            elements: Vec::new(),
            bonds: Vec::new(),
        }
    }

    /// Adds an element and returns its id.
    pub fn add(&mut self, name: impl Into<String>, kind: Kind<L>) -> ElemId {
        self.elements.push(Element {
            name: name.into(),
            kind,
        });
        self.elements.len() - 1
    }

    /// Replaces the kind of element `e`: for a law that reads a state added after it (the
    /// element order, and so the state order, stays as built).
    pub fn set_kind(&mut self, e: ElemId, kind: Kind<L>) {
        self.elements[e].kind = kind;
    }

    /// Adds a bond with power positive from `from` to `to`.
    pub fn bond(&mut self, from: ElemId, to: ElemId) -> BondId {
        self.bonds.push(Bond { from, to });
        self.bonds.len() - 1
    }

    // Builder shorthands for the common elements.
    /// Adds an effort source.
    pub fn se(&mut self, name: impl Into<String>, s: Source<L>) -> ElemId {
        self.add(name, Kind::Se(s))
    }
    /// Adds a flow source.
    pub fn sf(&mut self, name: impl Into<String>, s: Source<L>) -> ElemId {
        self.add(name, Kind::Sf(s))
    }
    /// Adds an inertia.
    pub fn inertia(&mut self, name: impl Into<String>, inertia: f64) -> ElemId {
        self.add(name, Kind::I { inertia })
    }
    /// Adds a linear spring (C element) of the given stiffness.
    pub fn spring(&mut self, name: impl Into<String>, stiffness: f64) -> ElemId {
        self.add(name, Kind::C(CLaw::Linear { stiffness }))
    }
    /// Adds a linear damper (R element) e = r f.
    pub fn damper(&mut self, name: impl Into<String>, r: f64) -> ElemId {
        self.add(name, Kind::R(RLaw::Linear(r)))
    }
    /// Adds a 0 (common-effort) junction.
    pub fn zero(&mut self, name: impl Into<String>) -> ElemId {
        self.add(name, Kind::Zero)
    }
    /// Adds a 1 (common-flow) junction.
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

    /// The element of the given name, if any.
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
                    Signal::Output(e, j) => matches!(
                        self.elements.get(e).map(|x| &x.kind),
                        Some(Kind::Block(law, _)) if j < law.outputs()
                    ),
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
