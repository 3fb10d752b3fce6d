//! Compilation of a causal bond graph into a flat evaluation plan.
//!
//! Every bond variable is an affine combination of *atoms*: states, outputs of the
//! nonlinear laws, external inputs, time and the constant 1. Junction sums, linear
//! elements and constant TF/GY are folded away at compile time, so an evaluation is only
//! (1) each nonlinear law, in dependency order, applied to sparse dot products of the
//! atoms before it, and (2) one sparse dot product per state derivative. No allocation,
//! no dynamic dispatch and no look-up happens per evaluation.

use super::causality::Causality;
use super::graph::{
    BondId, CLaw, ElemId, Graph, GraphError, Kind, Law, Modulus, RLaw, Signal, Source,
};

/// Largest number of inputs (own input + signals) of one nonlinear law.
pub const MAX_LAW_INPUTS: usize = 9;

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Atom {
    State(usize),
    Nl(usize),
    External(usize),
    Time,
    One,
}

type Expr = Vec<(Atom, f64)>;

fn scaled(e: &Expr, s: f64) -> Expr {
    e.iter().map(|&(a, c)| (a, c * s)).collect()
}

fn add_into(acc: &mut Expr, e: &Expr, s: f64) {
    for &(a, c) in e {
        match acc.iter_mut().find(|(b, _)| *b == a) {
            Some(slot) => slot.1 += c * s,
            None => acc.push((a, c * s)),
        }
    }
}

/// A nonlinear operation of the plan.
#[derive(Clone, Debug)]
pub enum NlOp<L> {
    /// law(input, signals).
    Law(L),
    /// c |input| input.
    Quadratic(f64),
    /// k max(input, 0).
    Unilateral(f64),
    /// input · law(0, signals): a modulated TF or GY.
    Scale(L),
    /// input / law(0, signals).
    Divide(L),
    /// law(input, signals) of a law that gives several values ([`Law::outputs`]): into
    /// this op's atom and the next ones, which are [`NlOp::Output`]s.
    Outputs(L),
    /// A further value of the [`NlOp::Outputs`] before it: written by that op, never
    /// evaluated itself (it has no inputs and no place in the evaluation order).
    Output,
}

/// Sparse rows over the atom vector z, in compressed-row form.
#[derive(Clone, Debug, Default)]
struct Rows {
    ptr: Vec<u32>,
    col: Vec<u32>,
    coef: Vec<f64>,
}

impl Rows {
    fn new() -> Self {
        Rows {
            ptr: vec![0],
            col: vec![],
            coef: vec![],
        }
    }
    fn push(&mut self, cols: impl IntoIterator<Item = (u32, f64)>) -> usize {
        for (c, v) in cols {
            if v != 0.0 {
                self.col.push(c);
                self.coef.push(v);
            }
        }
        self.ptr.push(self.col.len() as u32);
        self.ptr.len() - 2
    }
    /// Σ coef·z[col] over one row.
    ///
    /// Invariant (checked once in [`Plan::compile`]): every `col` < the length of the atom
    /// vector and `ptr` is non-decreasing within `col`; so the unchecked reads are in bounds.
    #[inline(always)]
    fn dot(&self, row: usize, z: &[f64]) -> f64 {
        debug_assert!(row + 1 < self.ptr.len());
        // SAFETY: see the invariant above; `row` comes from the plan's own row tables.
        unsafe {
            let a = *self.ptr.get_unchecked(row) as usize;
            let b = *self.ptr.get_unchecked(row + 1) as usize;
            let mut s = 0.0;
            for k in a..b {
                s += *self.coef.get_unchecked(k)
                    * *z.get_unchecked(*self.col.get_unchecked(k) as usize);
            }
            s
        }
    }
    fn nnz(&self) -> usize {
        self.col.len()
    }
}

/// What a storage element stores, for the energy report.
#[derive(Clone, Debug)]
enum Store {
    I { state: usize, inertia: f64 },
    C { state: usize, law: CLaw },
}

/// Source of the plans' identities: each compiled plan takes the next number, so that a
/// workspace or a probe can say which plan made it.
static NEXT_PLAN: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

