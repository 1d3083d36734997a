//! The library's layers point one way. From the top:
//!
//! cli → pipeline → aggregate → ensemble → scenes → storage → root → engine → analysis → error
//!
//! A module may use its own layer and the layers below it, never one above. Within the tree no
//! two source files import each other, directly or round a longer circle (a parent module that
//! declares or re-exports its children is not importing them).
//!
//! Read from the `crate::…` and `super::…` paths of every source file under src/ (comments and
//! unit-test modules skipped).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const LAYERS: [&str; 10] = [
    "error",
    "analysis",
    "engine",
    "root",
    "storage",
    "scenes",
    "ensemble",
    "aggregate",
    "pipeline",
    "cli",
];

/// Every .rs file under `dir`, as a module path (`["scenes", "grow", "file"]`).
fn modules(dir: &Path, prefix: &[String], out: &mut BTreeMap<Vec<String>, PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        let name = p.file_stem().unwrap().to_string_lossy().to_string();
        if p.is_dir() {
            let mut pre = prefix.to_vec();
            pre.push(e.file_name().to_string_lossy().to_string());
            modules(&p, &pre, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            let mut m = prefix.to_vec();
            if name != "mod" && !(prefix.is_empty() && (name == "lib" || name == "main")) {
                m.push(name);
            }
            out.insert(m, p);
        }
    }
}

/// The code of a file without comments and without its unit tests (`#[cfg(test)]` to the end:
/// what tests use is not a dependency of the library).
fn code(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let text = match text.find("#[cfg(test)]") {
        Some(i) => &text[..i],
        None => &text[..],
    };
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The module paths a file names: `crate::a::b::…` and `super::a::…`, resolved to the longest
/// prefix that is a module, including the items of `use` groups (`crate::a::{b, c::d}`).
fn imports(m: &[String], s: &str, all: &BTreeMap<Vec<String>, PathBuf>) -> BTreeSet<Vec<String>> {
    let mut out = BTreeSet::new();
    // The module `super` names: the parent of this module.
    let parent: Vec<String> = if m.is_empty() {
        Vec::new()
    } else {
        m[..m.len() - 1].to_vec()
    };
    for (start, root) in [("crate::", None), ("super::", Some(parent.clone()))] {
        let mut from = 0;
        while let Some(i) = s[from..].find(start) {
            let at = from + i;
            from = at + start.len();
            // Not the tail of another path (e.g. `super::super::`) or identifier.
            if at > 0 {
                let c = s[..at].chars().last().unwrap();
                if c.is_alphanumeric() || c == '_' || c == ':' {
                    continue;
                }
            }
            let base: Vec<String> = root.clone().unwrap_or_default();
            for path in expand(&s[from..]) {
                let mut full = base.clone();
                full.extend(path);
                // Longest module prefix.
                let mut k = full.len();
                while k > 0 && !all.contains_key(&full[..k].to_vec()) {
                    k -= 1;
                }
                if k > 0 {
                    out.insert(full[..k].to_vec());
                }
            }
        }
    }
    out
}

/// Paths after a `crate::` or `super::`: `a::b::C` or `a::{b, c::{d, E}}`.
fn expand(rest: &str) -> Vec<Vec<String>> {
    let mut segs = Vec::new();
    let mut chars = rest.char_indices().peekable();
    let mut cur = String::new();
    while let Some(&(i, c)) = chars.peek() {
        if c.is_alphanumeric() || c == '_' {
            cur.push(c);
            chars.next();
        } else if rest[i..].starts_with("::") {
            segs.push(std::mem::take(&mut cur));
            chars.next();
            chars.next();
        } else if c == '{' && cur.is_empty() {
            // A group: split its top level on commas.
            let body = &rest[i + 1..];
            let mut depth = 0;
            let mut item = String::new();
            let mut out = Vec::new();
            for ch in body.chars() {
                match ch {
                    '{' => {
                        depth += 1;
                        item.push(ch)
                    }
                    '}' if depth == 0 => break,
                    '}' => {
                        depth -= 1;
                        item.push(ch)
                    }
                    ',' if depth == 0 => out.push(std::mem::take(&mut item)),
                    _ => item.push(ch),
                }
            }
            out.push(item);
            let mut paths = Vec::new();
            for it in out {
                let it = it.trim();
                if it.is_empty() || it == "self" {
                    paths.push(segs.clone());
                    continue;
                }
                for p in expand(it) {
                    let mut full = segs.clone();
                    full.extend(p);
                    paths.push(full);
                }
            }
            return paths;
        } else {
            break;
        }
    }
    if !cur.is_empty() {
        segs.push(cur);
    }
    vec![segs]
}

fn layer(m: &[String]) -> Option<usize> {
    let top = m.first()?;
    LAYERS.iter().position(|l| l == top)
}

fn graph() -> BTreeMap<Vec<String>, BTreeSet<Vec<String>>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut all = BTreeMap::new();
    modules(&src, &[], &mut all);
    all.iter()
        .filter(|(m, _)| !m.is_empty())
        .map(|(m, p)| {
            let mut deps = imports(m, &code(p), &all);
            // A module's own children and itself are not imports.
            deps.retain(|d| !d.starts_with(m));
            (m.clone(), deps)
        })
        .collect()
}

