//! Field paths: `bodies[0].radius`, `materials["glass beads"].mu_s`.

use super::lex::{ident_len, is_ident, quote, raw_ident_len};
use super::parser::Parser;
use super::{LineCol, PathSeg, line_col, parse};

/// Why a field path does not parse; columns count characters from 1.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PathError {
    #[error("empty path")]
    Empty,
    #[error("path `{path}` ends with `.`")]
    TrailingDot { path: String },
    #[error("empty segment in path `{path}` at column {col}")]
    EmptySegment { path: String, col: usize },
    #[error("unexpected {c:?} in path `{path}` at column {col}")]
    Unexpected { path: String, c: char, col: usize },
    #[error("index {index} in path `{path}` is too large")]
    IndexTooLarge { index: String, path: String },
    /// A `["quoted key"]` that is not a valid RON string.
    #[error("in path `{path}` at column {col}: {message}")]
    BadKey {
        path: String,
        col: usize,
        message: String,
    },
    #[error(
        "expected an index, a \"quoted key\" or a name after `[` in path `{path}` at column {col}"
    )]
    BadBracket { path: String, col: usize },
    #[error("expected `]` in path `{path}` at column {col}")]
    Unclosed { path: String, col: usize },
}

/// Parses `run.dt`, `bodies[0].radius`, `bodies.0.radius`, `materials.glass.mu_s` or
/// `materials["glass beads"].mu_s`. Dotted segments may hold any char but `.[]"'=` and
/// whitespace, so `materials.glass-beads` works for map keys without quoting.
pub fn parse_path(s: &str) -> Result<Vec<PathSeg>, PathError> {
    if s.is_empty() {
        return Err(PathError::Empty);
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
                let path = s.to_owned();
                return Err(match s[i..].chars().next() {
                    None => PathError::TrailingDot { path },
                    Some('.') => PathError::EmptySegment { path, col: col(i) },
                    Some(c) => PathError::Unexpected {
                        path,
                        c,
                        col: col(i),
                    },
                });
            }
            segs.push(if name.bytes().all(|b| b.is_ascii_digit()) {
                PathSeg::Index(name.parse().map_err(|_| PathError::IndexTooLarge {
                    index: name.to_owned(),
                    path: s.to_owned(),
                })?)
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
                return Err(PathError::Unexpected {
                    path: s.to_owned(),
                    c,
                    col: col(i),
                });
            }
        }
    }
}

/// Parses `[3]`, `["key"]` or `[key]` starting at the `[` at `start`; returns the offset
/// just past the `]`.
pub(super) fn parse_bracket(
    s: &str,
    start: usize,
    segs: &mut Vec<PathSeg>,
) -> Result<usize, PathError> {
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
            let key = p.string(false).map_err(|e| PathError::BadKey {
                path: s.to_owned(),
                col: e.at.col,
                message: e.message,
            })?;
            segs.push(PathSeg::Key(key));
            i = p.pos;
        }
        Some(b) if b.is_ascii_digit() => {
            let len = bytes[i..].iter().take_while(|b| b.is_ascii_digit()).count();
            let digits = &s[i..i + len];
            let index = digits.parse().map_err(|_| PathError::IndexTooLarge {
                index: digits.to_owned(),
                path: s.to_owned(),
            })?;
            segs.push(PathSeg::Index(index));
            i += len;
        }
        _ if ident_len(&s[i..]) > 0 => {
            let len = ident_len(&s[i..]);
            segs.push(PathSeg::Key(s[i..i + len].to_owned()));
            i += len;
        }
        _ => {
            return Err(PathError::BadBracket {
                path: s.to_owned(),
                col: col(i),
            });
        }
    }
    i = skip_spaces(i);
    if bytes.get(i) != Some(&b']') {
        return Err(PathError::Unclosed {
            path: s.to_owned(),
            col: col(i),
        });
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