/// A compiled bond graph. Build with [`Plan::compile`].
///
/// Safety of the unchecked reads: a [`Workspace`] and a [`Probe`] carry the identity of the
/// plan that made them, and every entry that reads through one checks it (a mismatch
/// panics, naming it) — so the rows of this plan only ever index an atom vector of this
/// plan's length. A clone keeps the identity: it has the same rows.
#[derive(Clone, Debug)]
pub struct Plan<L> {
    id: u64,
    n_states: usize,
    n_external: usize,
    state_elements: Vec<ElemId>,
    state_names: Vec<String>,
    nl: Vec<NlOp<L>>,
    /// For op k: rows `nl_rows[k]..nl_rows[k+1]` of `rows` are its inputs.
    nl_rows: Vec<usize>,
    /// The order the ops are evaluated in: first the `n_leaves` that read no op's output
    /// (each depends on states, inputs and time alone), then the rest, each set in its
    /// own (dependency) order. The leaves' inputs are all read first and their laws then
    /// applied in one tight loop, so that their costly arithmetic (the square roots and
    /// divisions of the wall friction's factors, one per segment) overlaps in the
    /// processor instead of waiting on the branches of the row reads. Every op reads the
    /// same values in either order and computes them the same way: only the schedule
    /// differs, and the results are the same to the bit.
    order: Vec<u32>,
    /// The leaves of one output (the first of `order`); the leaves of several
    /// ([`NlOp::Outputs`], the wall friction's) follow them, up to `n_leaves`.
    n_single_leaves: usize,
    n_leaves: usize,
    /// Whether an op after the leaves gives several outputs (one that reads another
    /// op's output): those are then evaluated by a loop of their own.
    rest_multi: bool,
    /// For leaf i (of `order`): its inputs are `leaf_inputs[i]..leaf_inputs[i+1]` of the
    /// workspace's buffer.
    leaf_inputs: Vec<u32>,
    deriv_rows: Vec<usize>,
    effort_rows: Vec<usize>,
    flow_rows: Vec<usize>,
    block_nl: Vec<Option<usize>>,
    element_state: Vec<Option<usize>>,
    rows: Rows,
    stores: Vec<Store>,
    resistors: Vec<(ElemId, BondId)>,
    sources: Vec<(ElemId, BondId, f64)>,
    names: Vec<String>,
    causality: Causality,
}

/// Scratch memory for evaluations; one per thread. Made by [`Plan::workspace`], usable
/// with that plan (and its clones) only.
#[derive(Clone, Debug)]
pub struct Workspace {
    plan: u64,
    z: Vec<f64>,
    /// The leaf ops' inputs, read before their laws are applied.
    leaf_inputs: Vec<f64>,
}

impl Workspace {
    /// The atom vector of the last evaluation.
    pub fn z(&self) -> &[f64] {
        &self.z
    }
}

/// A precompiled read-out of one signal, for outputs and measurements. Made by
/// [`Plan::probe`], usable with that plan (and its clones) only.
#[derive(Clone, Copy, Debug)]
pub struct Probe {
    plan: u64,
    at: ProbeAt,
}

#[derive(Clone, Copy, Debug)]
enum ProbeAt {
    Row(usize),
    Atom(usize),
}

struct Compiler<'g, L> {
    g: &'g Graph<L>,
    c: &'g Causality,
    ports: Vec<Vec<BondId>>,
    state_of: Vec<Option<usize>>,
    memo: Vec<Option<Expr>>,
    visiting: Vec<bool>,
    stack: Vec<usize>,
    nl: Vec<NlOp<L>>,
    nl_inputs: Vec<Vec<Expr>>,
    block_nl: Vec<Option<usize>>,
}

const EFFORT: usize = 0;
const FLOW: usize = 1;

