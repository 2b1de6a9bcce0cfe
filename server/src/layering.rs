//! Checks that imports run one way: every module uses only modules on lower lines of the layer list
//! in the crate's doc comment (`lib.rs`), so the modules have no import cycle. It reads the sources:
//! every `crate::`, `super::` and `self::` path outside `#[cfg(test)]` code, `use` trees with braces
//! included, is resolved to the longest listed module it names.

use std::collections::BTreeMap;
use std::path::Path;

/// The layer list: one line per layer, top first; a line's modules are separated by one space and
/// end at the first double space (the description).
fn layers(lib: &str) -> Vec<Vec<String>> {
    let doc: Vec<&str> = lib
        .lines()
        .filter_map(|l| l.strip_prefix("//!"))
        .map(|l| l.strip_prefix(' ').unwrap_or(l))
        .collect();
    let start = doc
        .iter()
        .position(|l| l.trim() == "# Layers")
        .and_then(|at| {
            doc[at..]
                .iter()
                .position(|l| l.trim() == "```text")
                .map(|p| at + p + 1)
        })
        .expect("lib.rs has a `# Layers` section with a ```text block");
    doc[start..]
        .iter()
        .take_while(|l| l.trim() != "```")
        .map(|l| {
            let names = l.split("  ").next().unwrap_or_default();
            names.split(' ').map(str::to_owned).collect()
        })
        .collect()
}

/// A module path from a file under `src/`: `a/b.rs` is `a::b`, `a/mod.rs` is `a`.
fn module_of(relative: &Path) -> String {
    let mut parts: Vec<String> = relative
        .with_extension("")
        .iter()
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    parts.join("::")
}

/// The code of a file without its tests (by this crate's custom, at the end) and comments.
fn code(text: &str) -> String {
    text.lines()
        .take_while(|l| l.trim() != "#[cfg(test)]")
        .map(|l| l.find("//").map_or(l, |at| &l[..at]))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Reads the paths of a `use` tree or an inline path, after its `crate::` (or `super::`...).
struct Paths<'a> {
    text: &'a [u8],
    at: usize,
}

impl Paths<'_> {
    fn skip_space(&mut self) {
        while self.at < self.text.len() && self.text[self.at].is_ascii_whitespace() {
            self.at += 1;
        }
    }

    fn eat(&mut self, token: &str) -> bool {
        let found = self.text[self.at..].starts_with(token.as_bytes());
        if found {
            self.at += token.len();
        }
        found
    }

    fn ident(&mut self) -> Option<String> {
        let start = self.at;
        while self.at < self.text.len()
            && (self.text[self.at].is_ascii_alphanumeric() || self.text[self.at] == b'_')
        {
            self.at += 1;
        }
        (self.at > start).then(|| String::from_utf8_lossy(&self.text[start..self.at]).into_owned())
    }

    fn tree(&mut self, prefix: &str, out: &mut Vec<String>) {
        self.skip_space();
        if self.eat("{") {
            loop {
                self.skip_space();
                if self.eat("}") {
                    return;
                }
                self.tree(prefix, out);
                self.skip_space();
                if !self.eat(",") {
                    self.skip_space();
                    self.eat("}");
                    return;
                }
            }
        }
        if self.eat("*") {
            out.push(prefix.to_owned());
            return;
        }
        let Some(ident) = self.ident() else {
            out.push(prefix.to_owned());
            return;
        };
        let path = match (ident.as_str(), prefix) {
            ("self", _) => prefix.to_owned(),
            (_, "") => ident,
            _ => format!("{prefix}::{ident}"),
        };
        if self.eat("::") {
            self.tree(&path, out);
            return;
        }
        // `x as y` inside a use tree.
        let before = self.at;
        self.skip_space();
        if self.eat("as ") {
            self.skip_space();
            let _ = self.ident();
        } else {
            self.at = before;
        }
        out.push(path);
    }
}

/// Every module path `code` of module `module` names. Outside inline modules (tests, which `code`
/// leaves out) `self` is the file's module and `super` its parent, in `a/mod.rs` and `a/b.rs` alike.
fn named(module: &str, code: &str) -> Vec<String> {
    let own = module.to_owned();
    let up = module
        .rsplit_once("::")
        .map_or(String::new(), |(parent, _)| parent.to_owned());
    let mut out = Vec::new();
    for (keyword, prefix) in [("crate::", String::new()), ("super::", up), ("self::", own)] {
        let mut from = 0;
        while let Some(found) = code[from..].find(keyword) {
            let at = from + found;
            from = at + keyword.len();
            let preceded_by_ident = code[..at]
                .chars()
                .next_back()
                .is_some_and(|c| c.is_alphanumeric() || c == '_');
            if preceded_by_ident {
                continue;
            }
            let mut paths = Paths {
                text: code.as_bytes(),
                at: from,
            };
            paths.tree(&prefix, &mut out);
        }
    }
    out
}

