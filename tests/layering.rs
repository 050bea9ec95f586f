//! The layout's rules, read from the source tree (docs/architecture.md,
//! "What lives where"):
//!
//! - layers, lowest first: `engine` and `laws` → `scene` → `systems` →
//!   `tools` → `cli` (`main.rs` and `lib.rs` on top); a file names only its
//!   own layer and lower ones. `io` and `analysis` are libraries every layer
//!   uses; they themselves may name the core (engine, laws, scene) but no
//!   system, tool or the command line;
//! - the edges that still point up are listed in [`EXCEPTIONS`], each with
//!   its reason; a new one fails, and so does a listed one that is gone;
//! - no source file is over [`MAX_LINES`] lines, tests apart.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Longest a source file may be, counting the lines before its first
/// `#[cfg(test)]` (a unit-test module at the end is tests, not source).
const MAX_LINES: usize = 800;

/// (file, layer it names, why) for every upward edge the tree still has.
const EXCEPTIONS: &[(&str, &str, &str)] = &[
    (
        "src/scene/schema.rs",
        "systems",
        "data, not code: the schema embeds the registry's Effect enum, so a plug-in's parameters are scene syntax",
    ),
    (
        "src/engine/sim.rs",
        "scene",
        "the simulation keeps the Loaded scene it runs (and spawns BuiltParticles); the scene's resolved types are the engine's input",
    ),
    (
        "src/engine/checkpoint.rs",
        "scene",
        "a checkpoint carries the scene's text and re-loads it on restart to rebuild the same simulation",
    ),
    (
        "src/engine/testkit.rs",
        "scene",
        "unit-test fixtures build particles and materials the way a scene does",
    ),
    (
        "src/laws/materials.rs",
        "scene",
        "a mixing error names the material by its scene path (ron_cst::display_path), so the loader can locate it",
    ),
];

/// The layer a module belongs to, and its rank (higher is above).
fn rank(layer: &str) -> Option<u32> {
    Some(match layer {
        "engine" | "laws" => 0,
        "scene" => 1,
        "systems" => 2,
        "tools" => 4,
        "cli" => 5,
        "root" => 6,
        _ => return None,
    })
}