impl<L: Law> Compiler<'_, L> {
    fn var_name(&self, v: usize) -> String {
        let b = v / 2;
        let bond = self.g.bonds[b];
        format!(
            "{} of bond '{}'→'{}'",
            if v % 2 == EFFORT { "effort" } else { "flow" },
            self.g.elements[bond.from].name,
            self.g.elements[bond.to].name
        )
    }

    fn signal(&mut self, s: Signal) -> Result<Expr, GraphError> {
        Ok(match s {
            Signal::Effort(b) => self.var(2 * b + EFFORT)?,
            Signal::Flow(b) => self.var(2 * b + FLOW)?,
            Signal::State(e) => vec![(
                Atom::State(self.state_of[e].expect("checked state signal")),
                1.0,
            )],
            Signal::Block(e) => vec![(Atom::Nl(self.block_op(e)?), 1.0)],
            Signal::Output(e, j) => vec![(Atom::Nl(self.block_op(e)? + j), 1.0)],
            Signal::External(j) => vec![(Atom::External(j), 1.0)],
            Signal::Time => vec![(Atom::Time, 1.0)],
        })
    }

    /// The op of block `e` (its first output), pushed on first use; a law that gives
    /// several values takes as many consecutive ops.
    fn block_op(&mut self, e: ElemId) -> Result<usize, GraphError> {
        if let Some(k) = self.block_nl[e] {
            return Ok(k);
        }
        let Kind::Block(law, sigs) = &self.g.elements[e].kind else {
            unreachable!()
        };
        let (law, sigs) = (law.clone(), sigs.clone());
        let outputs = law.outputs();
        let k = if outputs > 1 {
            let k = self.push_law(NlOp::Outputs(law), vec![], &sigs)?;
            for _ in 1..outputs {
                self.nl.push(NlOp::Output);
                self.nl_inputs.push(vec![]);
            }
            k
        } else {
            self.push_law(NlOp::Law(law), vec![], &sigs)?
        };
        self.block_nl[e] = Some(k);
        Ok(k)
    }

    fn push_law(&mut self, op: NlOp<L>, input: Expr, sigs: &[Signal]) -> Result<usize, GraphError> {
        let mut inputs = vec![input];
        for &s in sigs {
            inputs.push(self.signal(s)?);
        }
        assert!(
            inputs.len() <= MAX_LAW_INPUTS,
            "a law takes at most {} inputs",
            MAX_LAW_INPUTS - 1
        );
        self.nl.push(op);
        self.nl_inputs.push(inputs);
        Ok(self.nl.len() - 1)
    }

    fn source(&mut self, s: &Source<L>) -> Result<Expr, GraphError> {
        Ok(match s {
            Source::Constant(v) => vec![(Atom::One, *v)],
            Source::Scaled(gain, sig) => scaled(&self.signal(*sig)?, *gain),
            Source::Law(law, sigs) => {
                let k = self.push_law(NlOp::Law(law.clone()), vec![], sigs)?;
                vec![(Atom::Nl(k), 1.0)]
            }
        })
    }

    /// `x · n` or `x / n` for a TF/GY modulus.
    fn modulate(&mut self, m: &Modulus<L>, x: Expr, divide: bool) -> Result<Expr, GraphError> {
        Ok(match m {
            Modulus::Constant(n) => scaled(&x, if divide { 1.0 / n } else { *n }),
            Modulus::Law(law, sigs) => {
                let op = if divide {
                    NlOp::Divide(law.clone())
                } else {
                    NlOp::Scale(law.clone())
                };
                let k = self.push_law(op, x, sigs)?;
                vec![(Atom::Nl(k), 1.0)]
            }
        })
    }

    fn sign_at(&self, b: BondId, j: ElemId) -> f64 {
        if self.g.bonds[b].to == j {
            1.0
        } else {
            -1.0
        }
    }

    /// Expression of variable v (2·bond + EFFORT/FLOW), memoised; a cycle is an algebraic loop.
    fn var(&mut self, v: usize) -> Result<Expr, GraphError> {
        if let Some(e) = &self.memo[v] {
            return Ok(e.clone());
        }
        if self.visiting[v] {
            let start = self.stack.iter().position(|&s| s == v).unwrap_or(0);
            let chain: Vec<String> = self.stack[start..]
                .iter()
                .map(|&s| self.var_name(s))
                .collect();
            return Err(GraphError::EvaluationLoop {
                chain: chain.join(" → "),
            });
        }
        self.visiting[v] = true;
        self.stack.push(v);
        let e = self.compute(v)?;
        self.stack.pop();
        self.visiting[v] = false;
        self.memo[v] = Some(e.clone());
        Ok(e)
    }

    fn compute(&mut self, v: usize) -> Result<Expr, GraphError> {
        let b = v / 2;
        let is_effort = v % 2 == EFFORT;
        let by = self.c.effort_by[b];
        let elem = if is_effort {
            by
        } else {
            self.g.bonds[b].other(by)
        };
        let kind = self.g.elements[elem].kind.clone();
        let name = self.g.elements[elem].name.clone();
        Ok(match kind {
            Kind::Se(s) | Kind::Sf(s) => self.source(&s)?,
            Kind::I { inertia } => vec![(Atom::State(self.state_of[elem].unwrap()), 1.0 / inertia)],
            Kind::C(CLaw::Linear { stiffness }) => {
                vec![(Atom::State(self.state_of[elem].unwrap()), stiffness)]
            }
            Kind::C(CLaw::Unilateral { stiffness }) => {
                let q = vec![(Atom::State(self.state_of[elem].unwrap()), 1.0)];
                let k = self.push_law(NlOp::Unilateral(stiffness), q, &[])?;
                vec![(Atom::Nl(k), 1.0)]
            }
            Kind::R(law) => {
                if is_effort {
                    let f = self.var(2 * b + FLOW)?;
                    match law {
                        RLaw::Linear(r) => scaled(&f, r),
                        RLaw::Quadratic(c) => {
                            vec![(Atom::Nl(self.push_law(NlOp::Quadratic(c), f, &[])?), 1.0)]
                        }
                        RLaw::Law(l, sigs) => {
                            vec![(Atom::Nl(self.push_law(NlOp::Law(l), f, &sigs)?), 1.0)]
                        }
                        RLaw::Signal(sig) => self.signal(sig)?,
                    }
                } else {
                    let RLaw::Linear(r) = law else {
                        return Err(GraphError::NonInvertibleR { element: name });
                    };
                    if r == 0.0 {
                        return Err(GraphError::BadParameter {
                            element: name,
                            what: "resistance",
                            rule: "non-zero when the R receives effort",
                            value: r,
                        });
                    }
                    scaled(&self.var(2 * b + EFFORT)?, 1.0 / r)
                }
            }
            Kind::Zero | Kind::One => {
                let zero = matches!(kind, Kind::Zero);
                let ports = self.ports[elem].clone();
                // The special bond: effort in (0) or flow in (1).
                let k = *ports
                    .iter()
                    .find(|&&p| {
                        if zero {
                            self.c.effort_by[p] != elem
                        } else {
                            self.c.effort_by[p] == elem
                        }
                    })
                    .expect("causality assigned");
                let common = if zero { EFFORT } else { FLOW };
                if (is_effort && zero) || (!is_effort && !zero) {
                    // The common variable, read from the special bond.
                    self.var(2 * k + common)?
                } else {
                    // The sum on the special bond: Σ s_j x_j = 0.
                    let other = if zero { FLOW } else { EFFORT };
                    let sk = self.sign_at(k, elem);
                    let mut acc = Expr::new();
                    for &j in ports.iter().filter(|&&j| j != k) {
                        let xj = self.var(2 * j + other)?;
                        add_into(&mut acc, &xj, -sk * self.sign_at(j, elem));
                    }
                    acc
                }
            }
            Kind::TF(m) => {
                let ports = self.ports[elem].clone();
                let (b1, b2) = (ports[0], ports[1]);
                let effort_in_at_1 = self.c.effort_by[b1] != elem;
                match (effort_in_at_1, b == b1, is_effort) {
                    (true, false, true) => {
                        let x = self.var(2 * b1 + EFFORT)?;
                        self.modulate(&m, x, false)?
                    }
                    (true, true, false) => {
                        let x = self.var(2 * b2 + FLOW)?;
                        self.modulate(&m, x, false)?
                    }
                    (false, true, true) => {
                        let x = self.var(2 * b2 + EFFORT)?;
                        self.modulate(&m, x, true)?
                    }
                    (false, false, false) => {
                        let x = self.var(2 * b1 + FLOW)?;
                        self.modulate(&m, x, true)?
                    }
                    _ => unreachable!("TF computes only its own outputs"),
                }
            }
            Kind::GY(m) => {
                let ports = self.ports[elem].clone();
                let (b1, b2) = (ports[0], ports[1]);
                let other = if b == b1 { b2 } else { b1 };
                if is_effort {
                    let x = self.var(2 * other + FLOW)?;
                    self.modulate(&m, x, false)?
                } else {
                    let x = self.var(2 * other + EFFORT)?;
                    self.modulate(&m, x, true)?
                }
            }
            Kind::Block(..) | Kind::Integrator(_) => unreachable!("signal elements have no bonds"),
        })
    }
}

