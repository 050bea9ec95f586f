//! `--set path=value`: splice one value into the scene text, or add a missing field.

use super::lex::{is_ident, is_indent, quote};
use super::parser::{Parser, parse_document};
use super::{Node, NodeKind, PathSeg, SetError, Span, display_path, parse};

/// Returns `src` with the value at `path` replaced by `value` (or added, if only the last
/// field or map key is missing). Everything else stays byte-identical.
///
/// A bare scalar aimed at a newtype holding a scalar replaces only the inner value, so
/// `run.duration=0.02` turns `Time(0.01)` into `Time(0.02)` while `run.duration=Steps(100)`
/// replaces the variant. Errors name the longest prefix of `path` that exists and what is
/// there.
pub fn set_value(src: &str, path: &[PathSeg], value: &str) -> Result<String, SetError> {
    set_value_with(src, path, value, None)
}

/// [`set_value`], creating missing blocks on the way: where `defaults` (the
/// same document with every defaulted field written out, as serde writes it
/// back) has an unnamed struct, a missing field of that name is added with
/// the rest of the path inside it, so `output.vtk=true` on a scene without
/// `output` adds `output: (vtk: true)`. Options, maps, enums and lists are
/// never invented: their shape is not known.
pub fn set_value_with(
    src: &str,
    path: &[PathSeg],
    value: &str,
    defaults: Option<&Node>,
) -> Result<String, SetError> {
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
        Resolved::Missing { container, matched }
            if defaults.is_some_and(|d| creatable(d, path, matched)) =>
        {
            // `a.b.c=v` with `a` missing: add `a: (b: (c: v))`.
            let mut nested = new_text.to_string();
            for seg in path[matched + 1..].iter().rev() {
                if let PathSeg::Field(name) | PathSeg::Key(name) = seg {
                    nested = format!("({name}: {nested})");
                }
            }
            insert(src, &path[..=matched], container, &nested)?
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

pub(super) enum Resolved<'n> {
    Found(&'n Node),
    /// `path[matched]` does not exist in `container`.
    Missing {
        container: &'n Node,
        matched: usize,
    },
}

pub(super) fn resolve<'n>(root: &'n Node, path: &[PathSeg]) -> Resolved<'n> {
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
pub(super) fn insert(
    src: &str,
    path: &[PathSeg],
    container: &Node,
    value: &str,
) -> Result<String, SetError> {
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
pub(super) fn insert_entry(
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
pub(super) fn splice(src: &str, edits: &[(Span, &str)]) -> String {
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
pub(super) fn open_delim(src: &str, node: &Node) -> usize {
    let mut p = Parser::new(src);
    p.pos = node.span.start;
    if p.peek() != Some(b'(') {
        let _ = p.ident();
        let _ = p.skip_trivia();
    }
    p.pos
}

pub(super) fn missing_message(
    src: &str,
    path: &[PathSeg],
    matched: usize,
    container: &Node,
) -> String {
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

pub(super) fn describe(src: &str, node: &Node) -> String {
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
pub(super) fn text_of(src: &str, node: &Node) -> String {
    const MAX: usize = 40;
    let text = src.get(node.span.start..node.span.end).unwrap_or("");
    if text.chars().count() > MAX {
        let cut: String = text.chars().take(MAX).collect();
        format!("{cut}…")
    } else {
        text.to_owned()
    }
}

pub(super) fn count(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

pub(super) fn display_or_top(path: &[PathSeg]) -> String {
    if path.is_empty() {
        "the top level".to_owned()
    } else {
        display_path(path)
    }
}

/// Whether every segment of `path` from `matched` on is a field name and
/// each missing block before the last is an unnamed struct in `defaults`.
fn creatable(defaults: &Node, path: &[PathSeg], matched: usize) -> bool {
    path[matched..]
        .iter()
        .all(|s| matches!(s, PathSeg::Field(n) | PathSeg::Key(n) if is_ident(n)))
        && (matched..path.len() - 1).all(|k| {
            matches!(
                defaults.find(&path[..=k]).map(|n| &n.kind),
                Some(NodeKind::Struct { name: None, .. })
            )
        })
}

/// Fields a `--set` of a whole struct drops: those the text's struct at
/// `path` has and `value` (also a struct) does not, with the first field
/// `value` keeps (for a hint). None when nothing is dropped.
pub fn dropped_fields(
    src: &str,
    path: &[PathSeg],
    value: &str,
) -> Option<(Vec<String>, Option<String>)> {
    let root = parse(src).ok()?;
    let old = root.find(path)?;
    let new = parse_document(value, false).ok()?;
    let (NodeKind::Struct { fields: of, .. }, NodeKind::Struct { fields: nf, .. }) =
        (&old.kind, &new.kind)
    else {
        return None;
    };
    let dropped: Vec<String> = of
        .iter()
        .filter(|f| !nf.iter().any(|g| g.name == f.name))
        .map(|f| f.name.clone())
        .collect();
    (!dropped.is_empty()).then(|| (dropped, nf.first().map(|f| f.name.clone())))
}