/// Whether `from` may name `to` by the rules alone.
fn allowed(from: &str, to: &str) -> bool {
    let shared = |l: &str| l == "io" || l == "analysis";
    if shared(to) || from == to {
        return true;
    }
    // io and analysis sit just above the core: they read its types.
    let from = if shared(from) { "scene" } else { from };
    match (rank(from), rank(to)) {
        (Some(f), Some(t)) => t <= f,
        _ => true,
    }
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// Every source file, as a path relative to the crate root with `/`.
fn sources() -> Vec<String> {
    let mut files = Vec::new();
    rust_files(&root().join("src"), &mut files);
    rust_files(&root().join("systems"), &mut files);
    files
        .iter()
        .map(|p| {
            let rel = p.strip_prefix(root()).unwrap();
            rel.components()
                .map(|c| c.as_os_str().to_str().unwrap())
                .collect::<Vec<_>>()
                .join("/")
        })
        .collect()
}

/// The module path of a file: `src/engine/sim.rs` → `[engine, sim]`,
/// `systems/mod.rs` → `[systems]`, `src/lib.rs` → `[]`.
fn module_of(rel: &str) -> Vec<String> {
    let mut parts: Vec<String> = rel.split('/').map(str::to_owned).collect();
    if parts[0] == "src" {
        parts.remove(0);
    }
    let last = parts.pop().unwrap();
    let stem = last.trim_end_matches(".rs");
    if !matches!(stem, "mod" | "lib" | "main") {
        parts.push(stem.to_owned());
    }
    parts
}

fn layer_of(rel: &str) -> String {
    module_of(rel)
        .first()
        .cloned()
        .unwrap_or_else(|| "root".into())
}

/// The code of a file with comments, strings and char literals blanked, so
/// a doc comment or an error message that mentions `crate::tools` is not an
/// import.
fn code_only(text: &str) -> String {
    let b: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        let next = b.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < b.len() && b[i] != '\n' {
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            let mut depth = 0;
            while i < b.len() {
                if b[i] == '/' && b.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if b[i] == '*' && b.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
            out.push(' ');
        } else if c == 'r' && (next == Some('"') || next == Some('#')) && !ident_before(&b, i) {
            // Raw string: r"…", r#"…"#.
            let mut j = i + 1;
            let mut hashes = 0;
            while b.get(j) == Some(&'#') {
                hashes += 1;
                j += 1;
            }
            if b.get(j) != Some(&'"') {
                out.push(c);
                i += 1;
                continue;
            }
            j += 1;
            loop {
                if j >= b.len() {
                    break;
                }
                if b[j] == '"' && (0..hashes).all(|k| b.get(j + 1 + k) == Some(&'#')) {
                    j += 1 + hashes;
                    break;
                }
                j += 1;
            }
            out.push_str("\"\"");
            i = j;
        } else if c == '"' {
            i += 1;
            while i < b.len() && b[i] != '"' {
                i += if b[i] == '\\' { 2 } else { 1 };
            }
            i += 1;
            out.push_str("\"\"");
        } else if c == '\'' {
            // A char literal ('x', '\n', '\'', '\u{..}') or a lifetime ('a).
            if next == Some('\\') {
                let mut j = i + 2;
                while j < b.len() && b[j] != '\'' {
                    j += 1;
                }
                i = j + 1;
                out.push_str("' '");
            } else if b.get(i + 2) == Some(&'\'') {
                i += 3;
                out.push_str("' '");
            } else {
                out.push(c);
                i += 1;
            }
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

fn ident_before(b: &[char], i: usize) -> bool {
    i > 0 && (b[i - 1].is_alphanumeric() || b[i - 1] == '_')
}

fn byte_ident_before(s: &str, k: usize) -> bool {
    k > 0 && {
        let c = s.as_bytes()[k - 1];
        c.is_ascii_alphanumeric() || c == b'_'
    }
}

fn ident_at(s: &str) -> &str {
    let end = s
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(s.len());
    &s[..end]
}

/// The crate's top-level modules a file names: `crate::x`, the names in
/// `crate::{x, y::z}`, and `super::…` paths that climb to the crate root.
fn named_modules(rel: &str, code: &str) -> BTreeSet<String> {
    let mut named = BTreeSet::new();
    let mut rest = code;
    while let Some(k) = rest.find("crate::") {
        let ok = !byte_ident_before(rest, k);
        let after = rest[k + "crate::".len()..].trim_start();
        if ok {
            if let Some(group) = after.strip_prefix('{') {
                // Top-level names in the group: after `{` and after each
                // depth-1 comma.
                let mut depth = 1;
                let mut expect = true;
                for (j, ch) in group.char_indices() {
                    match ch {
                        '{' => depth += 1,
                        '}' => {
                            depth -= 1;
                            if depth == 0 {
                                break;
                            }
                        }
                        ',' if depth == 1 => expect = true,
                        c if expect && (c.is_alphanumeric() || c == '_') => {
                            named.insert(ident_at(&group[j..]).to_owned());
                            expect = false;
                        }
                        c if !c.is_whitespace() => expect = false,
                        _ => {}
                    }
                }
            } else {
                named.insert(ident_at(after).to_owned());
            }
        }
        rest = &rest[k + "crate::".len()..];
    }
    // `super::super::x` from a file nested deep enough to reach the root.
    let here = module_of(rel);
    let text = code;
    let mut i = 0;
    while let Some(k) = text[i..].find("super::") {
        let at = i + k;
        let mut ups = 0;
        let mut j = at;
        while text[j..].starts_with("super::") {
            ups += 1;
            j += "super::".len();
        }
        if !byte_ident_before(text, at) {
            // A file's own module is `here`; each `super` climbs one level.
            // (Inside an inline module this is one level too high, which can
            // only ever name the file's own layer more often.)
            if ups == here.len() {
                let name = ident_at(&text[j..]);
                if !name.is_empty() {
                    named.insert(name.to_owned());
                }
            }
        }
        i = j;
    }
    named
}

#[test]
fn no_layer_names_a_layer_above_it_beyond_the_listed_exceptions() {
    let mut found = Vec::new();
    for rel in sources() {
        let from = layer_of(&rel);
        let text = std::fs::read_to_string(root().join(&rel)).unwrap();
        for to in named_modules(&rel, &code_only(&text)) {
            if rank(&to).is_none() && to != "io" && to != "analysis" {
                continue;
            }
            if !allowed(&from, &to) {
                found.push((rel.clone(), to));
            }
        }
    }
    let listed: BTreeSet<(String, String)> = EXCEPTIONS
        .iter()
        .map(|(f, t, _)| (f.to_string(), t.to_string()))
        .collect();
    let found: BTreeSet<(String, String)> = found.into_iter().collect();
    let new: Vec<_> = found.difference(&listed).collect();
    let gone: Vec<_> = listed.difference(&found).collect();
    assert!(
        new.is_empty(),
        "files that name a layer above their own (move the code down, or list the edge in EXCEPTIONS with its reason): {new:?}"
    );
    assert!(
        gone.is_empty(),
        "EXCEPTIONS lists edges the tree no longer has; remove them: {gone:?}"
    );
}

#[test]
fn no_source_file_is_over_the_limit() {
    let mut long = Vec::new();
    for rel in sources() {
        if rel.ends_with("/tests.rs") || rel.contains("/tests/") {
            continue;
        }
        let text = std::fs::read_to_string(root().join(&rel)).unwrap();
        let n = text
            .lines()
            .take_while(|l| l.trim() != "#[cfg(test)]")
            .count();
        if n > MAX_LINES {
            long.push(format!("{rel}: {n} lines"));
        }
    }
    assert!(
        long.is_empty(),
        "over {MAX_LINES} lines before any #[cfg(test)] (split the file by job into a folder module): {long:?}"
    );
}

/// The scanner itself: what counts as naming a module, and what does not.
#[test]
fn the_scanner_sees_imports_and_ignores_comments_and_strings() {
    let code = code_only(
        "use crate::{engine::x, tools::y};\n\
         // crate::cli in a comment\n\
         /* crate::cli */ let s = \"crate::cli\"; let r = r#\"crate::cli\"#;\n\
         let c = '\"'; fn f<'a>(x: &'a str) { crate::systems::z(); }\n",
    );
    let named = named_modules("src/engine/a.rs", &code);
    assert_eq!(
        named.into_iter().collect::<Vec<_>>(),
        ["engine", "systems", "tools"]
    );
    let up = code_only("use super::super::super::tools::x; use super::super::y;");
    assert_eq!(
        named_modules("src/scene/build/a.rs", &up)
            .into_iter()
            .collect::<Vec<_>>(),
        ["tools"]
    );
    assert!(allowed("engine", "io"));
    assert!(allowed("io", "scene"));
    assert!(!allowed("io", "systems"));
    assert!(!allowed("engine", "systems"));
    assert!(!allowed("tools", "cli"));
    assert!(allowed("root", "cli"));
}
