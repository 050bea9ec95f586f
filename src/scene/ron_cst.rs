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

use std::fmt::{self, Write as _};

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

/// Parses `run.dt`, `bodies[0].radius`, `bodies.0.radius`, `materials.glass.mu_s` or
/// `materials["glass beads"].mu_s`. Dotted segments may hold any char but `.[]"'=` and
/// whitespace, so `materials.glass-beads` works for map keys without quoting.
pub fn parse_path(s: &str) -> Result<Vec<PathSeg>, String> {
    if s.is_empty() {
        return Err("empty path".to_owned());
    }
    let col = |i: usize| s[..i].chars().count() + 1;
    let mut segs = Vec::new();
    let mut i = 0;
    loop {
        if s[i..].starts_with('[') {
            i = parse_bracket(s, i, &mut segs)?;
        } else {
            let len = s[i..]
                .find(|c: char| {
                    matches!(c, '.' | '[' | ']' | '"' | '\'' | '=') || c.is_whitespace()
                })
                .unwrap_or(s.len() - i);
            let name = &s[i..i + len];
            if name.is_empty() {
                return Err(match s[i..].chars().next() {
                    None => format!("path `{s}` ends with `.`"),
                    Some('.') => format!("empty segment in path `{s}` at column {}", col(i)),
                    Some(c) => format!("unexpected {c:?} in path `{s}` at column {}", col(i)),
                });
            }
            segs.push(if name.bytes().all(|b| b.is_ascii_digit()) {
                PathSeg::Index(
                    name.parse()
                        .map_err(|_| format!("index {name} in path `{s}` is too large"))?,
                )
            } else {
                let raw = name
                    .strip_prefix("r#")
                    .filter(|rest| !rest.is_empty() && raw_ident_len(rest) == rest.len());
                PathSeg::Field(raw.unwrap_or(name).to_owned())
            });
            i += len;
        }
        match s[i..].chars().next() {
            None => return Ok(segs),
            Some('.') => i += 1,
            Some('[') => {}
            Some(c) => {
                return Err(format!(
                    "unexpected {c:?} in path `{s}` at column {}",
                    col(i)
                ));
            }
        }
    }
}

/// Parses `[3]`, `["key"]` or `[key]` starting at the `[` at `start`; returns the offset
/// just past the `]`.
fn parse_bracket(s: &str, start: usize, segs: &mut Vec<PathSeg>) -> Result<usize, String> {
    let col = |i: usize| s[..i].chars().count() + 1;
    let bytes = s.as_bytes();
    let skip_spaces = |mut i: usize| {
        while bytes.get(i) == Some(&b' ') {
            i += 1;
        }
        i
    };
    let mut i = skip_spaces(start + 1);
    match bytes.get(i) {
        Some(b'"') => {
            let mut p = Parser::new(s);
            p.pos = i;
            let key = p
                .string(false)
                .map_err(|e| format!("in path `{s}` at column {}: {}", e.at.col, e.message))?;
            segs.push(PathSeg::Key(key));
            i = p.pos;
        }
        Some(b) if b.is_ascii_digit() => {
            let len = bytes[i..].iter().take_while(|b| b.is_ascii_digit()).count();
            let digits = &s[i..i + len];
            let index = digits
                .parse()
                .map_err(|_| format!("index {digits} in path `{s}` is too large"))?;
            segs.push(PathSeg::Index(index));
            i += len;
        }
        _ if ident_len(&s[i..]) > 0 => {
            let len = ident_len(&s[i..]);
            segs.push(PathSeg::Key(s[i..i + len].to_owned()));
            i += len;
        }
        _ => {
            return Err(format!(
                "expected an index, a \"quoted key\" or a name after `[` in path `{s}` at column {}",
                col(i)
            ));
        }
    }
    i = skip_spaces(i);
    if bytes.get(i) != Some(&b']') {
        return Err(format!("expected `]` in path `{s}` at column {}", col(i)));
    }
    Ok(i + 1)
}

/// Canonical spelling: `bodies[0].source.radius`, `materials.glass`,
/// `materials["glass beads"]`. Keys and fields that are not identifiers are bracketed so
/// that [`parse_path`] reads the result back to the same segments.
pub fn display_path(path: &[PathSeg]) -> String {
    let mut out = String::new();
    for seg in path {
        match seg {
            PathSeg::Field(name) | PathSeg::Key(name) if is_ident(name) => {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(name);
            }
            PathSeg::Field(name) | PathSeg::Key(name) => {
                out.push('[');
                out.push_str(&quote(name));
                out.push(']');
            }
            PathSeg::Index(i) => {
                out.push('[');
                out.push_str(&i.to_string());
                out.push(']');
            }
        }
    }
    out
}

/// Where the value at `path` starts; `None` if the text does not parse or has no such node.
pub fn locate(src: &str, path: &[PathSeg]) -> Option<LineCol> {
    let root = parse(src).ok()?;
    let node = root.find(path)?;
    Some(line_col(src, node.span.start))
}

/// Returns `src` with the value at `path` replaced by `value` (or added, if only the last
/// field or map key is missing). Everything else stays byte-identical.
///
/// A bare scalar aimed at a newtype holding a scalar replaces only the inner value, so
/// `run.duration=0.02` turns `Time(0.01)` into `Time(0.02)` while `run.duration=Steps(100)`
/// replaces the variant. Errors name the longest prefix of `path` that exists and what is
/// there.
pub fn set_value(src: &str, path: &[PathSeg], value: &str) -> Result<String, SetError> {
    let fail = |message: String| SetError { message };
    let root = parse(src).map_err(|e| fail(format!("the scene does not parse: {e}")))?;
    let new = parse_document(value, false).map_err(|e| {
        fail(format!(
            "`{value}` is not a single RON value: {} (column {})",
            e.message, e.at.col
        ))
    })?;
    // The value's own span drops surrounding whitespace and comments; a trailing `//`
    // comment spliced in would swallow the rest of the line.
    let new_text = &value[new.span.start..new.span.end];

    let edited = match resolve(&root, path) {
        Resolved::Found(node) => {
            let target = match &node.kind {
                // `--set run.duration=0.02` on `Time(0.01)` means the number, not the variant.
                NodeKind::Tuple {
                    name: Some(_),
                    items,
                } if new.is_scalar() && items.len() == 1 && items[0].is_scalar() => items[0].span,
                _ => node.span,
            };
            splice(src, &[(target, new_text)])
        }
        Resolved::Missing { container, matched } if matched + 1 == path.len() => {
            insert(src, path, container, new_text)?
        }
        Resolved::Missing { container, matched } => {
            return Err(fail(missing_message(src, path, matched, container)));
        }
    };
    match parse(&edited) {
        Ok(_) => Ok(edited),
        Err(e) => Err(fail(format!(
            "setting {} to `{new_text}` would make the scene invalid: {e}",
            display_or_top(path)
        ))),
    }
}

enum Resolved<'n> {
    Found(&'n Node),
    /// `path[matched]` does not exist in `container`.
    Missing {
        container: &'n Node,
        matched: usize,
    },
}

fn resolve<'n>(root: &'n Node, path: &[PathSeg]) -> Resolved<'n> {
    let mut node = root;
    let mut matched = 0;
    while let Some(seg) = path.get(matched) {
        // The wrapper gets the first try at a segment (`[0]` on `Some(x)` is `x` itself);
        // only a miss descends into it. There is no backtracking, so lookup stays linear
        // even through deeply nested wrappers.
        // An index on a wrapper around a list addresses the list's items:
        // `source[2]` in `source: Spheres([a, b, c])` is `c`.
        if let (PathSeg::Index(_), Some(inner)) = (seg, node.newtype_inner())
            && matches!(inner.kind, NodeKind::List(_))
        {
            node = inner;
            continue;
        }
        if let Some(child) = node.child(seg) {
            node = child;
            matched += 1;
        } else if let Some(inner) = node.newtype_inner() {
            node = inner;
        } else {
            return Resolved::Missing {
                container: node,
                matched,
            };
        }
    }
    Resolved::Found(node)
}

/// Adds the missing last segment of `path` to `container`, or explains why it cannot.
fn insert(src: &str, path: &[PathSeg], container: &Node, value: &str) -> Result<String, SetError> {
    let matched = path.len() - 1;
    let close = container.span.end - 1;
    let name = match &path[matched] {
        PathSeg::Field(name) | PathSeg::Key(name) => name,
        PathSeg::Index(_) => {
            return Err(SetError {
                message: missing_message(src, path, matched, container),
            });
        }
    };
    let (open, last, entry) = match &container.kind {
        // `()` and `Name()` are empty structs as far as the user can tell.
        NodeKind::Struct { .. } | NodeKind::Tuple { .. } if container.field_capable() => {
            if !is_ident(name) {
                return Err(SetError {
                    message: format!(
                        "cannot add field {name:?} to {}: not a valid field name",
                        display_or_top(&path[..matched])
                    ),
                });
            }
            let last = match &container.kind {
                NodeKind::Struct { fields, .. } => {
                    fields.last().map(|f| (f.name_span.start, f.value.span.end))
                }
                _ => None,
            };
            (open_delim(src, container), last, format!("{name}: {value}"))
        }
        NodeKind::Map(entries) => {
            let last = entries.last().map(|(k, v)| (k.span.start, v.span.end));
            // Maps keyed by enum variants must stay that way; everything else gets a string.
            let bare = !entries.is_empty()
                && is_ident(name)
                && entries
                    .iter()
                    .all(|(k, _)| matches!(k.kind, NodeKind::Ident(_)));
            let key = if bare { name.clone() } else { quote(name) };
            (container.span.start, last, format!("{key}: {value}"))
        }
        _ => {
            return Err(SetError {
                message: missing_message(src, path, matched, container),
            });
        }
    };
    Ok(insert_entry(src, open, close, last, &entry))
}

