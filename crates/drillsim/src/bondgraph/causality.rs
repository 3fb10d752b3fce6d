//! Sequential causality assignment procedure (SCAP, Karnopp–Margolis–Rosenberg).
//!
//! Each bond gets the element that decides its effort (the other end decides its flow);
//! the causal stroke sits at the end that *receives* the effort. Order: sources, then
//! storage elements in integral causality one at a time, each followed by propagation
//! through junctions, TF and GY. A storage element left in derivative causality, or an R
//! whose causality is still open at the end (an algebraic loop), is an error.

use super::graph::{ElemId, Graph, GraphError, Kind, Law, RLaw};

/// Causality of every bond: `effort_by[b]` is the element that imposes the effort on bond b.
#[derive(Clone, Debug)]
pub struct Causality {
    /// For each bond, the element that imposes its effort.
    pub effort_by: Vec<ElemId>,
}

struct Assigner<'g, L> {
    g: &'g Graph<L>,
    ports: Vec<Vec<usize>>,
    effort_by: Vec<Option<ElemId>>,
    /// Elements whose rules may fire since one of their bonds got its causality.
    queue: Vec<ElemId>,
    queued: Vec<bool>,
}

impl<L: Law> Assigner<'_, L> {
    /// Sets bond b's effort to be imposed by element `by`; a conflicting earlier choice is an error.
    fn set(&mut self, b: usize, by: ElemId, at: ElemId) -> Result<bool, GraphError> {
        match self.effort_by[b] {
            Some(prev) if prev == by => Ok(false),
            Some(prev) => {
                let el = &self.g.elements[at];
                Err(GraphError::CausalConflict {
                    junction: el.name.clone(),
                    symbol: el.kind.symbol(),
                    detail: format!(
                        "bond {b} ('{}' – '{}') needs its effort from '{}' but already takes it from '{}'",
                        self.g.elements[self.g.bonds[b].from].name,
                        self.g.elements[self.g.bonds[b].to].name,
                        self.g.elements[by].name,
                        self.g.elements[prev].name
                    ),
                })
            }
            None => {
                self.effort_by[b] = Some(by);
                let bond = self.g.bonds[b];
                for e in [bond.from, bond.to] {
                    if !self.queued[e] {
                        self.queued[e] = true;
                        self.queue.push(e);
                    }
                }
                Ok(true)
            }
        }
    }

    /// Applies the junction, TF and GY rules at every element whose bonds changed, until
    /// nothing changes (a work list: linear in the graph's size).
    fn propagate(&mut self) -> Result<(), GraphError> {
        while let Some(e) = self.queue.pop() {
            self.queued[e] = false;
            {
                let ports = self.ports[e].clone();
                match self.g.elements[e].kind {
                    Kind::Zero | Kind::One => {
                        // 0: exactly one bond takes its effort from a neighbour.
                        // 1: exactly one bond takes its effort from the junction (the flow comes in there).
                        let zero = matches!(self.g.elements[e].kind, Kind::Zero);
                        let is_special = |by: ElemId| if zero { by != e } else { by == e };
                        let special: Vec<usize> = ports
                            .iter()
                            .copied()
                            .filter(|&b| self.effort_by[b].is_some_and(is_special))
                            .collect();
                        let open: Vec<usize> = ports
                            .iter()
                            .copied()
                            .filter(|&b| self.effort_by[b].is_none())
                            .collect();
                        if special.len() > 1 {
                            let el = &self.g.elements[e];
                            let names: Vec<String> = special
                                .iter()
                                .map(|&b| {
                                    format!("'{}'", self.g.elements[self.g.bonds[b].other(e)].name)
                                })
                                .collect();
                            return Err(GraphError::CausalConflict {
                                junction: el.name.clone(),
                                symbol: el.kind.symbol(),
                                detail: format!(
                                    "{} each impose the {}",
                                    names.join(" and "),
                                    if zero { "effort" } else { "flow" }
                                ),
                            });
                        }
                        if special.len() == 1 {
                            for b in open {
                                let by = if zero { e } else { self.g.bonds[b].other(e) };
                                self.set(b, by, e)?;
                            }
                        } else if open.len() == 1 {
                            let b = open[0];
                            let by = if zero { self.g.bonds[b].other(e) } else { e };
                            self.set(b, by, e)?;
                        }
                    }
                    Kind::TF(_) | Kind::GY(_) => {
                        let tf = matches!(self.g.elements[e].kind, Kind::TF(_));
                        for (known, other) in [(ports[0], ports[1]), (ports[1], ports[0])] {
                            if let (Some(by), None) = (self.effort_by[known], self.effort_by[other])
                            {
                                let effort_in = by != e;
                                // TF passes effort through; GY turns effort in into effort in.
                                let other_by = if effort_in == tf {
                                    e
                                } else {
                                    self.g.bonds[other].other(e)
                                };
                                self.set(other, other_by, e)?;
                            }
                        }
                        if let (Some(b0), Some(b1)) =
                            (self.effort_by[ports[0]], self.effort_by[ports[1]])
                        {
                            let (in0, in1) = (b0 != e, b1 != e);
                            if (tf && in0 == in1) || (!tf && in0 != in1) {
                                let el = &self.g.elements[e];
                                return Err(GraphError::CausalConflict {
                                    junction: el.name.clone(),
                                    symbol: el.kind.symbol(),
                                    detail: "both ports imposed from outside in incompatible ways"
                                        .into(),
                                });
                            }
                        }
                    }
                    _ => {}
                }
            }
        }
        Ok(())
    }
}