/// What breaks the layering: imports up or sideways, and modules missing from the list.
fn violations(layers: &[Vec<String>], files: &[(String, String)]) -> Vec<String> {
    let rank: BTreeMap<&str, usize> = layers
        .iter()
        .enumerate()
        .flat_map(|(i, line)| line.iter().map(move |m| (m.as_str(), i)))
        .collect();
    let listed = |path: &str| -> Option<&str> {
        let segments: Vec<&str> = path.split("::").collect();
        (1..=segments.len())
            .rev()
            .map(|n| segments[..n].join("::"))
            .find_map(|candidate| rank.get_key_value(candidate.as_str()).map(|(k, _)| *k))
    };
    let mut problems = Vec::new();
    for (module, text) in files {
        let names = named(module, &code(text));
        let Some(&own) = rank.get(module.as_str()) else {
            if !names.is_empty() {
                problems.push(format!(
                    "{module} imports crate modules but is not in the layer list"
                ));
            }
            continue;
        };
        for path in names {
            let Some(target) = listed(&path) else {
                problems.push(format!("{module} uses crate::{path}, which is in no layer"));
                continue;
            };
            if target == module {
                continue;
            }
            let theirs = rank[target];
            if theirs <= own {
                let how = if theirs == own { "beside" } else { "above" };
                problems.push(format!(
                    "{module} uses {target}, which is {how} it in the layer list"
                ));
            }
        }
    }
    problems
}

fn sources(dir: &Path, root: &Path, out: &mut Vec<(String, String)>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .expect("read src")
        .map(|e| e.expect("entry").path())
        .collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            sources(&path, root, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            let relative = path.strip_prefix(root).expect("under src");
            out.push((
                module_of(relative),
                std::fs::read_to_string(&path).expect("read source"),
            ));
        }
    }
}

#[test]
fn imports_run_one_way() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let lib = std::fs::read_to_string(src.join("lib.rs")).expect("lib.rs");
    let layers = layers(&lib);
    let mut files = Vec::new();
    sources(&src, &src, &mut files);
    // The binary and its tools sit above the library; this module is a test, and so is a module's
    // `tests.rs` (like the inline tests `code` leaves out, it may reach any layer).
    files.retain(|(m, _)| {
        !["lib", "main", "layering"].contains(&m.as_str())
            && m != "tools"
            && !m.starts_with("tools::")
            && !m.ends_with("::tests")
    });
    let mut problems = violations(&layers, &files);
    let modules: Vec<&str> = files
        .iter()
        .map(|(m, _)| m.as_str())
        .filter(|m| !["http"].contains(m))
        .collect();
    let listed: Vec<&str> = layers.iter().flatten().map(String::as_str).collect();
    for m in &modules {
        if !listed.contains(m) {
            problems.push(format!("{m} is not in the layer list of lib.rs"));
        }
    }
    for m in &listed {
        if !modules.contains(m) {
            problems.push(format!("the layer list names {m}, which has no file"));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert!(layers.len() > 10, "{layers:?}");
}

#[test]
fn the_check_sees_cycles_and_unlisted_modules() {
    let layers = vec![
        vec!["top".to_owned()],
        vec!["a".to_owned(), "b".to_owned()],
        vec!["low".to_owned()],
    ];
    let file = |m: &str, text: &str| (m.to_owned(), text.to_owned());
    assert!(
        violations(
            &layers,
            &[
                file("top", "use crate::{a::X, b};\nfn f() { crate::low::g() }"),
                file("a", "use crate::low::{self, Y as Z};"),
                file(
                    "low",
                    "// use crate::top;\nfn f() {}\n#[cfg(test)]\nuse crate::top;"
                ),
            ]
        )
        .is_empty(),
        "downward imports, comments and tests pass"
    );
    let found = violations(
        &layers,
        &[
            file("low", "use crate::{top::T};"),
            file("a", "fn f() { crate::b::g(); }"),
            file("b", "use crate::nowhere::N;"),
            file("stray", "use crate::low;"),
        ],
    );
    assert_eq!(found.len(), 4, "{found:#?}");
    assert!(
        found[0].contains("low uses top, which is above"),
        "{found:#?}"
    );
    assert!(found[1].contains("a uses b, which is beside"), "{found:#?}");
    assert!(found[2].contains("in no layer"), "{found:#?}");
    assert!(found[3].contains("stray"), "{found:#?}");
}
