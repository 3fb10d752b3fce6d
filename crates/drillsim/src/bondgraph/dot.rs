//! Graphviz DOT rendering of a compiled graph: elements, junctions, bonds with their
//! half arrows (power direction) and causal strokes (at the end that receives effort).

use super::graph::{Graph, Kind, Law, Signal};
use super::plan::Plan;
use std::fmt::Write;

fn escape(s: &str) -> String {
    s.replace('\\', "\\\\").replace('"', "\\\"")
}

/// DOT text of `g` with the causality of `plan` (compiled from `g`).
pub fn to_dot<L: Law>(g: &Graph<L>, plan: &Plan<L>, title: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "digraph \"{}\" {{", escape(title));
    let _ = writeln!(
        s,
        "  graph [rankdir=TB, fontname=\"DejaVu Sans\", label=\"{}\", labelloc=t];",
        escape(title)
    );
    let _ = writeln!(
        s,
        "  node [fontname=\"DejaVu Sans\", fontsize=10, shape=plaintext];"
    );
    let _ = writeln!(s, "  edge [fontname=\"DejaVu Sans\", fontsize=8];");
    for (e, el) in g.elements.iter().enumerate() {
        let _ = match el.kind {
            // Junctions as small circles holding 0 or 1, their names beside them.
            Kind::Zero | Kind::One => writeln!(
                s,
                "  n{e} [label=\"{}\", xlabel=\"{}\", shape=circle, width=0.3, fixedsize=true, fontsize=12];",
                el.kind.symbol(),
                escape(&el.name)
            ),
            Kind::Block(..) | Kind::Integrator(_) => {
                writeln!(s, "  n{e} [label=\"{}\\n{}\", shape=box];", el.kind.symbol(), escape(&el.name))
            }
            _ => writeln!(s, "  n{e} [label=\"{}\\n{}\", shape=plaintext];", el.kind.symbol(), escape(&el.name)),
        };
    }
    let effort_by = &plan.causality().effort_by;
    for (b, bond) in g.bonds.iter().enumerate() {
        // Stroke at the end that receives the effort.
        let stroke_at_head = effort_by[b] == bond.from;
        let (head, tail) = if stroke_at_head {
            ("teelvee", "none")
        } else {
            ("lvee", "tee")
        };
        let _ = writeln!(
            s,
            "  n{} -> n{} [dir=both, arrowhead={head}, arrowtail={tail}, label=\"{b}\"];",
            bond.from, bond.to
        );
    }
    // Information bonds (signals) as dashed arrows.
    for (e, el) in g.elements.iter().enumerate() {
        for sig in el.kind.signal_list() {
            let src = match sig {
                Signal::Effort(b) | Signal::Flow(b) => Some(g.bonds[b].to),
                Signal::State(x) | Signal::Block(x) | Signal::Output(x, _) => Some(x),
                _ => None,
            };
            if let Some(src) = src {
                let _ = writeln!(
                    s,
                    "  n{src} -> n{e} [style=dashed, arrowhead=normal, color=gray40];"
                );
            }
        }
    }
    s.push_str("}\n");
    s
}