/// Assigns causality to every bond of `g` (which must have passed `check`).
pub fn assign<L: Law>(g: &Graph<L>) -> Result<Causality, GraphError> {
    let ports = g.port_lists();
    let mut a = Assigner {
        g,
        ports,
        effort_by: vec![None; g.bonds.len()],
        queue: vec![],
        queued: vec![false; g.elements.len()],
    };

    for (e, el) in g.elements.iter().enumerate() {
        match el.kind {
            Kind::Se(_) => {
                let b = a.ports[e][0];
                a.set(b, e, e)?;
            }
            Kind::Sf(_) => {
                let b = a.ports[e][0];
                a.set(b, g.bonds[b].other(e), e)?;
            }
            _ => continue,
        }
        a.propagate()?;
    }
    for (e, el) in g.elements.iter().enumerate() {
        let b = match el.kind {
            Kind::I { .. } | Kind::C(_) => a.ports[e][0],
            _ => continue,
        };
        if a.effort_by[b].is_some() {
            continue;
        }
        let by = if matches!(el.kind, Kind::C(_)) {
            e
        } else {
            g.bonds[b].other(e)
        };
        a.set(b, by, e)?;
        a.propagate()?;
    }
    // Storage elements in derivative causality.
    for (e, el) in g.elements.iter().enumerate() {
        let (b, derivative, imposed) = match el.kind {
            Kind::I { .. } => {
                let b = a.ports[e][0];
                (b, a.effort_by[b] == Some(e), "flow")
            }
            Kind::C(_) => {
                let b = a.ports[e][0];
                (b, a.effort_by[b].is_some_and(|by| by != e), "effort")
            }
            _ => continue,
        };
        if derivative {
            return Err(GraphError::DerivativeCausality {
                element: el.name.clone(),
                symbol: el.kind.symbol(),
                imposed,
                via: g.elements[g.bonds[b].other(e)].name.clone(),
            });
        }
    }
    let open: Vec<String> = g
        .elements
        .iter()
        .enumerate()
        .filter(|(e, el)| matches!(el.kind, Kind::R(_)) && a.effort_by[a.ports[*e][0]].is_none())
        .map(|(_, el)| format!("'{}'", el.name))
        .collect();
    if !open.is_empty() {
        return Err(GraphError::AlgebraicLoop {
            elements: open.join(", "),
        });
    }
    let mut effort_by = Vec::with_capacity(g.bonds.len());
    for (b, by) in a.effort_by.iter().enumerate() {
        match by {
            Some(by) => effort_by.push(*by),
            None => {
                let bond = g.bonds[b];
                return Err(GraphError::Unconnected {
                    element: format!(
                        "bond {b} ('{}' – '{}')",
                        g.elements[bond.from].name, g.elements[bond.to].name
                    ),
                });
            }
        }
    }
    // A nonlinear R must receive flow.
    for (e, el) in g.elements.iter().enumerate() {
        if let Kind::R(RLaw::Quadratic(_) | RLaw::Law(..) | RLaw::Signal(_)) = el.kind {
            if effort_by[a.ports[e][0]] != e {
                return Err(GraphError::NonInvertibleR {
                    element: el.name.clone(),
                });
            }
        }
    }
    Ok(Causality { effort_by })
}