/// Inserts `entry` before the closing delimiter at `close`. `last` is the start of the
/// last existing entry and the end of its value. Multi-line containers get the entry on a
/// line of its own, indented like its siblings and with a trailing comma, so the diff a
/// user sees is one added line.
fn insert_entry(
    src: &str,
    open: usize,
    close: usize,
    last: Option<(usize, usize)>,
    entry: &str,
) -> String {
    let region_start = last.map_or(open + 1, |(_, end)| end);
    let region = &src[region_start..close];
    let has_comma = last.is_some() && {
        let mut p = Parser::new(src);
        p.pos = region_start;
        p.skip_trivia().is_ok() && p.peek() == Some(b',')
    };

    if !region.contains('\n') {
        let at = region_start + region.trim_end().len();
        let text = match last {
            Some(_) if has_comma => format!(" {entry}"),
            Some(_) => format!(", {entry}"),
            None if at > open + 1 => format!(" {entry}"),
            None => entry.to_owned(),
        };
        return splice(src, &[(Span::point(at), &text)]);
    }

    let before_close = &src[..close];
    let nl_at = before_close.rfind('\n').unwrap_or(0);
    let newline = if nl_at > 0 && src.as_bytes()[nl_at - 1] == b'\r' {
        "\r\n"
    } else {
        "\n"
    };
    let close_line = nl_at + 1;
    let close_prefix = &src[close_line..close];
    let close_clean = is_indent(close_prefix);
    let close_indent: String = close_prefix
        .chars()
        .take_while(|&c| c == ' ' || c == '\t')
        .collect();
    let indent = last
        .and_then(|(start, _)| {
            let line = src[..start].rfind('\n').map_or(0, |i| i + 1);
            let prefix = &src[line..start];
            is_indent(prefix).then(|| prefix.to_owned())
        })
        .unwrap_or_else(|| {
            let unit = if close_indent.contains('\t') {
                "\t"
            } else {
                "    "
            };
            format!("{close_indent}{unit}")
        });

    let mut edits = Vec::new();
    if last.is_some() && !has_comma {
        edits.push((Span::point(region_start), ",".to_owned()));
    }
    edits.push(if close_clean {
        (
            Span::point(close_line),
            format!("{indent}{entry},{newline}"),
        )
    } else {
        (
            Span::point(close),
            format!("{newline}{indent}{entry},{newline}"),
        )
    });
    let edits: Vec<(Span, &str)> = edits.iter().map(|(span, t)| (*span, t.as_str())).collect();
    splice(src, &edits)
}

/// Replaces each span (sorted, non-overlapping) with its text.
fn splice(src: &str, edits: &[(Span, &str)]) -> String {
    let mut out =
        String::with_capacity(src.len() + edits.iter().map(|(_, t)| t.len()).sum::<usize>());
    let mut at = 0;
    for (span, text) in edits {
        out.push_str(&src[at..span.start]);
        out.push_str(text);
        at = span.end;
    }
    out.push_str(&src[at..]);
    out
}

/// Offset of the `(` of a struct or tuple, which may follow a name and comments.
fn open_delim(src: &str, node: &Node) -> usize {
    let mut p = Parser::new(src);
    p.pos = node.span.start;
    if p.peek() != Some(b'(') {
        let _ = p.ident();
        let _ = p.skip_trivia();
    }
    p.pos
}

fn missing_message(src: &str, path: &[PathSeg], matched: usize, container: &Node) -> String {
    let at = display_or_top(&path[..matched]);
    let keys = |entries: &[(Node, Node)]| {
        entries
            .iter()
            .map(|(k, _)| text_of(src, k))
            .collect::<Vec<_>>()
            .join(", ")
    };
    match (&container.kind, &path[matched]) {
        (NodeKind::Struct { fields, .. }, PathSeg::Field(name) | PathSeg::Key(name)) => {
            if fields.is_empty() {
                format!("no field {name:?} in {at}; it has no fields")
            } else {
                format!(
                    "no field {name:?} in {at}; fields are: {}",
                    container.field_names().join(", ")
                )
            }
        }
        (NodeKind::Map(entries), PathSeg::Field(key) | PathSeg::Key(key)) => {
            if entries.is_empty() {
                format!("no key {key:?} in {at}; the map is empty")
            } else {
                format!("no key {key:?} in {at}; keys are: {}", keys(entries))
            }
        }
        (NodeKind::Map(entries), PathSeg::Index(i)) => format!(
            "no entry {i} in {at}; the map has {}",
            count(entries.len(), "entry", "entries")
        ),
        (NodeKind::List(items), PathSeg::Index(i)) => format!(
            "no index {i} in {at}; the list has {}",
            count(items.len(), "item", "items")
        ),
        (NodeKind::Tuple { items, .. }, PathSeg::Index(i)) if !items.is_empty() => format!(
            "no index {i} in {at}; the tuple has {}",
            count(items.len(), "item", "items")
        ),
        (_, PathSeg::Field(name) | PathSeg::Key(name)) => format!(
            "no field {name:?} in {at}: it is {}",
            describe(src, container)
        ),
        (_, PathSeg::Index(i)) => format!(
            "cannot index {at} with [{i}]: it is {}",
            describe(src, container)
        ),
    }
}