/// The value of op `op` at inputs `inp` (its own input, then its signals).
#[inline(always)]
fn apply<L: Law>(op: &NlOp<L>, inp: &[f64]) -> f64 {
    match op {
        NlOp::Law(l) => l.eval(inp[0], &inp[1..]),
        NlOp::Quadratic(c) => c * inp[0].abs() * inp[0],
        NlOp::Unilateral(kc) => kc * inp[0].max(0.0),
        NlOp::Scale(l) => inp[0] * l.eval(0.0, &inp[1..]),
        NlOp::Divide(l) => inp[0] / l.eval(0.0, &inp[1..]),
        NlOp::Outputs(..) | NlOp::Output => unreachable!("evaluated by apply_into"),
    }
}

/// Op `op` at inputs `inp` into `z[at..]`: its atom and (for a law that gives several
/// values) the next ones.
#[inline(always)]
fn apply_into<L: Law>(op: &NlOp<L>, inp: &[f64], z: &mut [f64], at: usize) {
    match op {
        NlOp::Outputs(l) => l.eval_outputs(inp[0], &inp[1..], &mut z[at..at + l.outputs()]),
        op => z[at] = apply(op, inp),
    }
}

impl<L: Law> Plan<L> {
    /// Checks the graph, assigns causality and folds the equations.
    pub fn compile(g: &Graph<L>) -> Result<Self, GraphError> {
        g.check()?;
        let c = super::causality::assign(g)?;
        let ports = g.port_lists();
        let mut state_of = vec![None; g.elements.len()];
        let mut state_elements = vec![];
        for (e, el) in g.elements.iter().enumerate() {
            if matches!(el.kind, Kind::I { .. } | Kind::C(_) | Kind::Integrator(_)) {
                state_of[e] = Some(state_elements.len());
                state_elements.push(e);
            }
        }
        let n_external = g
            .elements
            .iter()
            .flat_map(|el| el.kind_signals())
            .filter_map(|s| {
                if let Signal::External(j) = s {
                    Some(j + 1)
                } else {
                    None
                }
            })
            .max()
            .unwrap_or(0);
        let nb = g.bonds.len();
        let mut cp = Compiler {
            g,
            c: &c,
            ports,
            state_of: state_of.clone(),
            memo: vec![None; 2 * nb],
            visiting: vec![false; 2 * nb],
            stack: vec![],
            nl: vec![],
            nl_inputs: vec![],
            block_nl: vec![None; g.elements.len()],
        };
        let mut bond_exprs = Vec::with_capacity(2 * nb);
        for v in 0..2 * nb {
            bond_exprs.push(cp.var(v)?);
        }
        let mut deriv_exprs = vec![];
        for &e in &state_elements {
            let ex = match &g.elements[e].kind {
                Kind::I { .. } => {
                    let b = cp.ports[e][0];
                    scaled(&bond_exprs[2 * b + EFFORT], cp.sign_at(b, e))
                }
                Kind::C(_) => {
                    let b = cp.ports[e][0];
                    scaled(&bond_exprs[2 * b + FLOW], cp.sign_at(b, e))
                }
                Kind::Integrator(sig) => cp.signal(*sig)?,
                _ => unreachable!(),
            };
            deriv_exprs.push(ex);
        }
        // Blocks nobody reads are still evaluated, so their outputs can be probed.
        for (e, el) in g.elements.iter().enumerate() {
            if matches!(el.kind, Kind::Block(..)) {
                cp.signal(Signal::Block(e))?;
            }
        }
        let n = state_elements.len();
        let m = cp.nl.len();
        let index = |a: Atom| -> u32 {
            (match a {
                Atom::State(i) => i,
                Atom::Nl(k) => n + k,
                Atom::External(j) => n + m + j,
                Atom::One => n + m + n_external,
                Atom::Time => n + m + n_external + 1,
            }) as u32
        };
        let mut rows = Rows::new();
        let push = |rows: &mut Rows, e: &Expr| {
            let mut cols: Vec<(u32, f64)> = e.iter().map(|&(a, c)| (index(a), c)).collect();
            cols.sort_by_key(|x| x.0);
            rows.push(cols)
        };
        let mut nl_rows = vec![];
        for inputs in &cp.nl_inputs {
            nl_rows.push(rows.ptr.len() - 1);
            for e in inputs {
                push(&mut rows, e);
            }
        }
        nl_rows.push(rows.ptr.len() - 1);
        let leaf: Vec<bool> = cp
            .nl_inputs
            .iter()
            .map(|inputs| {
                inputs
                    .iter()
                    .flatten()
                    .all(|&(a, _)| !matches!(a, Atom::Nl(_)))
            })
            .collect();
        // A further output of an op is written by that op: it has no place of its own. The
        // leaves of one output come first, then those of several, then the rest.
        let single = |k: usize| !matches!(cp.nl[k], NlOp::Output | NlOp::Outputs(..));
        let multi = |k: usize| matches!(cp.nl[k], NlOp::Outputs(..));
        let order: Vec<u32> = (0..m)
            .filter(|&k| leaf[k] && single(k))
            .chain((0..m).filter(|&k| leaf[k] && multi(k)))
            .chain((0..m).filter(|&k| !leaf[k]))
            .map(|k| k as u32)
            .collect();
        let n_single_leaves = (0..m).filter(|&k| leaf[k] && single(k)).count();
        let n_leaves = n_single_leaves + (0..m).filter(|&k| leaf[k] && multi(k)).count();
        let rest_multi = order[n_leaves..].iter().any(|&k| multi(k as usize));
        let mut leaf_inputs = vec![0u32];
        for &k in &order[..n_leaves] {
            let k = k as usize;
            let count = (nl_rows[k + 1] - nl_rows[k]) as u32;
            leaf_inputs.push(leaf_inputs.last().unwrap() + count);
        }
        let deriv_rows = deriv_exprs.iter().map(|e| push(&mut rows, e)).collect();
        let mut effort_rows = vec![];
        let mut flow_rows = vec![];
        for b in 0..nb {
            effort_rows.push(push(&mut rows, &bond_exprs[2 * b + EFFORT]));
            flow_rows.push(push(&mut rows, &bond_exprs[2 * b + FLOW]));
        }
        let mut stores = vec![];
        let mut resistors = vec![];
        let mut sources = vec![];
        for (e, el) in g.elements.iter().enumerate() {
            match &el.kind {
                Kind::I { inertia } => stores.push(Store::I {
                    state: state_of[e].unwrap(),
                    inertia: *inertia,
                }),
                Kind::C(law) => stores.push(Store::C {
                    state: state_of[e].unwrap(),
                    law: *law,
                }),
                Kind::R(_) => resistors.push((e, cp.ports[e][0])),
                Kind::Se(_) | Kind::Sf(_) => {
                    let b = cp.ports[e][0];
                    sources.push((e, b, if g.bonds[b].from == e { 1.0 } else { -1.0 }));
                }
                _ => {}
            }
        }
        let z_len = (n + m + n_external + 2) as u32;
        assert!(
            rows.col.iter().all(|&c| c < z_len),
            "plan rows index past the atom vector"
        );
        let block_nl = cp.block_nl.clone();
        let nl = cp.nl;
        Ok(Plan {
            id: NEXT_PLAN.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
            n_states: n,
            n_external,
            state_names: state_elements
                .iter()
                .map(|&e| g.elements[e].name.clone())
                .collect(),
            state_elements,
            nl,
            nl_rows,
            order,
            n_single_leaves,
            n_leaves,
            rest_multi,
            leaf_inputs,
            deriv_rows,
            effort_rows,
            flow_rows,
            block_nl,
            element_state: state_of,
            rows,
            stores,
            resistors,
            sources,
            names: g.elements.iter().map(|el| el.name.clone()).collect(),
            causality: c,
        })
    }

