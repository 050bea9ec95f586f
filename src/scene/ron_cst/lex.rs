//! Identifier and string-literal rules shared by the parser, paths and edits.

use std::fmt::Write as _;

/// A RON string literal for `s`.
pub(super) fn quote(s: &str) -> String {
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

pub(super) fn is_ident(s: &str) -> bool {
    !s.is_empty() && ident_len(s) == s.len()
}

/// Byte length of the standard identifier at the start of `s` (0 if there is none).
pub(super) fn ident_len(s: &str) -> usize {
    let mut chars = s.char_indices();
    match chars.next() {
        Some((_, c)) if is_xid_start(c) => chars
            .find(|&(_, c)| !is_xid_continue(c))
            .map_or(s.len(), |(i, _)| i),
        _ => 0,
    }
}

/// Byte length of the part after `r#` of a raw identifier, which may also hold `.+-`.
pub(super) fn raw_ident_len(s: &str) -> usize {
    s.char_indices()
        .find(|&(_, c)| !(is_xid_continue(c) || matches!(c, '.' | '+' | '-')))
        .map_or(s.len(), |(i, _)| i)
}

// `ron` uses the Unicode XID sets; std has no tables for them, so Alphabetic and
// Alphanumeric plus the combining-mark blocks stand in. They agree on every identifier a
// scene file is likely to hold.
pub(super) fn is_xid_start(c: char) -> bool {
    c.is_ascii_alphabetic() || c == '_' || (!c.is_ascii() && c.is_alphabetic())
}

pub(super) fn is_xid_continue(c: char) -> bool {
    c.is_ascii_alphanumeric()
        || c == '_'
        || (!c.is_ascii()
            && (c.is_alphanumeric()
                || matches!(c, '\u{300}'..='\u{36f}' | '\u{1ab0}'..='\u{1aff}'
                    | '\u{1dc0}'..='\u{1dff}' | '\u{20d0}'..='\u{20ff}' | '\u{fe20}'..='\u{fe2f}')))
}

pub(super) fn is_indent(s: &str) -> bool {
    s.bytes().all(|b| b == b' ' || b == b'\t')
}
