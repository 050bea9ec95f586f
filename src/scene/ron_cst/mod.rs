//! A concrete syntax tree (CST) for RON scene files.
//!
//! serde and `ron` report a position only for syntax and type errors. sinter also checks
//! values after deserialising (`bodies[2].radius` must be positive, `run.dt` finite, ...),
//! and those errors must still point at `file:line:col`. `sinter run SCENE --set
//! path.to.field=VALUE` must rewrite one value in the scene text before serde sees it,
//! leaving every comment and every other byte alone. Both need the text as a tree whose
//! nodes remember their byte spans, which is what [`parse`] builds.
//!
//! The tree is deliberately *concrete*: it knows nothing about sinter's types, keeps numbers
//! as their literal text and never normalises the source, so that an edit is a splice into
//! the original string. Paths ([`parse_path`]) address nodes the way a user thinks about the
//! scene; newtype wrappers such as `Some(x)`, `Auto(x)` or `Time(x)` are looked through when
//! the path does not name them, so `run.dt.steps_per_collision` works whether `dt` is written
//! `Auto((steps_per_collision: 50))` or `Auto(steps_per_collision: 50)`. `Key` and `Field`
//! segments behave alike (both match struct fields and map keys), because
//! [`display_path`] spells either as `.name` when the name is an identifier.
//!
//! The parser follows `ron` 0.12's grammar, including number ranges (`1e-3..2e-3`),
//! byte literals and `#![type = "..."]` attributes, so that any scene `ron` reads parses
//! here too. It is a little more lenient in a few places where `ron` rejects a value rather
//! than its syntax (unknown extension names, `Some(1, 2)`, out-of-range integers); those
//! documents fail in serde anyway, with `ron`'s own position.
//!
//! The parser is `parser.rs`, paths `path.rs`, `--set` edits `edit.rs`; the identifier
//! and string-literal rules they share are in `lex.rs`.

mod edit;
mod lex;
mod parser;
mod path;

pub use edit::{dropped_fields, set_value, set_value_with};
pub use path::{PathError, display_path, locate, parse_path};

use edit::{Resolved, resolve};
use parser::parse_document;

use std::fmt;

/// Deeper documents are rejected: recursion stays bounded on hostile input, and no scene
/// comes anywhere near this.
const MAX_DEPTH: usize = 128;

/// Number literal type suffixes that `ron` accepts (`1u8`, `2.5f32`, `1_i64`).
const NUMBER_SUFFIXES: [&str; 12] = [
    "u8", "u16", "u32", "u64", "u128", "i8", "i16", "i32", "i64", "i128", "f32", "f64",
];

/// Byte range in the source, `end` exclusive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Span {
    pub start: usize,
    pub end: usize,
}

impl Span {
    fn point(at: usize) -> Span {
        Span { start: at, end: at }
    }
}

/// 1-based position; `col` counts chars, not bytes, so it matches what editors show.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LineCol {
    pub line: usize,
    pub col: usize,
}

impl fmt::Display for LineCol {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.line, self.col)
    }
}

/// One step of a path such as `bodies[0].radius` or `materials["glass beads"]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PathSeg {
    Field(String),
    Index(usize),
    Key(String),
}

#[derive(Debug, Clone)]
pub struct Node {
    pub span: Span,
    pub kind: NodeKind,
}