    /// Number of states (I and C elements, integrators).
    pub fn n_states(&self) -> usize {
        self.n_states
    }
    /// Number of external input slots (`Signal::External`).
    pub fn n_external(&self) -> usize {
        self.n_external
    }
    /// Number of nonlinear laws the plan evaluates.
    pub fn n_nonlinear(&self) -> usize {
        self.nl.len()
    }
    /// Stored nonzeros of all rows, diagnostics included.
    pub fn nnz(&self) -> usize {
        self.rows.nnz()
    }
    /// Nonzeros read per evaluation: the work of one right-hand side.
    pub fn nnz_per_evaluation(&self) -> usize {
        let r = &self.rows;
        let span = |a: usize, b: usize| (r.ptr[b] - r.ptr[a]) as usize;
        let nl = span(self.nl_rows[0], *self.nl_rows.last().unwrap());
        let d: usize = self.deriv_rows.iter().map(|&k| span(k, k + 1)).sum();
        nl + d
    }
    /// The bonds' causality as assigned.
    pub fn causality(&self) -> &Causality {
        &self.causality
    }
    /// Name of state i (the name of its element).
    pub fn state_name(&self, i: usize) -> &str {
        &self.state_names[i]
    }
    /// Index in the state vector of an I, C or integrator element.
    pub fn state_index(&self, e: ElemId) -> Option<usize> {
        self.element_state[e]
    }
    /// The element whose state is state `i`.
    pub fn state_element(&self, i: usize) -> ElemId {
        self.state_elements[i]
    }