fn describe(src: &str, node: &Node) -> String {
    let text = text_of(src, node);
    match &node.kind {
        NodeKind::Struct { name, fields } => {
            let what = name
                .as_ref()
                .map_or_else(|| "a struct".to_owned(), |n| format!("a `{n}` struct"));
            if fields.is_empty() {
                format!("{what} with no fields")
            } else {
                format!("{what} with fields: {}", node.field_names().join(", "))
            }
        }
        NodeKind::Tuple { name: None, items } if items.is_empty() => "the unit value `()`".into(),
        NodeKind::Tuple { name, items } => format!(
            "{} of {}",
            name.as_ref()
                .map_or_else(|| "a tuple".to_owned(), |n| format!("a `{n}` tuple")),
            count(items.len(), "item", "items")
        ),
        NodeKind::List(items) => format!("a list of {}", count(items.len(), "item", "items")),
        NodeKind::Map(entries) if entries.is_empty() => "an empty map".into(),
        NodeKind::Map(entries) => format!(
            "a map with keys: {}",
            entries
                .iter()
                .map(|(k, _)| text_of(src, k))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        NodeKind::Str(_) => format!("the string {text}"),
        NodeKind::Number(_) => format!("the number {text}"),
        NodeKind::Bool(b) => format!("the boolean {b}"),
        NodeKind::Char(_) => format!("the character {text}"),
        NodeKind::Ident(name) => format!("the bare identifier `{name}`"),
        NodeKind::Range { .. } => format!("the range {text}"),
    }
}

/// Source text of a node, shortened so an error message stays one readable line.
fn text_of(src: &str, node: &Node) -> String {
    const MAX: usize = 40;
    let text = src.get(node.span.start..node.span.end).unwrap_or("");
    if text.chars().count() > MAX {
        let cut: String = text.chars().take(MAX).collect();
        format!("{cut}…")
    } else {
        text.to_owned()
    }
}

fn count(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

fn display_or_top(path: &[PathSeg]) -> String {
    if path.is_empty() {
        "the top level".to_owned()
    } else {
        display_path(path)
    }
}

/// A RON string literal for `s`.
fn quote(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if c.is_control() => {
                let _ = write!(out, "\\u{{{:x}}}", u32::from(c));
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn is_ident(s: &str) -> bool {
    !s.is_empty() && ident_len(s) == s.len()
}

/// Byte length of the standard identifier at the start of `s` (0 if there is none).
fn ident_len(s: &str) -> usize {
    let mut chars = s.char_indices();
    match chars.next() {
        Some((_, c)) if is_xid_start(c) => chars
            .find(|&(_, c)| !is_xid_continue(c))
            .map_or(s.len(), |(i, _)| i),
        _ => 0,
    }
}

/// Byte length of the part after `r#` of a raw identifier, which may also hold `.+-`.
fn raw_ident_len(s: &str) -> usize {
    s.char_indices()
        .find(|&(_, c)| !(is_xid_continue(c) || matches!(c, '.' | '+' | '-')))
        .map_or(s.len(), |(i, _)| i)
}

// `ron` uses the Unicode XID sets; std has no tables for them, so Alphabetic and
// Alphanumeric plus the combining-mark blocks stand in. They agree on every identifier a
// scene file is likely to hold.
fn is_xid_start(c: char) -> bool {
    c.is_ascii_alphabetic() || c == '_' || (!c.is_ascii() && c.is_alphabetic())
}

fn is_xid_continue(c: char) -> bool {
    c.is_ascii_alphanumeric()
        || c == '_'
        || (!c.is_ascii()
            && (c.is_alphanumeric()
                || matches!(c, '\u{300}'..='\u{36f}' | '\u{1ab0}'..='\u{1aff}'
                    | '\u{1dc0}'..='\u{1dff}' | '\u{20d0}'..='\u{20ff}' | '\u{fe20}'..='\u{fe2f}')))
}

fn is_indent(s: &str) -> bool {
    s.bytes().all(|b| b == b' ' || b == b'\t')
}

fn parse_document(src: &str, attributes: bool) -> Result<Node, CstError> {
    let mut p = Parser::new(src);
    // `ron` rejects a byte-order mark, but editors add them silently; skipping it keeps
    // positions right and lets serde report the real problem.
    if src.starts_with('\u{feff}') {
        p.pos = '\u{feff}'.len_utf8();
    }
    p.skip_trivia()?;
    if attributes {
        p.attributes()?;
    }
    let root = p.value()?;
    p.skip_trivia()?;
    if p.pos < src.len() {
        return Err(p.error(
            p.pos,
            format!("unexpected {} after the end of the value", p.found()),
        ));
    }
    Ok(root)
}

/// Recursive-descent parser following `ron`'s grammar (docs/grammar.md of ron 0.12). `pos`
/// only ever moves by whole tokens or whole chars, so it is always a char boundary and
/// slicing `src` at it cannot panic.
struct Parser<'a> {
    src: &'a str,
    pos: usize,
    depth: usize,
    /// Innermost unclosed delimiter, so that running out of input inside a container is
    /// reported where the container was opened, not at the end of the file.
    open: Option<usize>,
}

impl<'a> Parser<'a> {
    fn new(src: &'a str) -> Self {
        Parser {
            src,
            pos: 0,
            depth: 0,
            open: None,
        }
    }

    fn bytes(&self) -> &'a [u8] {
        self.src.as_bytes()
    }

    fn rest(&self) -> &'a str {
        self.src.get(self.pos..).unwrap_or("")
    }

    fn peek(&self) -> Option<u8> {
        self.bytes().get(self.pos).copied()
    }

    fn peek_at(&self, offset: usize) -> Option<u8> {
        self.bytes().get(self.pos + offset).copied()
    }

    fn current_char(&self) -> Option<char> {
        self.rest().chars().next()
    }

    fn error(&self, at: usize, message: impl Into<String>) -> CstError {
        CstError {
            message: message.into(),
            at: line_col(self.src, at),
        }
    }

    fn found(&self) -> String {
        match self.current_char() {
            Some(c) => format!("{c:?}"),
            None => "end of input".to_owned(),
        }
    }

    fn expected(&self, what: &str) -> CstError {
        if self.pos >= self.src.len()
            && let Some(open) = self.open
        {
            return self.unclosed(open);
        }
        self.error(self.pos, format!("expected {what}, found {}", self.found()))
    }

    fn unclosed(&self, open: usize) -> CstError {
        let (o, c) = match self.bytes().get(open) {
            Some(b'[') => ('[', ']'),
            Some(b'{') => ('{', '}'),
            _ => ('(', ')'),
        };
        self.error(
            open,
            format!("unclosed `{o}`: no matching `{c}` before the end of input"),
        )
    }

    fn expect(&mut self, byte: u8, what: &str) -> Result<(), CstError> {
        if self.peek() == Some(byte) {
            self.pos += 1;
            Ok(())
        } else {
            Err(self.expected(what))
        }
    }

    fn skip_trivia(&mut self) -> Result<(), CstError> {
        loop {
            match self.peek() {
                Some(b' ' | b'\t' | b'\n' | b'\r' | 0x0b | 0x0c) => self.pos += 1,
                Some(b'/') if self.peek_at(1) == Some(b'/') => {
                    self.pos = self
                        .rest()
                        .find('\n')
                        .map_or(self.src.len(), |i| self.pos + i);
                }
                Some(b'/') if self.peek_at(1) == Some(b'*') => self.block_comment()?,
                Some(b) if b >= 0x80 => match self.current_char() {
                    // The exact non-ASCII whitespace set of RON's grammar.
                    Some(c @ ('\u{85}' | '\u{200e}' | '\u{200f}' | '\u{2028}' | '\u{2029}')) => {
                        self.pos += c.len_utf8();
                    }
                    _ => return Ok(()),
                },
                _ => return Ok(()),
            }
        }
    }

    fn block_comment(&mut self) -> Result<(), CstError> {
        let start = self.pos;
        let bytes = self.bytes();
        let mut i = start + 2;
        let mut depth = 1usize;
        while i < bytes.len() {
            match (bytes[i], bytes.get(i + 1)) {
                (b'*', Some(b'/')) => {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        self.pos = i;
                        return Ok(());
                    }
                }
                (b'/', Some(b'*')) => {
                    depth += 1;
                    i += 2;
                }
                _ => i += 1,
            }
        }
        Err(self.error(start, "unterminated block comment"))
    }

    /// `#![enable(implicit_some, ...)]`, `#![type = "..."]`, `#![schema = "..."]`. Names
    /// are not checked: `ron` reports unknown ones itself, with a position.
    fn attributes(&mut self) -> Result<(), CstError> {
        while self.peek() == Some(b'#') {
            self.pos += 1;
            self.skip_trivia()?;
            self.expect(
                b'!',
                "`!` after `#` (attributes look like `#![enable(...)]`)",
            )?;
            self.skip_trivia()?;
            let open = self.pos;
            self.expect(b'[', "`[` after `#!`")?;
            let outer = self.open.replace(open);
            self.skip_trivia()?;
            let Some((name, _)) = self.ident() else {
                return Err(self.expected("an attribute such as `enable(...)`"));
            };
            self.skip_trivia()?;
            if self.peek() == Some(b'=') {
                self.pos += 1;
                self.skip_trivia()?;
                self.value()?;
            } else if self.peek() == Some(b'(') {
                self.container(b')', |p| match p.ident() {
                    Some(_) => Ok(()),
                    None => Err(p.expected("an extension name")),
                })?;
            } else {
                return Err(self.expected(&format!("`(` or `=` after `{name}`")));
            }
            self.skip_trivia()?;
            self.expect(b']', "`]` to close the attribute")?;
            self.open = outer;
            self.skip_trivia()?;
        }
        Ok(())
    }

    fn value(&mut self) -> Result<Node, CstError> {
        let start = self.pos;
        if self.rest().starts_with("..") {
            return self.range(start, None);
        }
        let node = self.atom()?;
        if matches!(node.kind, NodeKind::Number(_)) && self.rest().starts_with("..") {
            return self.range(start, Some(node));
        }
        Ok(node)
    }

    /// A value that is not a range.
    fn atom(&mut self) -> Result<Node, CstError> {
        let start = self.pos;
        let leaf = |p: &Self, kind| Node {
            span: Span { start, end: p.pos },
            kind,
        };
        Ok(match self.peek() {
            Some(b'(') => self.parens(start, None)?,
            Some(b'[') => {
                let mut items = Vec::new();
                self.container(b']', |p| {
                    items.push(p.value()?);
                    Ok(())
                })?;
                leaf(self, NodeKind::List(items))
            }
            Some(b'{') => {
                let mut entries = Vec::new();
                self.container(b'}', |p| {
                    let key = p.value()?;
                    p.skip_trivia()?;
                    p.expect(b':', "`:` after the map key")?;
                    p.skip_trivia()?;
                    entries.push((key, p.value()?));
                    Ok(())
                })?;
                leaf(self, NodeKind::Map(entries))
            }
            Some(b'"') => {
                let s = self.string(false)?;
                leaf(self, NodeKind::Str(s))
            }
            Some(b'\'') => {
                let c = self.char_lit(false)?;
                leaf(self, NodeKind::Char(c))
            }
            Some(b'0'..=b'9' | b'+' | b'-' | b'.') => {
                self.number()?;
                leaf(self, NodeKind::Number(self.src[start..self.pos].to_owned()))
            }
            Some(b'b') if self.peek_at(1) == Some(b'"') => {
                self.pos += 1;
                let s = self.string(true)?;
                leaf(self, NodeKind::Str(s))
            }
            // A byte literal is an integer to `ron` (it may even bound a range).
            Some(b'b') if self.peek_at(1) == Some(b'\'') => {
                self.pos += 1;
                self.char_lit(true)?;
                leaf(self, NodeKind::Number(self.src[start..self.pos].to_owned()))
            }
            Some(b'b') if self.peek_at(1) == Some(b'r') && self.raw_string_ahead(2) => {
                self.pos += 1;
                let s = self.raw_string(start)?;
                leaf(self, NodeKind::Str(s))
            }
            Some(b'r') if self.raw_string_ahead(1) => {
                let s = self.raw_string(start)?;
                leaf(self, NodeKind::Str(s))
            }
            _ if self.current_char().is_some_and(is_xid_start) => self.ident_value(start)?,
            _ => return Err(self.expected("a value")),
        })
    }

    /// `a..b`, `a..=b`, `a..`, `..b`, `..=b`, `..` with `pos` at the `..`. Bounds are
    /// numbers, and no whitespace is allowed around the operator, as in `ron`.
    fn range(&mut self, start: usize, from: Option<Node>) -> Result<Node, CstError> {
        self.pos += 2;
        let inclusive = self.peek() == Some(b'=');
        if inclusive {
            self.pos += 1;
        }
        let rest = self.rest().as_bytes();
        let starts_number = match rest {
            [b'0'..=b'9', ..] | [b'.', b'0'..=b'9', ..] | [b'b', b'\'', ..] => true,
            [b'+' | b'-', b'0'..=b'9' | b'.' | b'i' | b'N', ..] => true,
            _ => {
                (rest.starts_with(b"inf") || rest.starts_with(b"NaN"))
                    && !self.rest()[3..].chars().next().is_some_and(is_xid_continue)
            }
        };
        let to = if starts_number {
            let bound = self.atom()?;
            if !matches!(bound.kind, NodeKind::Number(_)) {
                return Err(self.error(bound.span.start, "expected a number as the range's end"));
            }
            Some(Box::new(bound))
        } else if inclusive {
            return Err(self.expected("a number after `..=`"));
        } else {
            None
        };
        Ok(Node {
            span: Span {
                start,
                end: self.pos,
            },
            kind: NodeKind::Range {
                start: from.map(Box::new),
                end: to,
                inclusive,
            },
        })
    }

    /// Parses a delimited, comma-separated sequence (trailing comma allowed) whose opening
    /// delimiter is at `pos`, calling `item` for each element.
    fn container(
        &mut self,
        close: u8,
        mut item: impl FnMut(&mut Self) -> Result<(), CstError>,
    ) -> Result<(), CstError> {
        let open = self.pos;
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return Err(self.error(open, format!("nesting deeper than {MAX_DEPTH} levels")));
        }
        let outer = self.open.replace(open);
        self.pos += 1;
        loop {
            self.skip_trivia()?;
            if self.peek() == Some(close) {
                break;
            }
            item(self)?;
            self.skip_trivia()?;
            match self.peek() {
                Some(b',') => self.pos += 1,
                Some(b) if b == close => break,
                _ => return Err(self.expected(&format!("`,` or `{}`", char::from(close)))),
            }
        }
        self.pos += 1;
        self.open = outer;
        self.depth -= 1;
        Ok(())
    }

    /// `(...)` with the `(` at `pos`; `start` is where the value began (its name, if any).
    fn parens(&mut self, start: usize, name: Option<String>) -> Result<Node, CstError> {
        let kind = if self.field_ahead() {
            let mut fields = Vec::new();
            self.container(b')', |p| {
                fields.push(p.field()?);
                Ok(())
            })?;
            NodeKind::Struct { name, fields }
        } else {
            let mut items = Vec::new();
            self.container(b')', |p| {
                items.push(p.value()?);
                Ok(())
            })?;
            NodeKind::Tuple { name, items }
        };
        Ok(Node {
            span: Span {
                start,
                end: self.pos,
            },
            kind,
        })
    }

    /// Whether the `(` at `pos` opens a struct, i.e. is followed by `ident :`. Bounded
    /// lookahead (one identifier plus trivia), so parsing stays linear.
    fn field_ahead(&mut self) -> bool {
        let saved = self.pos;
        self.pos += 1;
        let found = self.skip_trivia().is_ok()
            && self.ident().is_some()
            && self.skip_trivia().is_ok()
            && self.peek() == Some(b':');
        self.pos = saved;
        found
    }

    fn field(&mut self) -> Result<Field, CstError> {
        let start = self.pos;
        let Some((name, _)) = self.ident() else {
            return Err(self.expected("a field name"));
        };
        let name_span = Span {
            start,
            end: self.pos,
        };
        self.skip_trivia()?;
        self.expect(b':', &format!("`:` after field `{name}`"))?;
        self.skip_trivia()?;
        let value = self.value()?;
        Ok(Field {
            name,
            name_span,
            value,
        })
    }

    /// An identifier or raw identifier (`r#type`); returns the name without `r#` and
    /// whether it was raw.
    fn ident(&mut self) -> Option<(String, bool)> {
        let rest = self.rest();
        if let Some(raw) = rest.strip_prefix("r#") {
            let len = raw_ident_len(raw);
            if len > 0 {
                self.pos += 2 + len;
                return Some((raw[..len].to_owned(), true));
            }
        }
        let len = ident_len(rest);
        if len == 0 {
            return None;
        }
        self.pos += len;
        Some((rest[..len].to_owned(), false))
    }

    fn ident_value(&mut self, start: usize) -> Result<Node, CstError> {
        let Some((name, raw)) = self.ident() else {
            return Err(self.expected("a value"));
        };
        let end = self.pos;
        let leaf = |kind| Node {
            span: Span { start, end },
            kind,
        };
        if !raw {
            match name.as_str() {
                "true" => return Ok(leaf(NodeKind::Bool(true))),
                "false" => return Ok(leaf(NodeKind::Bool(false))),
                "inf" | "NaN" => return Ok(leaf(NodeKind::Number(name))),
                _ => {}
            }
        }
        self.skip_trivia()?;
        if self.peek() == Some(b'(') {
            return self.parens(start, Some(name));
        }
        self.pos = end;
        Ok(leaf(NodeKind::Ident(name)))
    }

    /// Consumes a number literal (its text becomes the node); `pos` is at its first char.
    fn number(&mut self) -> Result<(), CstError> {
        let start = self.pos;
        let bytes = self.bytes();
        let malformed = |p: &Self, end: usize| {
            let mut end = end.min(bytes.len());
            while !p.src.is_char_boundary(end) {
                end += 1;
            }
            p.error(start, format!("malformed number `{}`", &p.src[start..end]))
        };
        let is = |i: usize, ok: fn(&u8) -> bool| bytes.get(i).is_some_and(ok);
        // Digits and `_` separators; the count excludes the separators.
        let digits = |i: &mut usize, ok: fn(&u8) -> bool| {
            let mut n = 0;
            while let Some(b) = bytes.get(*i) {
                if ok(b) {
                    n += 1;
                } else if *b != b'_' {
                    break;
                }
                *i += 1;
            }
            n
        };
        let mut i = start;
        if matches!(bytes.get(i), Some(b'+' | b'-')) {
            i += 1;
        }
        let rest = &bytes[i..];
        let radix: Option<fn(&u8) -> bool> = match rest {
            [b'0', b'x', ..] => Some(u8::is_ascii_hexdigit),
            [b'0', b'o', ..] => Some(|b| (b'0'..=b'7').contains(b)),
            [b'0', b'b', ..] => Some(|b| *b == b'0' || *b == b'1'),
            _ => None,
        };
        if rest.starts_with(b"inf") || rest.starts_with(b"NaN") {
            i += 3;
        } else if let Some(ok) = radix {
            i += 2;
            if !is(i, ok) {
                return Err(malformed(self, i + 1));
            }
            digits(&mut i, ok);
        } else {
            let int = if is(i, u8::is_ascii_digit) {
                digits(&mut i, u8::is_ascii_digit)
            } else {
                0
            };
            let mut frac = 0;
            // `1..2` is a range, not the float `1.` followed by `.2`.
            if bytes.get(i) == Some(&b'.')
                && bytes.get(i + 1) != Some(&b'.')
                && (int > 0 || is(i + 1, u8::is_ascii_digit))
            {
                i += 1;
                if is(i, u8::is_ascii_digit) {
                    frac = digits(&mut i, u8::is_ascii_digit);
                }
            }
            if int + frac == 0 {
                return Err(malformed(self, i + 1));
            }
            if matches!(bytes.get(i), Some(b'e' | b'E')) {
                let mut j = i + 1;
                // `ron` also takes separators before the sign, as in `1e_-3`.
                while bytes.get(j) == Some(&b'_') {
                    j += 1;
                }
                if matches!(bytes.get(j), Some(b'+' | b'-')) {
                    j += 1;
                }
                if digits(&mut j, u8::is_ascii_digit) > 0 {
                    i = j;
                }
            }
        }
        let suffix_start = i;
        while is(i, |b| b.is_ascii_alphanumeric() || *b == b'_') {
            i += 1;
        }
        let suffix = self.src[suffix_start..i].trim_start_matches('_');
        if !suffix.is_empty() && !NUMBER_SUFFIXES.contains(&suffix) {
            return Err(malformed(self, i));
        }
        self.pos = i;
        Ok(())
    }

    /// A `"..."` string with the quote at `pos`. `\x` escapes are bytes, so a text string
    /// must still be UTF-8 after unescaping; byte strings are stored lossily, since the
    /// tree only needs them for lookups and messages.
    fn string(&mut self, byte_string: bool) -> Result<String, CstError> {
        let open = self.pos;
        self.pos += 1;
        let mut out = Vec::new();
        loop {
            let rest = &self.bytes()[self.pos..];
            let Some(i) = rest.iter().position(|&b| b == b'"' || b == b'\\') else {
                return Err(self.error(open, "unterminated string"));
            };
            out.extend_from_slice(&rest[..i]);
            self.pos += i;
            if self.peek() == Some(b'"') {
                self.pos += 1;
                break;
            }
            self.escape(open, &mut out)?;
        }
        match String::from_utf8(out) {
            Ok(s) => Ok(s),
            Err(e) if byte_string => Ok(String::from_utf8_lossy(e.as_bytes()).into_owned()),
            Err(_) => Err(self.error(open, "`\\x` escapes in this string are not valid UTF-8")),
        }
    }

    /// The escape sequence whose backslash is at `pos`; `open` is the literal's start.
    fn escape(&mut self, open: usize, out: &mut Vec<u8>) -> Result<(), CstError> {
        let at = self.pos;
        self.pos += 1;
        let simple = match self.peek() {
            None => return Err(self.error(open, "unterminated string")),
            Some(b'"') => b'"',
            Some(b'\\') => b'\\',
            Some(b'\'') => b'\'',
            Some(b'n') => b'\n',
            Some(b't') => b'\t',
            Some(b'r') => b'\r',
            Some(b'0') => 0,
            Some(b'x') => {
                self.pos += 1;
                let v = self.hex_digits(2, 2, at)?;
                out.push(v as u8);
                return Ok(());
            }
            Some(b'u') => {
                self.pos += 1;
                if self.peek() != Some(b'{') {
                    return Err(self.error(at, "unicode escapes are written `\\u{...}`"));
                }
                self.pos += 1;
                let v = self.hex_digits(1, 6, at)?;
                if self.peek() != Some(b'}') {
                    return Err(self.error(at, "unterminated `\\u{...}` escape"));
                }
                self.pos += 1;
                let c = char::from_u32(v)
                    .ok_or_else(|| self.error(at, format!("invalid unicode escape {v:#x}")))?;
                out.extend_from_slice(c.encode_utf8(&mut [0; 4]).as_bytes());
                return Ok(());
            }
            // A backslash before a newline continues the string on the next line.
            Some(c @ (b'\n' | b'\r')) if c == b'\n' || self.peek_at(1) == Some(b'\n') => {
                while matches!(self.peek(), Some(b' ' | b'\t' | b'\n' | b'\r')) {
                    self.pos += 1;
                }
                return Ok(());
            }
            Some(_) => {
                let c = self.current_char().unwrap_or('?');
                return Err(self.error(at, format!("unknown escape `\\{c}`")));
            }
        };
        self.pos += 1;
        out.push(simple);
        Ok(())
    }

    fn hex_digits(&mut self, min: usize, max: usize, at: usize) -> Result<u32, CstError> {
        let mut value = 0u32;
        let mut n = 0;
        while n < max {
            let Some(d) = self.peek().and_then(|b| char::from(b).to_digit(16)) else {
                break;
            };
            value = value * 16 + d;
            self.pos += 1;
            n += 1;
        }
        if n < min {
            return Err(self.error(at, "malformed escape: expected hex digits"));
        }
        Ok(value)
    }

    /// `'c'` (or, with `byte`, the body of `b'c'`) with the quote at `pos`.
    fn char_lit(&mut self, byte: bool) -> Result<char, CstError> {
        let open = self.pos;
        self.pos += 1;
        let c = match self.current_char() {
            None => return Err(self.error(open, "unterminated character literal")),
            // `ron` reads `'''` as an apostrophe.
            Some('\'') if self.peek_at(1) == Some(b'\'') => {
                self.pos += 1;
                '\''
            }
            Some('\'') => return Err(self.error(open, "empty character literal")),
            Some('\\') => {
                let mut buf = Vec::new();
                self.escape(open, &mut buf)?;
                let decoded = match buf.as_slice() {
                    [b] if byte || b.is_ascii() => Some(char::from(*b)),
                    [_] => None,
                    _ => {
                        let mut chars = std::str::from_utf8(&buf).unwrap_or("").chars();
                        chars.next().filter(|_| chars.next().is_none() && !byte)
                    }
                };
                decoded.ok_or_else(|| self.error(open, "invalid escape in character literal"))?
            }
            Some(c) if byte && !c.is_ascii() => {
                return Err(self.error(open, "a byte literal must be ASCII"));
            }
            Some(c) => {
                self.pos += c.len_utf8();
                c
            }
        };
        if self.peek() != Some(b'\'') {
            return Err(self.error(
                open,
                "unterminated character literal: expected one character and a closing `'`",
            ));
        }
        self.pos += 1;
        Ok(c)
    }

    /// Whether `#`* then `"` follows at `pos + offset` (the `r` of a raw string is just
    /// before `offset`).
    fn raw_string_ahead(&self, offset: usize) -> bool {
        let rest = self.bytes().get(self.pos + offset..).unwrap_or(&[]);
        let hashes = rest.iter().take_while(|&&b| b == b'#').count();
        rest.get(hashes) == Some(&b'"')
    }

    /// `r#"..."#` with the `r` at `pos`; `start` is the literal's start (the `b` of `br"`).
    fn raw_string(&mut self, start: usize) -> Result<String, CstError> {
        self.pos += 1;
        let bytes = self.bytes();
        let hashes = bytes[self.pos..].iter().take_while(|&&b| b == b'#').count();
        let content = self.pos + hashes + 1;
        let mut from = content;
        // Each failed candidate only reads the `#` run after its quote, and each run follows
        // exactly one quote, so the scan is linear.
        loop {
            let Some(q) = bytes[from..].iter().position(|&b| b == b'"') else {
                return Err(self.error(start, "unterminated raw string"));
            };
            let quote_at = from + q;
            let end = quote_at + 1 + hashes;
            if bytes
                .get(quote_at + 1..end)
                .is_some_and(|h| h.iter().all(|&b| b == b'#'))
            {
                self.pos = end;
                return Ok(self.src[content..quote_at].to_owned());
            }
            from = quote_at + 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    const SCENE: &str = r#"// a scene
(
    run: (duration: Time(0.01), dt: Auto(steps_per_collision: 50), seed: 7),
    materials: { "glass": (density: 2500.0, k_n: 5.91e4, normal_damping: Restitution(0.4), mu_s: 0.5) },
    effects: [Contact, WallContact, Gravity(g: (0.0, 0.0, -9.81))],
    bodies: [ (name: "pair", source: Spheres([ (position: (0.0, 0.0, 0.0), radius: 2.4e-3) ])) ],
)
"#;

    fn path(s: &str) -> Vec<PathSeg> {
        parse_path(s).unwrap_or_else(|e| panic!("bad path {s:?}: {e}"))
    }

    /// Source text of the node at `p` in `src`.
    fn text_at<'a>(src: &'a str, p: &str) -> &'a str {
        let root = parse(src).unwrap();
        let node = root
            .find(&path(p))
            .unwrap_or_else(|| panic!("{p} not found"));
        &src[node.span.start..node.span.end]
    }

    fn set(src: &str, p: &str, value: &str) -> String {
        set_value(src, &path(p), value).unwrap_or_else(|e| panic!("set {p}={value}: {e}"))
    }

    fn set_err(src: &str, p: &str, value: &str) -> String {
        set_value(src, &path(p), value).unwrap_err().message
    }

    fn parse_err(src: &str) -> (String, usize, usize) {
        let e = parse(src).unwrap_err();
        (e.message, e.at.line, e.at.col)
    }

    #[test]
    fn scene_parses_into_expected_shapes() {
        let root = parse(SCENE).unwrap();
        assert_eq!(
            root.field_names(),
            ["run", "materials", "effects", "bodies"]
        );
        let dt = root.find(&path("run.dt")).unwrap();
        assert!(matches!(&dt.kind, NodeKind::Struct { name: Some(n), .. } if n == "Auto"));
        let duration = root.find(&path("run.duration")).unwrap();
        assert!(
            matches!(&duration.kind, NodeKind::Tuple { name: Some(n), items } if n == "Time" && items.len() == 1)
        );
        let effects = root.find(&path("effects")).unwrap();
        let NodeKind::List(items) = &effects.kind else {
            panic!("effects is not a list")
        };
        assert!(matches!(&items[0].kind, NodeKind::Ident(n) if n == "Contact"));
        assert!(matches!(&items[2].kind, NodeKind::Struct { name: Some(n), .. } if n == "Gravity"));
        assert!(matches!(
            &root.find(&path("bodies[0].name")).unwrap().kind,
            NodeKind::Str(s) if s == "pair"
        ));
        // Spans cover exactly the value text.
        assert_eq!(text_at(SCENE, "run.duration"), "Time(0.01)");
        assert_eq!(text_at(SCENE, "run.dt"), "Auto(steps_per_collision: 50)");
        assert_eq!(text_at(SCENE, "effects[2].g[2]"), "-9.81");
        assert_eq!(
            root.span,
            Span {
                start: 11,
                end: SCENE.len() - 1
            }
        );
    }

    #[test]
    fn find_through_structs_lists_maps_and_wrappers() {
        assert_eq!(text_at(SCENE, "run.seed"), "7");
        assert_eq!(text_at(SCENE, "bodies[0].source[0].radius"), "2.4e-3");
        // An index on the newtype `Spheres([...])` addresses the list's items.
        assert_eq!(text_at(SCENE, "bodies.0.source.0.radius"), "2.4e-3");
        assert_eq!(
            text_at(SCENE, "bodies[0].source"),
            "Spheres([ (position: (0.0, 0.0, 0.0), radius: 2.4e-3) ])"
        );
        // String-keyed map, by field or by key.
        assert_eq!(text_at(SCENE, "materials.glass.mu_s"), "0.5");
        assert_eq!(text_at(SCENE, r#"materials["glass"].k_n"#), "5.91e4");
        assert_eq!(text_at(SCENE, "materials[0].density"), "2500.0");
        assert_eq!(
            text_at(SCENE, "materials.glass.normal_damping"),
            "Restitution(0.4)"
        );
        assert_eq!(text_at(SCENE, "materials.glass.normal_damping.0"), "0.4");
        // Named struct form and newtype-around-struct form both resolve.
        assert_eq!(text_at(SCENE, "run.dt.steps_per_collision"), "50");
        let newtype = "(run: (dt: Auto((steps_per_collision: 50))))";
        assert_eq!(text_at(newtype, "run.dt.steps_per_collision"), "50");
        assert_eq!(
            parse(newtype)
                .unwrap()
                .find(&path("run.dt"))
                .unwrap()
                .field_names(),
            ["steps_per_collision"]
        );
        // Ident keys, `Some` wrappers, spaced names, raw identifiers.
        let src = r#"( m: { glass: 1, "glass beads": 2, Fast: Some((x: 3)) }, r#type: Some (4) )"#;
        assert_eq!(text_at(src, "m.glass"), "1");
        assert_eq!(text_at(src, r#"m["glass beads"]"#), "2");
        assert_eq!(text_at(src, "m.Fast.x"), "3");
        assert_eq!(text_at(src, "type"), "Some (4)");
        assert_eq!(text_at(src, "type.0"), "4");
        let root = parse(src).unwrap();
        assert!(root.find(&path("m.sand")).is_none());
        assert!(root.find(&path("m.glass.x")).is_none());
        assert!(root.find(&[PathSeg::Index(0)]).is_none());
        assert_eq!(root.find(&[]).unwrap().span, root.span);
        assert!(parse("[1]").unwrap().field_names().is_empty());
    }

    #[test]
    fn wrapper_is_tried_before_descending() {
        // `[1]` names the wrapper's own item first; only a miss looks inside.
        let src = "(p: Some((10, 20)))";
        assert_eq!(text_at(src, "p[0]"), "(10, 20)");
        assert_eq!(text_at(src, "p[1]"), "20");
        assert_eq!(text_at(src, "p[0][1]"), "20");
        // Deeply nested wrappers resolve without backtracking blow-up.
        let deep = format!("{}1{}", "A(".repeat(120), ")".repeat(120));
        let start = Instant::now();
        assert!(
            parse(&deep)
                .unwrap()
                .find(&vec![PathSeg::Index(1); 100])
                .is_none()
        );
        assert!(start.elapsed() < Duration::from_secs(1));
    }

    #[test]
    fn locate_reports_value_start() {
        assert_eq!(
            locate(SCENE, &path("run")),
            Some(LineCol { line: 3, col: 10 })
        );
        assert_eq!(
            locate(SCENE, &path("run.seed")),
            Some(LineCol { line: 3, col: 74 })
        );
        assert_eq!(
            locate(SCENE, &path("materials.glass.mu_s")),
            Some(LineCol { line: 4, col: 98 })
        );
        assert_eq!(
            locate(SCENE, &path("effects[1]")),
            Some(LineCol { line: 5, col: 24 })
        );
        assert_eq!(
            locate(SCENE, &path("bodies[0].name")),
            Some(LineCol { line: 6, col: 22 })
        );
        assert_eq!(locate(SCENE, &path("bodies[1]")), None);
        assert_eq!(locate("(a: ", &path("a")), None);
    }

    #[test]
    fn line_col_counts_chars_and_handles_crlf() {
        let src = "é😀x\r\n  y\nz";
        assert_eq!(line_col(src, 0), LineCol { line: 1, col: 1 });
        assert_eq!(line_col(src, 2), LineCol { line: 1, col: 2 });
        assert_eq!(line_col(src, 6), LineCol { line: 1, col: 3 });
        // Inside a multi-byte char: the char's own position.
        assert_eq!(line_col(src, 3), LineCol { line: 1, col: 2 });
        assert_eq!(line_col(src, 7), LineCol { line: 1, col: 4 });
        assert_eq!(line_col(src, 11), LineCol { line: 2, col: 3 });
        assert_eq!(line_col(src, 13), LineCol { line: 3, col: 1 });
        assert_eq!(line_col(src, 999), LineCol { line: 3, col: 2 });

        let crlf = "(\r\n  a: 1,\r\n  b: \"ü\",\r\n  c: 3,\r\n)\r\n";
        assert_eq!(locate(crlf, &path("a")), Some(LineCol { line: 2, col: 6 }));
        assert_eq!(locate(crlf, &path("c")), Some(LineCol { line: 4, col: 6 }));
        let (_, line, col) = parse_err("(\r\n  a: \"ü\",\r\n  é: €)");
        assert_eq!((line, col), (3, 6));
    }

    #[test]
    fn set_replaces_scalar_and_keeps_everything_else() {
        let out = set(SCENE, "run.seed", "42");
        assert_eq!(out, SCENE.replace("seed: 7", "seed: 42"));
        let out = set(SCENE, "bodies[0].source[0].radius", "1e-3");
        assert_eq!(out, SCENE.replace("2.4e-3", "1e-3"));
        let out = set(
            SCENE,
            "materials.glass.mu_s",
            "0.25 // trailing comment is dropped",
        );
        assert_eq!(out, SCENE.replace("mu_s: 0.5", "mu_s: 0.25"));
        let out = set(SCENE, "bodies[0].name", r#""pear""#);
        assert_eq!(out, SCENE.replace(r#""pair""#, r#""pear""#));
    }

    #[test]
    fn set_replaces_whole_enum_and_inner_scalar() {
        // A bare scalar replaces just the newtype's item...
        let out = set(SCENE, "run.duration", "0.02");
        assert_eq!(out, SCENE.replace("Time(0.01)", "Time(0.02)"));
        let out = set(SCENE, "materials.glass.normal_damping", "0.9");
        assert_eq!(out, SCENE.replace("Restitution(0.4)", "Restitution(0.9)"));
        // ...a variant replaces the whole value.
        let out = set(SCENE, "run.duration", "Steps(100)");
        assert_eq!(out, SCENE.replace("Time(0.01)", "Steps(100)"));
        let out = set(SCENE, "run.dt", "Fixed(1e-6)");
        assert_eq!(
            out,
            SCENE.replace("Auto(steps_per_collision: 50)", "Fixed(1e-6)")
        );
        let out = set(SCENE, "effects[1]", "Never");
        assert_eq!(out, SCENE.replace("WallContact", "Never"));
        // Through the wrapper to a field of the struct it holds.
        let src = "(dt: Auto((steps_per_collision: 50)))";
        assert_eq!(
            set(src, "dt.steps_per_collision", "20"),
            "(dt: Auto((steps_per_collision: 20)))"
        );
        // The wrapper around a non-scalar is replaced whole.
        assert_eq!(set("(s: Some([1]))", "s", "5"), "(s: 5)");
        assert_eq!(set("(s: Some(1))", "s", "None"), "(s: None)");
        assert_eq!(set("(s: Some(1))", "s", "2"), "(s: Some(2))");
        assert_eq!(set_value("1", &[], "2").unwrap(), "2");
    }

    #[test]
    fn set_inserts_into_multiline_struct() {
        let out = set(SCENE, "gravity", "(0.0, 0.0, -9.81)");
        let expected = SCENE.replace("])) ],\n)", "])) ],\n    gravity: (0.0, 0.0, -9.81),\n)");
        assert_eq!(out, expected);

        let src = "(\n\tname: \"a\",\n\tinner: (\n\t\tx: 1 // the x\n\t),\n)\n";
        assert_eq!(
            set(src, "inner.y", "2"),
            "(\n\tname: \"a\",\n\tinner: (\n\t\tx: 1, // the x\n\t\ty: 2,\n\t),\n)\n"
        );
        let crlf = "(\r\n  a: 1,\r\n)\r\n";
        assert_eq!(set(crlf, "b", "2"), "(\r\n  a: 1,\r\n  b: 2,\r\n)\r\n");
        // Closing paren not on a line of its own.
        let src = "(\n    a: 1,\n    b: 2)";
        assert_eq!(set(src, "c", "3"), "(\n    a: 1,\n    b: 2, c: 3)");
        let src = "(\n    a: 1, /* two\n    lines */ )";
        assert_eq!(
            set(src, "c", "3"),
            "(\n    a: 1, /* two\n    lines */ \n    c: 3,\n)"
        );
    }

    #[test]
    fn set_inserts_into_empty_and_commented_structs() {
        assert_eq!(set("(extra: ())", "extra.x", "1"), "(extra: (x: 1))");
        assert_eq!(set("(extra: Cfg())", "extra.x", "1"), "(extra: Cfg(x: 1))");
        assert_eq!(set("(extra: ( ))", "extra.x", "1"), "(extra: (x: 1 ))");
        assert_eq!(set("()", "x", "1"), "(x: 1)");
        assert_eq!(set("(/* none yet */)", "x", "1"), "(/* none yet */ x: 1)");
        assert_eq!(
            set("(\n    extra: (\n    ),\n)", "extra.x", "1"),
            "(\n    extra: (\n        x: 1,\n    ),\n)"
        );
        assert_eq!(set("(a: 1)", "b", "2"), "(a: 1, b: 2)");
        assert_eq!(set("(a: 1,)", "b", "2"), "(a: 1, b: 2)");
        assert_eq!(set("(a: 1 /* , */)", "b", "2"), "(a: 1 /* , */, b: 2)");
        assert_eq!(set("Cfg(a: 1)", "b", "Some(2)"), "Cfg(a: 1, b: Some(2))");
        // Trailing line comments after the last field, with and without a comma.
        assert_eq!(
            set("(\n    a: 1, // one\n)", "b", "2"),
            "(\n    a: 1, // one\n    b: 2,\n)"
        );
        assert_eq!(
            set("(\n    a: 1 // one\n    // more\n)", "b", "2"),
            "(\n    a: 1, // one\n    // more\n    b: 2,\n)"
        );
        // Only the last segment may be missing.
        assert!(set_value("(a: 1)", &path("b.c"), "1").is_err());
    }

    #[test]
    fn set_inserts_into_maps() {
        let out = set(SCENE, "materials.sand", "(density: 1600.0)");
        assert_eq!(
            out,
            SCENE.replace("mu_s: 0.5) }", r#"mu_s: 0.5), "sand": (density: 1600.0) }"#)
        );
        assert_eq!(
            set("{}", r#"["glass beads"]"#, "1"),
            r#"{"glass beads": 1}"#
        );
        assert_eq!(set("{ }", "a", "1"), r#"{"a": 1 }"#);
        assert_eq!(
            set(r#"{ "q\"": 1 }"#, r#"["a\"b"]"#, "2"),
            r#"{ "q\"": 1, "a\"b": 2 }"#
        );
        // Maps keyed by enum variants keep bare keys.
        assert_eq!(set("{ Fast: 1, }", "Slow", "2"), "{ Fast: 1, Slow: 2 }");
        assert_eq!(
            set("{\n  \"a\": 1,\n}", "b", "2"),
            "{\n  \"a\": 1,\n  \"b\": 2,\n}"
        );
    }

    #[test]
    fn set_errors_say_what_exists() {
        let src = r#"(bodies: [(name: "a", source: File("a.ron"), material: "glass", velocity: (0, 0, 0))])"#;
        assert_eq!(
            set_err(src, "bodies[0].radus.x", "1"),
            r#"no field "radus" in bodies[0]; fields are: name, source, material, velocity"#
        );
        assert_eq!(
            set_err(src, "bodies[3].name", "1"),
            "no index 3 in bodies; the list has 1 item"
        );
        assert_eq!(
            set_err(src, "bodies[3]", "1"),
            "no index 3 in bodies; the list has 1 item"
        );
        assert_eq!(
            set_err(src, "bodies.name", "1"),
            r#"no field "name" in bodies: it is a list of 1 item"#
        );
        assert_eq!(
            set_err(src, "bodies[0].velocity[5]", "1"),
            "no index 5 in bodies[0].velocity; the tuple has 3 items"
        );
        assert_eq!(
            set_err(src, "bodies[0].name.x", "1"),
            r#"no field "x" in bodies[0].name: it is the string "a""#
        );
        assert_eq!(
            set_err(src, "bodies[0].source.x", "1"),
            r#"no field "x" in bodies[0].source: it is the string "a.ron""#
        );
        assert_eq!(
            set_err(src, "bodies[0][1]", "1"),
            "cannot index bodies[0] with [1]: it is a struct with fields: name, source, material, velocity"
        );
        assert_eq!(
            set_err(src, "nope.x", "1"),
            r#"no field "nope" in the top level; fields are: bodies"#
        );
        assert_eq!(
            set_err(SCENE, "materials.sand.mu_s", "1"),
            r#"no key "sand" in materials; keys are: "glass""#
        );
        assert_eq!(
            set_err("(a: ())", "a.b-c", "1"),
            r#"cannot add field "b-c" to a: not a valid field name"#
        );
        assert!(set_err(SCENE, "run.seed", "1 2").contains("not a single RON value"));
        assert!(set_err(SCENE, "run.seed", "").contains("not a single RON value"));
        assert!(set_err(SCENE, "run.seed", "(").contains("unclosed"));
        assert!(set_err("(a: ", "a", "1").starts_with("the scene does not parse: 1:1:"));
    }

    #[test]
    fn set_result_reparses_and_is_minimal() {
        for (p, v) in [
            ("run.seed", "1"),
            ("run.duration", "0.5"),
            ("run.dt", "Fixed(1e-7)"),
            ("run.new_field", "[1, 2]"),
            ("materials.glass.new", "true"),
            ("materials.steel", "(density: 7800.0)"),
            ("effects[2].g", "(0, 0, -1)"),
            ("effects[2].extra", "'x'"),
            ("bodies[0].source[0].radius", "3e-3"),
            ("bodies[0].material", r#""glass""#),
        ] {
            let out = set(SCENE, p, v);
            let root = parse(&out).unwrap();
            assert!(root.find(&path(p)).is_some(), "{p}");
            // The edit is one contiguous change no longer than the new entry.
            let same = |a: &mut dyn Iterator<Item = u8>, b: &mut dyn Iterator<Item = u8>| {
                a.zip(b).take_while(|(x, y)| x == y).count()
            };
            let prefix = same(&mut SCENE.bytes(), &mut out.bytes());
            let suffix = same(&mut SCENE.bytes().rev(), &mut out.bytes().rev());
            let changed = out.len().saturating_sub(prefix + suffix);
            assert!(changed <= p.len() + v.len() + 8, "{p}: {out}");
        }
    }

    #[test]
    fn parse_errors_have_positions() {
        assert_eq!(
            parse_err("(a: 1,\n b: \"x)"),
            ("unterminated string".into(), 2, 5)
        );
        assert_eq!(
            parse_err("(a: 1"),
            (
                "unclosed `(`: no matching `)` before the end of input".into(),
                1,
                1
            )
        );
        assert_eq!(
            parse_err("[\n  1,\n  (a: [2, 3"),
            (
                "unclosed `[`: no matching `]` before the end of input".into(),
                3,
                7
            )
        );
        assert_eq!(
            parse_err("{ \"a\": 1 "),
            (
                "unclosed `{`: no matching `}` before the end of input".into(),
                1,
                1
            )
        );
        assert_eq!(
            parse_err("(a: 1; b: 2)"),
            ("expected `,` or `)`, found ';'".into(), 1, 6)
        );
        assert_eq!(
            parse_err("(a: 1, 2)"),
            ("expected a field name, found '2'".into(), 1, 8)
        );
        assert_eq!(
            parse_err("(1, a: 2)"),
            ("expected `,` or `)`, found ':'".into(), 1, 6)
        );
        assert_eq!(
            parse_err("x /* a /* b */"),
            ("unterminated block comment".into(), 1, 3)
        );
        assert_eq!(
            parse_err("[1] 2"),
            ("unexpected '2' after the end of the value".into(), 1, 5)
        );
        assert_eq!(
            parse_err(""),
            ("expected a value, found end of input".into(), 1, 1)
        );
        assert_eq!(
            parse_err("  // only a comment\n"),
            ("expected a value, found end of input".into(), 2, 1)
        );
        assert_eq!(
            parse_err("(a: ~)"),
            ("expected a value, found '~'".into(), 1, 5)
        );
        assert_eq!(
            parse_err("\"a\\qb\""),
            ("unknown escape `\\q`".into(), 1, 3)
        );
        assert_eq!(
            parse_err("'ab'"),
            (
                "unterminated character literal: expected one character and a closing `'`".into(),
                1,
                1
            )
        );
        assert_eq!(
            parse_err("r##\"x\"#"),
            ("unterminated raw string".into(), 1, 1)
        );
        assert_eq!(
            parse_err("(€: 1)"),
            ("expected a value, found '€'".into(), 1, 2)
        );
        assert_eq!(parse_err("[1 .. 2]").0, "expected `,` or `]`, found '.'");
        assert_eq!(
            parse_err("(a: 1..=)").0,
            "expected a number after `..=`, found ')'"
        );
        assert_eq!(parse_err("[1..2..3]").0, "expected `,` or `]`, found '.'");
        assert_eq!(parse_err("[1..\"a\"]").0, "expected `,` or `]`, found '\"'");
        assert_eq!(parse_err("\"\\/\"").0, "unknown escape `\\/`");
        assert_eq!(
            parse_err("\"\\u0041\"").0,
            "unicode escapes are written `\\u{...}`"
        );
        assert_eq!(
            parse_err("\"\\u{d800}\"").0,
            "invalid unicode escape 0xd800"
        );
        assert_eq!(
            parse_err("\"\\xff\"").0,
            "`\\x` escapes in this string are not valid UTF-8"
        );
        assert_eq!(
            parse_err("'\\xff'").0,
            "invalid escape in character literal"
        );
        assert_eq!(parse_err("b'é'").0, "a byte literal must be ASCII");
        for bad in ["-_1", "0x_1", "1usize", "1.0e", "0b2", "-info"] {
            assert!(parse(bad).is_err(), "{bad}");
        }
        assert_eq!(
            parse_err("1.2.3"),
            ("unexpected '.' after the end of the value".into(), 1, 4)
        );
        assert_eq!(
            parse_err("12abc"),
            ("malformed number `12abc`".into(), 1, 1)
        );
        assert_eq!(parse_err("[-]").0, "malformed number `-]`");
        assert_eq!(parse_err("0x"), ("malformed number `0x`".into(), 1, 1));
        assert_eq!(
            parse_err("#[enable(x)] 1"),
            (
                "expected `!` after `#` (attributes look like `#![enable(...)]`), found '['".into(),
                1,
                2
            )
        );
    }

    #[test]
    fn depth_is_limited() {
        for (open, close) in [
            ("[", "]"),
            ("(", ")"),
            ("{1:", "}"),
            ("Some(", ")"),
            ("(a:", ")"),
        ] {
            let ok = format!("{}1{}", open.repeat(MAX_DEPTH), close.repeat(MAX_DEPTH));
            assert!(parse(&ok).is_ok(), "{open}");
            let deep = format!(
                "{}1{}",
                open.repeat(MAX_DEPTH + 1),
                close.repeat(MAX_DEPTH + 1)
            );
            assert_eq!(
                parse(&deep).unwrap_err().message,
                "nesting deeper than 128 levels"
            );
            let huge = open.repeat(200_000);
            assert!(parse(&huge).is_err());
        }
    }

    #[test]
    fn lexes_ron_literals() {
        let src = r##"#![enable(implicit_some, unwrap_newtypes)]
        #![enable(unwrap_variant_newtypes,)]
        /* outer /* nested */ still comment */
        (
            ints: [1, -2, +3, 1_000, 0x1F, 0o17, 0b1010, 7u8, 0xFF_u8],
            floats: [-2.5e-3, 1e5, 2.5E+3, .5, 1., 1.0f32, inf, -inf, +inf, NaN, -NaN],
            strs: ["a\"b\\c\n\t\r\0\u{1F600}\x41\xc3\xa9", r"raw \n", r#"with "quotes""#, b"bytes\xff", br#"rb"#, "multi
line", "cont\
              inued"],
            chars: ['a', '\'', '\u{e9}', 'é', '\x41', '\n', '''],
            bytes: [b'x', b'\xff', b'\n'],
            bools: (true, false),
            r#type: r#match,
            unit: (),
            named_unit: Cfg,
            empty_named: Cfg(),
            nested: Some(Some(None)),
            map: { 1: 'a', true: "b", (1, 2): [], },
        )
        "##;
        let root = parse(src).unwrap_or_else(|e| panic!("{e}"));
        let texts = |p: &str| -> Vec<String> {
            let node = root.find(&path(p)).unwrap();
            let (NodeKind::List(items) | NodeKind::Tuple { items, .. }) = &node.kind else {
                panic!("{p}")
            };
            items
                .iter()
                .map(|n| src[n.span.start..n.span.end].to_owned())
                .collect()
        };
        assert_eq!(
            texts("ints"),
            [
                "1", "-2", "+3", "1_000", "0x1F", "0o17", "0b1010", "7u8", "0xFF_u8"
            ]
        );
        assert_eq!(
            texts("floats"),
            [
                "-2.5e-3", "1e5", "2.5E+3", ".5", "1.", "1.0f32", "inf", "-inf", "+inf", "NaN",
                "-NaN"
            ]
        );
        for n in ["ints", "floats"] {
            let NodeKind::List(items) = &root.find(&path(n)).unwrap().kind else {
                panic!()
            };
            assert!(items.iter().all(|i| matches!(i.kind, NodeKind::Number(_))));
        }
        let strs: Vec<String> = match &root.find(&path("strs")).unwrap().kind {
            NodeKind::List(items) => items
                .iter()
                .map(|n| match &n.kind {
                    NodeKind::Str(s) => s.clone(),
                    k => panic!("{k:?}"),
                })
                .collect(),
            _ => panic!(),
        };
        assert_eq!(
            strs,
            [
                "a\"b\\c\n\t\r\0😀Aé",
                r"raw \n",
                r#"with "quotes""#,
                "bytes\u{fffd}",
                "rb",
                "multi\nline",
                "continued"
            ]
        );
        let chars: Vec<char> = match &root.find(&path("chars")).unwrap().kind {
            NodeKind::List(items) => items
                .iter()
                .map(|n| match n.kind {
                    NodeKind::Char(c) => c,
                    ref k => panic!("{k:?}"),
                })
                .collect(),
            _ => panic!(),
        };
        assert_eq!(chars, ['a', '\'', 'é', 'é', 'A', '\n', '\'']);
        assert_eq!(texts("bytes"), ["b'x'", "b'\\xff'", "b'\\n'"]);
        assert!(matches!(
            root.find(&path("bytes[0]")).unwrap().kind,
            NodeKind::Number(_)
        ));
        assert!(matches!(
            root.find(&path("bools.1")).unwrap().kind,
            NodeKind::Bool(false)
        ));
        assert!(
            matches!(&root.find(&path("type")).unwrap().kind, NodeKind::Ident(n) if n == "match")
        );
        assert!(
            matches!(&root.find(&path("unit")).unwrap().kind, NodeKind::Tuple { name: None, items } if items.is_empty())
        );
        assert!(
            matches!(&root.find(&path("named_unit")).unwrap().kind, NodeKind::Ident(n) if n == "Cfg")
        );
        assert!(
            matches!(&root.find(&path("empty_named")).unwrap().kind, NodeKind::Tuple { name: Some(n), items } if n == "Cfg" && items.is_empty())
        );
        assert_eq!(text_at(src, "nested"), "Some(Some(None))");
        assert!(
            matches!(&root.find(&path("nested.0.0")).unwrap().kind, NodeKind::Ident(n) if n == "None")
        );
        // A digit segment is an index; the numeric key needs quoting.
        assert_eq!(text_at(src, "map.1"), "\"b\"");
        assert_eq!(text_at(src, r#"map["1"]"#), "'a'");
        assert_eq!(text_at(src, "map.true"), "\"b\"");
        assert_eq!(text_at(src, "map[2]"), "[]");
        let field = match &root.kind {
            NodeKind::Struct { fields, .. } => &fields[6],
            _ => panic!(),
        };
        assert_eq!(&src[field.name_span.start..field.name_span.end], "r#type");
        assert_eq!(parse("\u{feff} 1").unwrap().span, Span { start: 4, end: 5 });
    }

    #[test]
    fn ranges_attributes_and_unicode_identifiers() {
        let src = r#"#![type = "sinter::Scene"]
#![schema = "scene.schema"] #![enable(implicit_some,)]
(
    r: 1..2, ri: 1e-3..=2e-3, from: 0.., to: ..5, toi: ..=5, full: ..,
    neg: -1.5..-0.5, open: 0.0..inf, bytes: b'a'..b'z', nan: NaN..,
    dichte_ρ: 2500.0, r#a-b: 1, r#type: r#x.y,
)"#;
        let root = parse(src).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(text_at(src, "r"), "1..2");
        assert_eq!(text_at(src, "r.start"), "1");
        assert_eq!(text_at(src, "ri.end"), "2e-3");
        assert_eq!(text_at(src, "from.start"), "0");
        assert_eq!(text_at(src, "toi.end"), "5");
        assert_eq!(text_at(src, "neg.end"), "-0.5");
        assert_eq!(text_at(src, "open.end"), "inf");
        assert_eq!(text_at(src, "bytes.end"), "b'z'");
        assert_eq!(text_at(src, "nan"), "NaN..");
        assert!(root.find(&path("from.end")).is_none());
        assert!(root.find(&path("full.start")).is_none());
        assert!(matches!(
            root.find(&path("ri")).unwrap().kind,
            NodeKind::Range {
                inclusive: true,
                ..
            }
        ));
        assert!(matches!(
            root.find(&path("full")).unwrap().kind,
            NodeKind::Range {
                start: None,
                end: None,
                inclusive: false
            }
        ));
        assert_eq!(text_at(src, "dichte_ρ"), "2500.0");
        assert_eq!(text_at(src, r#"["a-b"]"#), "1");
        assert!(
            matches!(&root.find(&path("type")).unwrap().kind, NodeKind::Ident(n) if n == "x.y")
        );
        assert_eq!(display_path(&path("dichte_ρ")), "dichte_ρ");

        let out = set(src, "r.end", "3");
        assert_eq!(out, src.replace("r: 1..2", "r: 1..3"));
        let out = set(src, "full", "0.1..0.2");
        assert_eq!(out, src.replace("full: ..,", "full: 0.1..0.2,"));
        assert_eq!(
            set_err(src, "from.end", "1"),
            r#"no field "end" in from: it is the range 0.."#
        );
    }

    #[test]
    fn paths_parse_and_display() {
        use PathSeg::{Field, Index, Key};
        let f = |s: &str| Field(s.to_owned());
        let k = |s: &str| Key(s.to_owned());
        assert_eq!(path("run.dt"), [f("run"), f("dt")]);
        assert_eq!(
            path("bodies[0].radius"),
            [f("bodies"), Index(0), f("radius")]
        );
        assert_eq!(
            path("bodies.0.radius"),
            [f("bodies"), Index(0), f("radius")]
        );
        assert_eq!(
            path("materials.glass.mu_s"),
            [f("materials"), f("glass"), f("mu_s")]
        );
        assert_eq!(
            path(r#"materials["glass beads"].mu_s"#),
            [f("materials"), k("glass beads"), f("mu_s")]
        );
        assert_eq!(
            path(r#"m[ "a\"]" ][ 2 ][k]"#),
            [f("m"), k("a\"]"), Index(2), k("k")]
        );
        assert_eq!(path("[1][2]"), [Index(1), Index(2)]);
        assert_eq!(path("r#type.glass-beads"), [f("type"), f("glass-beads")]);
        for bad in [
            "",
            "a..b",
            "a.",
            ".a",
            "a[",
            "a[x",
            "a[\"x]",
            "a[-1]",
            "a]",
            "a b",
            "a[99999999999999999999999]",
            "a.99999999999999999999999",
        ] {
            assert!(parse_path(bad).is_err(), "{bad:?} should not parse");
        }
        assert_eq!(
            display_path(&[f("bodies"), Index(0), f("source"), f("radius")]),
            "bodies[0].source.radius"
        );
        assert_eq!(
            display_path(&[f("materials"), k("glass")]),
            "materials.glass"
        );
        assert_eq!(
            display_path(&[f("materials"), k("glass beads")]),
            r#"materials["glass beads"]"#
        );
        assert_eq!(display_path(&[k("a\"\n"), Index(3)]), r#"["a\"\n"][3]"#);
        assert_eq!(display_path(&[]), "");
        for p in [
            vec![
                f("materials"),
                k("glass beads"),
                Index(1),
                k("x\\y\"z"),
                k("0"),
                k("é ü"),
            ],
            vec![Index(0), k("")],
        ] {
            assert_eq!(parse_path(&display_path(&p)).unwrap(), p);
        }
    }

    /// Tiny deterministic PRNG so the fuzz loop needs no crates and is reproducible.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0
        }
        fn below(&mut self, n: usize) -> usize {
            (self.next() % n as u64) as usize
        }
    }

    const PIECES: &[&str] = &[
        "(", ")", "[", "]", "{", "}", ",", ":", "\"", "'", "r#", "#", "#![", "/*", "*/", "//",
        "\n", " ", "\r\n", "a", "Some", "None", "1", "-", "+", ".", "e", "0x", "\\", "\\u{", "é",
        "😀", "b", "r", "inf", "true", "!", "_", "9", "x:", "Time(", "br\"",
    ];

    fn random_input(rng: &mut Rng) -> String {
        let mut s = String::new();
        for _ in 0..rng.below(40) {
            if rng.below(8) == 0 {
                s.push(char::from_u32(rng.next() as u32 % 0x11_0000).unwrap_or('\u{fffd}'));
            } else {
                s.push_str(PIECES[rng.below(PIECES.len())]);
            }
        }
        s
    }

    fn mutate(rng: &mut Rng, src: &str) -> String {
        let mut s = src.to_owned();
        for _ in 0..=rng.below(3) {
            let mut at = rng.below(s.len() + 1);
            while !s.is_char_boundary(at) {
                at -= 1;
            }
            match rng.below(4) {
                0 => s.truncate(at),
                1 => s.insert_str(at, PIECES[rng.below(PIECES.len())]),
                2 => {
                    let mut end = (at + rng.below(8)).min(s.len());
                    while !s.is_char_boundary(end) {
                        end += 1;
                    }
                    s.replace_range(at..end, "");
                }
                _ => {
                    let mut end = (at + 1).min(s.len());
                    while !s.is_char_boundary(end) {
                        end += 1;
                    }
                    s.replace_range(at..end, PIECES[rng.below(PIECES.len())]);
                }
            }
        }
        s
    }

    fn exercise(rng: &mut Rng, src: &str) {
        let start = Instant::now();
        let parsed = parse(src);
        assert!(
            start.elapsed() < Duration::from_millis(200),
            "slow parse of {src:?}"
        );
        let paths = [
            "run.seed",
            "run.duration",
            "a",
            "bodies[0].new",
            "materials.x",
            "m[0]",
            "x.y",
        ];
        let p = path(paths[rng.below(paths.len())]);
        let _ = locate(src, &p);
        if let Ok(root) = &parsed {
            let _ = root.find(&p);
            let _ = root.field_names();
            let value = ["1", "Time(2)", "(a: 1)", "\"s\""][rng.below(4)];
            if let Ok(out) = set_value(src, &p, value) {
                assert!(parse(&out).is_ok(), "set produced unparsable {out:?}");
            }
        }
        if let Err(e) = &parsed {
            assert!(e.at.line >= 1 && e.at.col >= 1);
        }
        let _ = parse_path(src);
    }

    #[test]
    fn fuzz_never_panics() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        for _ in 0..20_000 {
            let input = random_input(&mut rng);
            exercise(&mut rng, &input);
        }
        for _ in 0..20_000 {
            let input = mutate(&mut rng, SCENE);
            exercise(&mut rng, &input);
        }
        // Every truncation of the scene, at each char boundary.
        for end in (0..=SCENE.len()).filter(|&i| SCENE.is_char_boundary(i)) {
            exercise(&mut rng, &SCENE[..end]);
        }
    }

    #[test]
    fn parse_is_linear_on_pathological_input() {
        let n = 100_000;
        let inputs = [
            format!(
                "[{}]",
                "(a: [1, \"x\", /* c */ Some(2.5e3)]),".repeat(n / 10)
            ),
            "/*".repeat(n),
            format!("r{}\"{}", "#".repeat(n), "\"#".repeat(n)),
            format!("[{}", "A         ,".repeat(n / 10)),
            format!(
                "[{}]",
                "(/* long comment before a field */ a: 1),".repeat(n / 10)
            ),
            "\"\\".repeat(n),
            format!("[{}", "Some(".repeat(100) + &"),".repeat(100)).repeat(n / 1000),
            "(a:".repeat(n),
            " ".repeat(n * 10),
            "//".repeat(n) + "\n1",
        ];
        for input in &inputs {
            let start = Instant::now();
            let _ = parse(input);
            assert!(
                start.elapsed() < Duration::from_secs(2),
                "slow on input starting {:?}",
                &input[..20.min(input.len())]
            );
        }
    }
}