#[derive(Debug, Clone)]
pub enum NodeKind {
    /// `Name(a: 1, b: 2)` or `(a: 1)`.
    Struct {
        name: Option<String>,
        fields: Vec<Field>,
    },
    /// `Name(1, 2)`, `(1, 2)`, `Some(x)`, `Time(0.01)`, and the unit `()`.
    Tuple {
        name: Option<String>,
        items: Vec<Node>,
    },
    /// `[a, b]`.
    List(Vec<Node>),
    /// `{ "k": v, k2: v }`.
    Map(Vec<(Node, Node)>),
    /// Unescaped content of a string, raw string or byte string.
    Str(String),
    /// Literal text, e.g. `-2.5e-3`, `0x1F`, `1_000`, `inf`, `NaN`, and byte literals
    /// such as `b'a'`, which `ron` reads as integers.
    Number(String),
    Bool(bool),
    Char(char),
    /// A bare identifier: unit variant, `None`, unit struct.
    Ident(String),
    /// A number range, `ron` 0.12's `1..2`, `1..=2`, `1..`, `..2`, `..=2` or `..`. Paths
    /// reach the bounds as `.start` and `.end`, like the struct serde makes of it.
    Range {
        start: Option<Box<Node>>,
        end: Option<Box<Node>>,
        inclusive: bool,
    },
}

#[derive(Debug, Clone)]
pub struct Field {
    pub name: String,
    pub name_span: Span,
    pub value: Node,
}

#[derive(Debug, Clone, PartialEq)]
pub struct CstError {
    pub message: String,
    pub at: LineCol,
}

impl fmt::Display for CstError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.at, self.message)
    }
}

impl std::error::Error for CstError {}

/// Why `--set` could not be applied; the message says what exists where the path stopped.
#[derive(Debug, Clone, PartialEq)]
pub struct SetError {
    pub message: String,
}

impl fmt::Display for SetError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for SetError {}

/// Parses a whole RON document: optional `#![...]` attributes, then one value, with
/// comments allowed anywhere.
pub fn parse(src: &str) -> Result<Node, CstError> {
    parse_document(src, true)
}

/// Position of `byte` in `src`. Offsets past the end or inside a multi-byte char are
/// clamped rather than rejected, so callers can feed any span they hold.
pub fn line_col(src: &str, byte: usize) -> LineCol {
    let mut byte = byte.min(src.len());
    while !src.is_char_boundary(byte) {
        byte -= 1;
    }
    let before = &src[..byte];
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    LineCol {
        line: before.bytes().filter(|&b| b == b'\n').count() + 1,
        col: before[line_start..].chars().count() + 1,
    }
}

impl Node {
    /// Descends along `path`; see the module docs for how wrappers are looked through.
    pub fn find(&self, path: &[PathSeg]) -> Option<&Node> {
        match resolve(self, path) {
            Resolved::Found(node) => Some(node),
            Resolved::Missing { .. } => None,
        }
    }

    /// Field names for "valid fields are ..." hints. Looks through newtype wrappers like
    /// [`Node::find`] does, so `Auto((a: 1))` lists `a`; empty for anything else.
    pub fn field_names(&self) -> Vec<&str> {
        let mut node = self;
        loop {
            if let NodeKind::Struct { fields, .. } = &node.kind {
                return fields.iter().map(|f| f.name.as_str()).collect();
            }
            match node.newtype_inner() {
                Some(inner) => node = inner,
                None => return Vec::new(),
            }
        }
    }

    fn child(&self, seg: &PathSeg) -> Option<&Node> {
        match (&self.kind, seg) {
            (NodeKind::Struct { fields, .. }, PathSeg::Field(name) | PathSeg::Key(name)) => {
                fields.iter().find(|f| f.name == *name).map(|f| &f.value)
            }
            (NodeKind::Map(entries), PathSeg::Field(key) | PathSeg::Key(key)) => entries
                .iter()
                .find(|(k, _)| k.matches_key(key))
                .map(|(_, v)| v),
            (NodeKind::Map(entries), PathSeg::Index(i)) => entries.get(*i).map(|(_, v)| v),
            (NodeKind::List(items) | NodeKind::Tuple { items, .. }, PathSeg::Index(i)) => {
                items.get(*i)
            }
            (NodeKind::Range { start, end, .. }, PathSeg::Field(bound) | PathSeg::Key(bound)) => {
                match bound.as_str() {
                    "start" => start.as_deref(),
                    "end" => end.as_deref(),
                    _ => None,
                }
            }
            _ => None,
        }
    }