    /// For each state derivative, the states it reads through the rows and the laws,
    /// whatever the laws' values (a unilateral contact depends on its deflection even
    /// while open): the structural sparsity of ∂f/∂x, for the implicit solver.
    pub fn state_dependencies(&self) -> Vec<Vec<usize>> {
        let (n, m) = (self.n_states, self.nl.len());
        let r = &self.rows;
        let mut nl_deps: Vec<Vec<usize>> = Vec::with_capacity(m);
        let collect = |rows: std::ops::Range<usize>, nl_deps: &[Vec<usize>]| {
            let mut d = vec![];
            for row in rows {
                for k in r.ptr[row] as usize..r.ptr[row + 1] as usize {
                    let c = r.col[k] as usize;
                    if c < n {
                        d.push(c);
                    } else if c < n + m {
                        d.extend_from_slice(&nl_deps[c - n]);
                    }
                }
            }
            d.sort_unstable();
            d.dedup();
            d
        };
        for k in 0..m {
            // Laws are in dependency order: a law reads only the ones before it. A further
            // output of an op depends on what that op reads.
            let d = match self.nl[k] {
                NlOp::Output => nl_deps[k - 1].clone(),
                _ => collect(self.nl_rows[k]..self.nl_rows[k + 1], &nl_deps),
            };
            nl_deps.push(d);
        }
        self.deriv_rows
            .iter()
            .map(|&row| collect(row..row + 1, &nl_deps))
            .collect()
    }

