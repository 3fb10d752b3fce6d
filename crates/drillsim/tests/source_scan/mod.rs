//! Reads a crate's sources for the layer tests (`tests/layers.rs` here and in
//! drillsim-cli; docs/architecture.md): which top-level modules each file names through
//! `crate::` paths, and which sibling files it names through `super::` paths. Comments and
//! the insides of string and char literals are blanked first, so a doc link or a message
//! naming a module is no dependency. std only.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every `.rs` file under `dir`, sorted.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = vec![];
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot read '{}': {e}", dir.display()))
        .map(|e| e.expect("a directory entry").path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            out.extend(rust_files(&p));
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
    out
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// The source with comments (line, block, doc) and the contents of string, raw string and
/// char literals replaced by spaces; newlines are kept, so line numbers stay.
pub fn code_only(src: &str) -> String {
    let b: Vec<char> = src.chars().collect();
    let blank = |c: char| if c == '\n' { '\n' } else { ' ' };
    let mut out = String::with_capacity(src.len());
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        let next = b.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < b.len() && b[i] != '\n' {
                out.push(' ');
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            let mut depth = 0;
            while i < b.len() {
                if b[i] == '/' && b.get(i + 1) == Some(&'*') {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if b[i] == '*' && b.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    out.push(blank(b[i]));
                    i += 1;
                }
            }
        } else if c == '"' {
            out.push('"');
            i += 1;
            while i < b.len() && b[i] != '"' {
                if b[i] == '\\' && i + 1 < b.len() {
                    out.push(' ');
                    i += 1;
                }
                out.push(blank(b[i]));
                i += 1;
            }
            out.push('"');
            i += 1;
        } else if c == '\'' {
            // A char literal ('x', '\n', '\u{..}', '"') or a lifetime ('a).
            let end = if next == Some('\\') {
                (i + 3..b.len()).find(|&j| b[j] == '\'')
            } else if b.get(i + 2) == Some(&'\'') {
                Some(i + 2)
            } else {
                None
            };
            match end {
                Some(e) => {
                    out.push('\'');
                    out.extend(std::iter::repeat_n(' ', e - i - 1));
                    out.push('\'');
                    i = e + 1;
                }
                None => {
                    out.push('\'');
                    i += 1;
                }
            }
        } else if is_ident(c) {
            let start = i;
            while i < b.len() && is_ident(b[i]) {
                i += 1;
            }
            let word: String = b[start..i].iter().collect();
            out.push_str(&word);
            // A raw string: r"…", r#"…"#, br"…" (r#ident is a raw identifier).
            let hashes = b[i..].iter().take_while(|&&h| h == '#').count();
            if (word == "r" || word == "br") && b.get(i + hashes) == Some(&'"') {
                let close: String = std::iter::once('"')
                    .chain(std::iter::repeat_n('#', hashes))
                    .collect();
                let body_start = i + hashes + 1;
                let rest: String = b[body_start..].iter().collect();
                let len = rest
                    .find(&close)
                    .map_or(rest.len(), |k| rest[..k].chars().count());
                out.extend(std::iter::repeat_n(' ', hashes));
                out.push('"');
                out.extend(b[body_start..body_start + len].iter().map(|&c| blank(c)));
                out.push_str(&close);
                i = (body_start + len + close.chars().count()).min(b.len());
            }
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

#[derive(Clone, Debug, PartialEq)]
enum Token {
    Ident(String),
    Colons,
    Open,
    Close,
    Comma,
    Other,
}

fn tokens(code: &str) -> Vec<(usize, Token)> {
    let b: Vec<char> = code.chars().collect();
    let mut out = vec![];
    let (mut i, mut line) = (0, 1);
    while i < b.len() {
        let c = b[i];
        if c == '\n' {
            line += 1;
            i += 1;
        } else if c.is_whitespace() {
            i += 1;
        } else if is_ident(c) {
            let start = i;
            while i < b.len() && is_ident(b[i]) {
                i += 1;
            }
            out.push((line, Token::Ident(b[start..i].iter().collect())));
        } else if c == ':' && b.get(i + 1) == Some(&':') {
            out.push((line, Token::Colons));
            i += 2;
        } else {
            out.push((
                line,
                match c {
                    '{' => Token::Open,
                    '}' => Token::Close,
                    ',' => Token::Comma,
                    _ => Token::Other,
                },
            ));
            i += 1;
        }
    }
    out
}

/// Reads `a::b::{c, d::{e, f}}` from `t[*k]` on, appending each full path to `out`.
fn read_path(t: &[(usize, Token)], k: &mut usize, prefix: Vec<String>, out: &mut Vec<Vec<String>>) {
    let mut path = prefix;
    loop {
        match t.get(*k).map(|x| &x.1) {
            Some(Token::Ident(w)) => {
                path.push(w.clone());
                *k += 1;
            }
            Some(Token::Open) => {
                *k += 1;
                loop {
                    read_path(t, k, path.clone(), out);
                    // Skip `as name`, `*` and the like up to the item's end.
                    while !matches!(
                        t.get(*k).map(|x| &x.1),
                        None | Some(Token::Comma | Token::Close)
                    ) {
                        *k += 1;
                    }
                    match t.get(*k).map(|x| &x.1) {
                        Some(Token::Comma) => *k += 1,
                        _ => {
                            *k += 1;
                            return;
                        }
                    }
                    if matches!(t.get(*k).map(|x| &x.1), Some(Token::Close)) {
                        *k += 1;
                        return;
                    }
                }
            }
            _ => break,
        }
        if matches!(t.get(*k).map(|x| &x.1), Some(Token::Colons)) {
            *k += 1;
        } else {
            break;
        }
    }
    out.push(path);
}

/// Every path of the code that starts at `crate::` or `super::`, with its line: in `use`
/// lines (groups expanded) and inline (`crate::sim::run(…)`).
pub fn paths(code: &str) -> Vec<(usize, Vec<String>)> {
    let t = tokens(code);
    let mut out = vec![];
    let mut k = 0;
    while k < t.len() {
        let starts = matches!(&t[k].1, Token::Ident(w) if w == "crate" || w == "super")
            && (k == 0 || t[k - 1].1 != Token::Colons)
            && t.get(k + 1).map(|x| &x.1) == Some(&Token::Colons);
        if starts {
            let line = t[k].0;
            let mut found = vec![];
            read_path(&t, &mut k, vec![], &mut found);
            out.extend(found.into_iter().map(|p| (line, p)));
        } else {
            k += 1;
        }
    }
    out
}

/// A cycle of `graph`, if it has one, as its nodes in order.
fn cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        match state.get(n) {
            Some(2) => return None,
            Some(1) => {
                let at = stack.iter().position(|s| s == n).expect("on the stack");
                let mut c = stack[at..].to_vec();
                c.push(n.to_string());
                return Some(c);
            }
            _ => {}
        }
        state.insert(n.to_string(), 1);
        stack.push(n.to_string());
        for m in g.get(n).into_iter().flatten() {
            if let Some(c) = visit(m, g, state, stack) {
                return Some(c);
            }
        }
        stack.pop();
        state.insert(n.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    graph
        .keys()
        .find_map(|n| visit(n, graph, &mut state, &mut vec![]))
}

/// Each place under `src` (as "file:line", the path relative to `src`) whose code, comments
/// and literals blanked, contains `needle`, except in the files `allowed` (relative paths).
#[allow(dead_code)] // the library's layer test uses it, the CLI's does not
pub fn occurrences(src: &Path, needle: &str, allowed: &[&str]) -> Vec<String> {
    let mut out = vec![];
    for f in rust_files(src) {
        let rel = f.strip_prefix(src).expect("under src");
        if allowed.iter().any(|a| rel == Path::new(a)) {
            continue;
        }
        let text = std::fs::read_to_string(&f).expect("a source file");
        for (k, line) in code_only(&text).lines().enumerate() {
            if line.contains(needle) {
                out.push(format!("{}:{}", rel.display(), k + 1));
            }
        }
    }
    out
}

/// What the sources under `src` break of `layers` (lowest first): a file of module A that
/// names module B through `crate::B` needs B's layer ≤ A's; no cycle among the top-level
/// modules, nor among the files of one folder (through `super::x` and `crate::a::x`);
/// every module is in the table and every name of the table is a module. The crate root
/// (`lib.rs` or `main.rs`, and `crate::item` for an item of the root) is named by its file
/// stem, `lib` or `main`. Returns the problems, one a line, each with its file and line.
pub fn check(src: &Path, layers: &[&[&str]]) -> Vec<String> {
    let files = rust_files(src);
    let rel = |f: &Path| f.strip_prefix(src).expect("under src").to_path_buf();
    let stem = |p: &Path| {
        p.file_stem()
            .expect("a file name")
            .to_string_lossy()
            .into_owned()
    };
    let top = |r: &Path| {
        let first = r.components().next().expect("a path");
        stem(Path::new(first.as_os_str()))
    };
    let root = files
        .iter()
        .map(|f| rel(f))
        .find(|r| {
            r.components().count() == 1 && ["lib.rs", "main.rs"].contains(&r.to_str().unwrap_or(""))
        })
        .map(|r| stem(&r))
        .unwrap_or_else(|| "lib".into());
    let modules: BTreeSet<String> = files.iter().map(|f| top(&rel(f))).collect();
    let layer_of = |m: &str| layers.iter().position(|l| l.contains(&m));
    let mut problems = vec![];
    for m in &modules {
        if layer_of(m).is_none() {
            problems.push(format!("module `{m}` is not in the layer table"));
        }
    }
    for name in layers.iter().flat_map(|l| l.iter()) {
        if !modules.contains(*name) {
            problems.push(format!(
                "the layer table names `{name}`, which is no module here"
            ));
        }
    }
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut siblings: BTreeMap<PathBuf, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    for f in &files {
        let r = rel(f);
        let module = top(&r);
        let dir = r.parent().expect("a folder").to_path_buf();
        let me = stem(&r);
        let is_sibling = |x: &str| {
            x != me
                && x != "mod"
                && (src.join(&dir).join(format!("{x}.rs")).is_file()
                    || src.join(&dir).join(x).join("mod.rs").is_file())
        };
        let text = std::fs::read_to_string(f).expect("a source file");
        for (line, p) in paths(&code_only(&text)) {
            let at = format!("{}:{line}", r.display());
            let Some(second) = p.get(1) else { continue };
            if p[0] == "crate" {
                let target = if modules.contains(second) && *second != root {
                    second.clone()
                } else {
                    root.clone()
                };
                if target != module {
                    graph
                        .entry(module.clone())
                        .or_default()
                        .insert(target.clone());
                    if let (Some(a), Some(b)) = (layer_of(&module), layer_of(&target)) {
                        if b > a {
                            problems.push(format!(
                                "{at}: `{module}` (layer {a}) uses `crate::{}` (layer {b}, above)",
                                p[1..].join("::")
                            ));
                        }
                    }
                }
            }
            // A sibling file: `super::x` from a file other than mod.rs, or `crate::dir::x`.
            let sib = if p[0] == "super" && me != "mod" {
                Some(second)
            } else if p[0] == "crate" && dir.components().count() > 0 {
                let d: Vec<String> = dir
                    .iter()
                    .map(|c| c.to_string_lossy().into_owned())
                    .collect();
                (p.len() > d.len() + 1 && p[1..=d.len()] == d[..]).then(|| &p[d.len() + 1])
            } else {
                None
            };
            if let Some(x) = sib.filter(|x| is_sibling(x)) {
                siblings
                    .entry(dir.clone())
                    .or_default()
                    .entry(me.clone())
                    .or_default()
                    .insert(x.clone());
            }
        }
    }
    if let Some(c) = cycle(&graph) {
        problems.push(format!(
            "the modules use each other in a circle: {}",
            c.join(" → ")
        ));
    }
    for (dir, g) in &siblings {
        if let Some(c) = cycle(g) {
            problems.push(format!(
                "the files of {}/ use each other in a circle: {}",
                dir.display(),
                c.join(" → ")
            ));
        }
    }
    problems
}

/// The layer table of docs/architecture.md under the heading `heading`: its rows
/// `| N | `a`, `b` | … |`, the names in backticks of the second column, lowest layer first.
pub fn doc_table(doc: &str, heading: &str) -> Vec<Vec<String>> {
    let section = doc
        .split_once(heading)
        .unwrap_or_else(|| panic!("docs/architecture.md has no heading '{heading}'"))
        .1;
    let mut rows = vec![];
    for line in section.lines().skip(1) {
        if line.starts_with('#') {
            break;
        }
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        if cells.len() < 3 || cells[1].parse::<usize>().is_err() {
            continue;
        }
        assert_eq!(
            cells[1].parse::<usize>().ok(),
            Some(rows.len()),
            "the layers of '{heading}' are numbered 0, 1, 2, … in order"
        );
        rows.push(
            cells[2]
                .split('`')
                .skip(1)
                .step_by(2)
                .map(String::from)
                .collect(),
        );
    }
    rows
}

/// `layers` as owned strings, to compare with [`doc_table`].
pub fn owned(layers: &[&[&str]]) -> Vec<Vec<String>> {
    layers
        .iter()
        .map(|l| l.iter().map(|s| s.to_string()).collect())
        .collect()
}
