//! The recursive-descent parser.

use super::lex::{ident_len, is_xid_continue, is_xid_start, raw_ident_len};
use super::{CstError, Field, MAX_DEPTH, NUMBER_SUFFIXES, Node, NodeKind, Span, line_col};

pub(super) fn parse_document(src: &str, attributes: bool) -> Result<Node, CstError> {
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
pub(super) struct Parser<'a> {
    pub(super) src: &'a str,
    pub(super) pos: usize,
    pub(super) depth: usize,
    /// Innermost unclosed delimiter, so that running out of input inside a container is
    /// reported where the container was opened, not at the end of the file.
    pub(super) open: Option<usize>,
}

impl<'a> Parser<'a> {
    pub(super) fn new(src: &'a str) -> Self {
        Parser {
            src,
            pos: 0,
            depth: 0,
            open: None,
        }
    }

    pub(super) fn bytes(&self) -> &'a [u8] {
        self.src.as_bytes()
    }

    pub(super) fn rest(&self) -> &'a str {
        self.src.get(self.pos..).unwrap_or("")
    }

    pub(super) fn peek(&self) -> Option<u8> {
        self.bytes().get(self.pos).copied()
    }

    pub(super) fn peek_at(&self, offset: usize) -> Option<u8> {
        self.bytes().get(self.pos + offset).copied()
    }

    pub(super) fn current_char(&self) -> Option<char> {
        self.rest().chars().next()
    }

    pub(super) fn error(&self, at: usize, message: impl Into<String>) -> CstError {
        CstError {
            message: message.into(),
            at: line_col(self.src, at),
        }
    }

    pub(super) fn found(&self) -> String {
        match self.current_char() {
            Some(c) => format!("{c:?}"),
            None => "end of input".to_owned(),
        }
    }

    pub(super) fn expected(&self, what: &str) -> CstError {
        if self.pos >= self.src.len()
            && let Some(open) = self.open
        {
            return self.unclosed(open);
        }
        self.error(self.pos, format!("expected {what}, found {}", self.found()))
    }

    pub(super) fn unclosed(&self, open: usize) -> CstError {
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

    pub(super) fn expect(&mut self, byte: u8, what: &str) -> Result<(), CstError> {
        if self.peek() == Some(byte) {
            self.pos += 1;
            Ok(())
        } else {
            Err(self.expected(what))
        }
    }

    pub(super) fn skip_trivia(&mut self) -> Result<(), CstError> {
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

    pub(super) fn block_comment(&mut self) -> Result<(), CstError> {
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
    pub(super) fn attributes(&mut self) -> Result<(), CstError> {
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

    pub(super) fn value(&mut self) -> Result<Node, CstError> {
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
    pub(super) fn atom(&mut self) -> Result<Node, CstError> {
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
    pub(super) fn range(&mut self, start: usize, from: Option<Node>) -> Result<Node, CstError> {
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
    pub(super) fn container(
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
    pub(super) fn parens(&mut self, start: usize, name: Option<String>) -> Result<Node, CstError> {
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
    pub(super) fn field_ahead(&mut self) -> bool {
        let saved = self.pos;
        self.pos += 1;
        let found = self.skip_trivia().is_ok()
            && self.ident().is_some()
            && self.skip_trivia().is_ok()
            && self.peek() == Some(b':');
        self.pos = saved;
        found
    }

    pub(super) fn field(&mut self) -> Result<Field, CstError> {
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
    pub(super) fn ident(&mut self) -> Option<(String, bool)> {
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

    pub(super) fn ident_value(&mut self, start: usize) -> Result<Node, CstError> {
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
    pub(super) fn number(&mut self) -> Result<(), CstError> {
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
    pub(super) fn string(&mut self, byte_string: bool) -> Result<String, CstError> {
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
    pub(super) fn escape(&mut self, open: usize, out: &mut Vec<u8>) -> Result<(), CstError> {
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

    pub(super) fn hex_digits(
        &mut self,
        min: usize,
        max: usize,
        at: usize,
    ) -> Result<u32, CstError> {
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
    pub(super) fn char_lit(&mut self, byte: bool) -> Result<char, CstError> {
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
    pub(super) fn raw_string_ahead(&self, offset: usize) -> bool {
        let rest = self.bytes().get(self.pos + offset..).unwrap_or(&[]);
        let hashes = rest.iter().take_while(|&&b| b == b'#').count();
        rest.get(hashes) == Some(&b'"')
    }

    /// `r#"..."#` with the `r` at `pos`; `start` is the literal's start (the `b` of `br"`).
    pub(super) fn raw_string(&mut self, start: usize) -> Result<String, CstError> {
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