    /// A workspace for this plan (the only kind `evaluate` and `read` accept).
    pub fn workspace(&self) -> Workspace {
        Workspace {
            plan: self.id,
            z: vec![0.0; self.n_states + self.nl.len() + self.n_external + 2],
            leaf_inputs: vec![0.0; *self.leaf_inputs.last().unwrap() as usize],
        }
    }

    /// Panics unless `ws` was made by this plan: the guard of the unchecked reads.
    #[inline(always)]
    fn check(&self, ws: &Workspace) {
        assert!(
            ws.plan == self.id,
            "a workspace of plan {} used with plan {}: make one with this plan's workspace()",
            ws.plan,
            self.id
        );
    }

    /// Evaluates every atom at (t, x, u) into the workspace.
    #[inline]
    pub fn evaluate(&self, t: f64, x: &[f64], u: &[f64], ws: &mut Workspace) {
        let (n, m) = (self.n_states, self.nl.len());
        self.check(ws);
        let z = &mut ws.z;
        z[..n].copy_from_slice(&x[..n]);
        z[n + m..n + m + self.n_external].copy_from_slice(&u[..self.n_external]);
        z[n + m + self.n_external] = 1.0;
        z[n + m + self.n_external + 1] = t;
        let (leaves, rest) = self.order.split_at(self.n_leaves);
        // The leaves: every input first (they read no op's output), then every law.
        let buf = &mut ws.leaf_inputs;
        let mut j = 0;
        for &k in leaves {
            let k = k as usize;
            for r in self.nl_rows[k]..self.nl_rows[k + 1] {
                buf[j] = self.rows.dot(r, z);
                j += 1;
            }
        }
        let (single, multi) = leaves.split_at(self.n_single_leaves);
        for (i, &k) in single.iter().enumerate() {
            let inp = &buf[self.leaf_inputs[i] as usize..self.leaf_inputs[i + 1] as usize];
            z[n + k as usize] = apply(&self.nl[k as usize], inp);
        }
        for (i, &k) in multi.iter().enumerate() {
            let i = self.n_single_leaves + i;
            let inp = &buf[self.leaf_inputs[i] as usize..self.leaf_inputs[i + 1] as usize];
            apply_into(&self.nl[k as usize], inp, z, n + k as usize);
        }
        let mut inp = [0.0; MAX_LAW_INPUTS];
        if self.rest_multi {
            self.evaluate_rest_multi(rest, z, &mut inp);
            return;
        }
        for &k in rest {
            let k = k as usize;
            let (r0, r1) = (self.nl_rows[k], self.nl_rows[k + 1]);
            for (slot, r) in (r0..r1).enumerate() {
                inp[slot] = self.rows.dot(r, z);
            }
            z[n + k] = apply(&self.nl[k], &inp[..r1 - r0]);
        }
    }

    /// The ops after the leaves when some give several outputs (a law of several outputs
    /// that reads another op's output): the loop of [`evaluate`](Self::evaluate) with
    /// a case for those, kept apart so that loop has none.
    #[cold]
    #[inline(never)]
    fn evaluate_rest_multi(&self, rest: &[u32], z: &mut [f64], inp: &mut [f64; MAX_LAW_INPUTS]) {
        let n = self.n_states;
        for &k in rest {
            let k = k as usize;
            let (r0, r1) = (self.nl_rows[k], self.nl_rows[k + 1]);
            for (slot, r) in (r0..r1).enumerate() {
                inp[slot] = self.rows.dot(r, z);
            }
            apply_into(&self.nl[k], &inp[..r1 - r0], z, n + k);
        }
    }

    /// State derivatives from the atoms of the last [`evaluate`](Self::evaluate).
    #[inline]
    pub fn derivatives(&self, ws: &Workspace, dx: &mut [f64]) {
        self.check(ws);
        for (i, &r) in self.deriv_rows.iter().enumerate() {
            dx[i] = self.rows.dot(r, &ws.z);
        }
    }

    /// dx/dt = f(t, x, u).
    #[inline]
    pub fn rhs(&self, t: f64, x: &[f64], u: &[f64], ws: &mut Workspace, dx: &mut [f64]) {
        self.evaluate(t, x, u, ws);
        self.derivatives(ws, dx);
    }