    /// The single item of a named one-item tuple (`Some(x)`, `Auto(x)`, `File("a.ron")`).
    fn newtype_inner(&self) -> Option<&Node> {
        match &self.kind {
            NodeKind::Tuple {
                name: Some(_),
                items,
            } if items.len() == 1 => items.first(),
            _ => None,
        }
    }

    fn matches_key(&self, key: &str) -> bool {
        match &self.kind {
            NodeKind::Str(s) | NodeKind::Ident(s) | NodeKind::Number(s) => s == key,
            NodeKind::Char(c) => key.chars().eq(std::iter::once(*c)),
            NodeKind::Bool(b) => key == if *b { "true" } else { "false" },
            _ => false,
        }
    }

    /// Structs, and the empty `()` / `Name()` that a first field would turn into one.
    fn field_capable(&self) -> bool {
        match &self.kind {
            NodeKind::Struct { .. } => true,
            NodeKind::Tuple { items, .. } => items.is_empty(),
            _ => false,
        }
    }

    fn is_scalar(&self) -> bool {
        matches!(
            self.kind,
            NodeKind::Number(_) | NodeKind::Bool(_) | NodeKind::Str(_)
        )
    }
}

/// A key given twice in one map.
#[derive(Debug, Clone, PartialEq)]
pub struct DuplicateKey {
    /// Path of the map.
    pub map: Vec<PathSeg>,
    pub key: String,
    pub first: Span,
    pub second: Span,
}

/// The first map key (in document order) that repeats an earlier key of the
/// same map. `ron` accepts repeats and keeps the last, while a `--set` path
/// finds the first, so a repeat is always a mistake worth an error.
pub fn duplicate_key(root: &Node) -> Option<DuplicateKey> {
    let mut found: Option<DuplicateKey> = None;
    let mut stack: Vec<(&Node, Vec<PathSeg>)> = vec![(root, Vec::new())];
    while let Some((node, path)) = stack.pop() {
        let mut children: Vec<(&Node, PathSeg)> = Vec::new();
        match &node.kind {
            NodeKind::Struct { fields, .. } => {
                children.extend(
                    fields
                        .iter()
                        .map(|f| (&f.value, PathSeg::Field(f.name.clone()))),
                );
            }
            NodeKind::Tuple { items, .. } | NodeKind::List(items) => {
                children.extend(
                    items
                        .iter()
                        .enumerate()
                        .map(|(i, n)| (n, PathSeg::Index(i))),
                );
            }
            NodeKind::Map(entries) => {
                let mut seen: Vec<(&Node, String)> = Vec::new();
                for (k, v) in entries {
                    let name = key_text(k);
                    if let Some(name) = &name
                        && let Some((first, _)) = seen.iter().find(|(_, n)| n == name)
                        && found.as_ref().is_none_or(|f| k.span.start < f.second.start)
                    {
                        found = Some(DuplicateKey {
                            map: path.clone(),
                            key: name.clone(),
                            first: first.span,
                            second: k.span,
                        });
                    }
                    if let Some(name) = name {
                        seen.push((k, name.clone()));
                        children.push((v, PathSeg::Key(name)));
                    }
                }
            }
            _ => {}
        }
        for (n, seg) in children.into_iter().rev() {
            let mut p = path.clone();
            p.push(seg);
            stack.push((n, p));
        }
    }
    found
}

/// A map key as the text paths match it by (strings, names, numbers, chars, booleans).
fn key_text(k: &Node) -> Option<String> {
    match &k.kind {
        NodeKind::Str(s) | NodeKind::Ident(s) | NodeKind::Number(s) => Some(s.clone()),
        NodeKind::Char(c) => Some(c.to_string()),
        NodeKind::Bool(b) => Some(b.to_string()),
        _ => None,
    }
}

#[cfg(test)]
mod tests;