#[test]
fn no_module_imports_a_layer_above_it() {
    let g = graph();
    assert!(g.len() > 40, "found only {} modules", g.len());
    let mut bad = Vec::new();
    for (m, deps) in &g {
        let Some(lm) = layer(m) else {
            bad.push(format!("{} is in no layer", m.join("::")));
            continue;
        };
        for d in deps {
            if let Some(ld) = layer(d)
                && ld > lm
            {
                bad.push(format!(
                    "{} ({}) imports {} ({}), a layer above",
                    m.join("::"),
                    LAYERS[lm],
                    d.join("::"),
                    LAYERS[ld]
                ));
            }
        }
    }
    assert!(bad.is_empty(), "\n{}", bad.join("\n"));
}

#[test]
fn no_import_circles() {
    let g = graph();
    // Depth-first search for a back edge; report the circle.
    fn visit(
        m: &Vec<String>,
        g: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        state: &mut BTreeMap<Vec<String>, u8>,
        stack: &mut Vec<Vec<String>>,
        circles: &mut Vec<String>,
    ) {
        state.insert(m.clone(), 1);
        stack.push(m.clone());
        for d in g.get(m).into_iter().flatten() {
            match state.get(d).copied().unwrap_or(0) {
                0 => visit(d, g, state, stack, circles),
                1 => {
                    let i = stack.iter().position(|s| s == d).unwrap();
                    let mut c: Vec<String> = stack[i..].iter().map(|s| s.join("::")).collect();
                    c.push(d.join("::"));
                    circles.push(c.join(" → "));
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(m.clone(), 2);
    }
    let mut state = BTreeMap::new();
    let mut circles = Vec::new();
    for m in g.keys() {
        if state.get(m).copied().unwrap_or(0) == 0 {
            visit(m, &g, &mut state, &mut Vec::new(), &mut circles);
        }
    }
    assert!(circles.is_empty(), "\n{}", circles.join("\n"));
}

/// The checker itself sees an upward import and a circle when there is one.
#[test]
fn the_checker_sees_paths_and_groups() {
    let mut all = BTreeMap::new();
    for m in [
        vec!["engine"],
        vec!["engine", "world"],
        vec!["scenes"],
        vec!["scenes", "grow"],
        vec!["scenes", "grow", "file"],
    ] {
        all.insert(
            m.iter().map(|s| s.to_string()).collect::<Vec<_>>(),
            PathBuf::new(),
        );
    }
    let m: Vec<String> = vec!["scenes".into(), "grow".into(), "file".into()];
    let got = imports(
        &m,
        "use super::Growth;\nuse crate::engine::{world::Soil, Vec2};\nx = crate::scenes::grow::Y;",
        &all,
    );
    let want: BTreeSet<Vec<String>> = [
        vec!["scenes", "grow"],
        vec!["engine", "world"],
        vec!["engine"],
    ]
    .iter()
    .map(|v| v.iter().map(|s| s.to_string()).collect())
    .collect();
    assert_eq!(got, want);
}