    /// A read-out of `s`, valid after `evaluate`.
    pub fn probe(&self, s: Signal) -> Probe {
        let at = match s {
            Signal::Effort(b) => ProbeAt::Row(self.effort_rows[b]),
            Signal::Flow(b) => ProbeAt::Row(self.flow_rows[b]),
            Signal::State(e) => ProbeAt::Atom(self.element_state[e].expect("state element")),
            Signal::Block(e) => {
                ProbeAt::Atom(self.n_states + self.block_nl[e].expect("block element"))
            }
            Signal::Output(e, j) => {
                ProbeAt::Atom(self.n_states + self.block_nl[e].expect("block element") + j)
            }
            Signal::External(j) => {
                assert!(
                    j < self.n_external,
                    "external input {j} of {}",
                    self.n_external
                );
                ProbeAt::Atom(self.n_states + self.nl.len() + j)
            }
            Signal::Time => ProbeAt::Atom(self.n_states + self.nl.len() + self.n_external + 1),
        };
        Probe { plan: self.id, at }
    }

    #[inline]
    /// The value of probe `p` after the last evaluation into `ws`.
    pub fn read(&self, p: Probe, ws: &Workspace) -> f64 {
        self.check(ws);
        assert!(
            p.plan == self.id,
            "a probe of plan {} read with plan {}: make it with this plan's probe()",
            p.plan,
            self.id
        );
        match p.at {
            ProbeAt::Row(r) => self.rows.dot(r, &ws.z),
            ProbeAt::Atom(i) => ws.z[i],
        }
    }

    /// The effort on bond `b` after the last evaluation into `ws`.
    pub fn effort(&self, b: BondId, ws: &Workspace) -> f64 {
        self.check(ws);
        self.rows.dot(self.effort_rows[b], &ws.z)
    }
    /// The flow on bond `b` after the last evaluation into `ws`.
    pub fn flow(&self, b: BondId, ws: &Workspace) -> f64 {
        self.check(ws);
        self.rows.dot(self.flow_rows[b], &ws.z)
    }

    /// Energy stored in the I and C elements at state x.
    pub fn stored_energy(&self, x: &[f64]) -> f64 {
        self.stores
            .iter()
            .map(|s| match *s {
                Store::I { state, inertia } => 0.5 * x[state] * x[state] / inertia,
                Store::C {
                    state,
                    law: CLaw::Linear { stiffness },
                } => 0.5 * stiffness * x[state] * x[state],
                Store::C {
                    state,
                    law: CLaw::Unilateral { stiffness },
                } => 0.5 * stiffness * x[state].max(0.0).powi(2),
            })
            .sum()
    }

    /// d(stored energy)/dt = Σ ∂E/∂xᵢ ẋᵢ at state x with derivatives dx (the chain rule on
    /// the storage laws alone; compare with [`power_report`](Self::power_report)).
    pub fn storage_power(&self, x: &[f64], dx: &[f64]) -> f64 {
        self.stores
            .iter()
            .map(|s| match *s {
                Store::I { state, inertia } => x[state] / inertia * dx[state],
                Store::C {
                    state,
                    law: CLaw::Linear { stiffness },
                } => stiffness * x[state] * dx[state],
                Store::C {
                    state,
                    law: CLaw::Unilateral { stiffness },
                } => stiffness * x[state].max(0.0) * dx[state],
            })
            .sum()
    }

    /// Power balance after `evaluate`: (element name, power) for every source (delivered to
    /// the graph) and every R (dissipated).
    pub fn power_report(&self, ws: &Workspace) -> PowerReport {
        let sources = self
            .sources
            .iter()
            .map(|&(e, b, s)| {
                (
                    self.names[e].clone(),
                    s * self.effort(b, ws) * self.flow(b, ws),
                )
            })
            .collect();
        let dissipated = self
            .resistors
            .iter()
            .map(|&(e, b)| (self.names[e].clone(), self.effort(b, ws) * self.flow(b, ws)))
            .collect();
        PowerReport {
            sources,
            dissipated,
        }
    }
}

/// Power delivered by each source and dissipated by each R, in W.
#[derive(Clone, Debug)]
pub struct PowerReport {
    /// Power delivered by each source (W).
    pub sources: Vec<(String, f64)>,
    /// Power dissipated by each resistor (W).
    pub dissipated: Vec<(String, f64)>,
}

impl PowerReport {
    /// Sources less dissipation: the rate of change of the stored energy (W).
    pub fn net(&self) -> f64 {
        self.sources.iter().map(|s| s.1).sum::<f64>()
            - self.dissipated.iter().map(|s| s.1).sum::<f64>()
    }
}

impl<L> super::graph::Element<L> {
    fn kind_signals(&self) -> Vec<Signal> {
        self.kind.signal_list()
    }
}
