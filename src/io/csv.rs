//! The one reader for the CSV files sinter reads back: its own outputs
//! (`particles.csv`, `bonds.csv`, `walls.csv`, `snapshots.csv`,
//! `energy.csv`, `sweep.csv`, `bonds_broken.csv`) and hand-written tables
//! such as the experiment's fragment list.
//!
//! The `csv` crate does the parsing (RFC 4180 quoting as `sinter sweep`
//! writes it, CRLF, a spreadsheet's byte-order mark, blank lines); this
//! module adds what every caller needs on top of it and used to write by
//! hand: columns found by header name, each record's 1-based line number,
//! and errors that name the file, the line and the column. Every field is
//! trimmed. Numbers are parsed with Rust's own `FromStr`, which reads the
//! shortest round-trip form the writers print back to the very same bits.

use std::path::{Path, PathBuf};
use std::str::FromStr;

use thiserror::Error;

/// What can be wrong with a CSV file. Every variant names the file, and
/// where there is one, the 1-based line and the column.
#[derive(Debug, Error)]
pub enum CsvError {
    /// The file could not be read.
    #[error("{}: {}", path.display(), if source.kind() == std::io::ErrorKind::NotFound { "file not found".to_string() } else { source.to_string() })]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Nothing but blank (or comment) lines.
    #[error("{}: empty file: no header line", path.display())]
    Empty { path: PathBuf },
    /// The bytes are not CSV the parser can read (e.g. not UTF-8).
    #[error("{}:{line}: {message}", path.display())]
    Malformed {
        path: PathBuf,
        line: usize,
        message: String,
    },
    /// A record with a different number of fields than the header, in a
    /// file read with [`Options::same_width`].
    #[error("{}:{line}: {found} fields, but the header has {expected} ({header})", path.display())]
    Width {
        path: PathBuf,
        line: usize,
        found: usize,
        expected: usize,
        /// The header's column names, comma-separated.
        header: String,
    },
    /// The header has no column of this name.
    #[error("{}:{line}: no column `{name}` (columns: {columns})", path.display())]
    MissingColumn {
        path: PathBuf,
        /// Line of the header.
        line: usize,
        name: String,
        /// The header's column names, comma-separated.
        columns: String,
    },
    /// A record too short to reach a column.
    #[error("{}:{line}: row has {found} fields but `{column}` is field {needed}", path.display())]
    MissingField {
        path: PathBuf,
        line: usize,
        column: String,
        found: usize,
        /// 1-based position of the column.
        needed: usize,
    },
    /// A field that does not parse as what the column holds.
    #[error("{}:{line}: `{column}` = `{text}` is not {expected}", path.display())]
    Parse {
        path: PathBuf,
        line: usize,
        column: String,
        text: String,
        /// What the column should hold, with its article ("a number").
        expected: &'static str,
    },
}

impl CsvError {
    /// The 1-based line the error is on, when it is on one.
    pub fn line(&self) -> Option<usize> {
        match self {
            CsvError::Io { .. } | CsvError::Empty { .. } => None,
            CsvError::Malformed { line, .. }
            | CsvError::Width { line, .. }
            | CsvError::MissingColumn { line, .. }
            | CsvError::MissingField { line, .. }
            | CsvError::Parse { line, .. } => Some(*line),
        }
    }
}

/// How strictly a file is read.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Options {
    /// Skip lines whose first non-blank character is `#`: hand-written
    /// tables carry comments, sinter's own files never do.
    pub comments: bool,
    /// Every record must have as many fields as the header. Without it a
    /// short record is an error only where a missing field is asked for.
    pub same_width: bool,
}

impl Options {
    /// Comments allowed, records of any width: hand-edited tables.
    pub const LENIENT: Options = Options {
        comments: true,
        same_width: false,
    };
    /// No comments, every record as wide as the header: machine-written
    /// tables whose every column a reader relies on.
    pub const STRICT: Options = Options {
        comments: false,
        same_width: true,
    };
}

/// A CSV file read whole: the header, then the records with their lines.
#[derive(Debug, Clone)]
pub struct Csv {
    pub path: PathBuf,
    /// Column names, trimmed.
    pub header: Vec<String>,
    /// 1-based line of the header.
    pub header_line: usize,
    /// (1-based line where the record starts, fields), in file order.
    pub rows: Vec<(usize, Vec<String>)>,
}

impl Csv {
    /// Read `path` with [`Options::STRICT`].
    pub fn read(path: &Path) -> Result<Csv, CsvError> {
        Csv::read_with(path, Options::STRICT)
    }

    pub fn read_with(path: &Path, opts: Options) -> Result<Csv, CsvError> {
        let bytes = std::fs::read(path).map_err(|source| CsvError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Csv::parse_bytes(path, &bytes, opts)
    }

    /// Parse `text`; `path` is only used in error messages.
    pub fn parse(path: &Path, text: &str, opts: Options) -> Result<Csv, CsvError> {
        Csv::parse_bytes(path, text.as_bytes(), opts)
    }

    fn parse_bytes(path: &Path, bytes: &[u8], opts: Options) -> Result<Csv, CsvError> {
        let mut records = Vec::new();
        visit(path, bytes, opts, |line, rec| {
            records.push((line, rec.iter().map(str::to_string).collect::<Vec<_>>()));
            Ok(())
        })?;
        let mut it = records.into_iter();
        let Some((header_line, header)) = it.next() else {
            return Err(CsvError::Empty {
                path: path.to_path_buf(),
            });
        };
        let rows: Vec<(usize, Vec<String>)> = it.collect();
        if opts.same_width
            && let Some((line, r)) = rows.iter().find(|(_, r)| r.len() != header.len())
        {
            return Err(CsvError::Width {
                path: path.to_path_buf(),
                line: *line,
                found: r.len(),
                expected: header.len(),
                header: header.join(", "),
            });
        }
        Ok(Csv {
            path: path.to_path_buf(),
            header,
            header_line,
            rows,
        })
    }

    /// Index of column `name`.
    pub fn col(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// Index of column `name`, or an error listing the columns there are.
    pub fn require(&self, name: &str) -> Result<usize, CsvError> {
        self.col(name).ok_or_else(|| CsvError::MissingColumn {
            path: self.path.clone(),
            line: self.header_line,
            name: name.to_string(),
            columns: self.header.join(", "),
        })
    }

    /// The 1-based line of record `r`.
    pub fn line(&self, r: usize) -> usize {
        self.rows[r].0
    }

    /// Field `c` of record `r`; an error if the record is too short.
    pub fn cell(&self, r: usize, c: usize) -> Result<&str, CsvError> {
        let (line, cells) = &self.rows[r];
        cells
            .get(c)
            .map(String::as_str)
            .ok_or_else(|| CsvError::MissingField {
                path: self.path.clone(),
                line: *line,
                column: self.header[c].clone(),
                found: cells.len(),
                needed: c + 1,
            })
    }

    /// The error for field `c` of record `r` not being `expected`.
    pub fn parse_error(&self, r: usize, c: usize, expected: &'static str) -> CsvError {
        let (line, cells) = &self.rows[r];
        CsvError::Parse {
            path: self.path.clone(),
            line: *line,
            column: self.header[c].clone(),
            text: cells.get(c).cloned().unwrap_or_default(),
            expected,
        }
    }

    /// Field `c` of record `r` parsed as a `T`; `expected` names what the
    /// column holds in the error ("a number", "a step number").
    pub fn value<T: FromStr>(
        &self,
        r: usize,
        c: usize,
        expected: &'static str,
    ) -> Result<T, CsvError> {
        self.cell(r, c)?
            .parse()
            .map_err(|_| self.parse_error(r, c, expected))
    }

    /// Field `c` of record `r` as an `f64`, exactly as written.
    pub fn f64(&self, r: usize, c: usize) -> Result<f64, CsvError> {
        self.value(r, c, "a number")
    }

    /// Field `c` of record `r` as a `u64`.
    pub fn u64(&self, r: usize, c: usize) -> Result<u64, CsvError> {
        self.value(r, c, "a whole number")
    }

    /// Field `c` of record `r` as a number; an empty field is `None`.
    pub fn number(&self, r: usize, c: usize) -> Result<Option<f64>, CsvError> {
        let v = self.cell(r, c)?;
        if v.is_empty() {
            return Ok(None);
        }
        self.f64(r, c).map(Some)
    }

    /// Every record's value of column `name` as an `f64`.
    pub fn f64_column(&self, name: &str) -> Result<Vec<f64>, CsvError> {
        let c = self.require(name)?;
        (0..self.rows.len()).map(|r| self.f64(r, c)).collect()
    }
}

/// Parse `bytes` record by record (header included), handing each
/// non-blank, non-comment record to `each` with its 1-based line; nothing
/// is kept, so a large file costs its bytes and one record.
fn visit(
    path: &Path,
    bytes: &[u8],
    opts: Options,
    mut each: impl FnMut(usize, &::csv::StringRecord) -> Result<(), CsvError>,
) -> Result<(), CsvError> {
    let mut reader = ::csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(::csv::Trim::All)
        .comment(opts.comments.then_some(b'#'))
        .from_reader(bytes);
    // The parser's own line count leaves out the blank and comment lines
    // it skips, and a record's byte offset is where that skipping began,
    // so lines are counted here: past the skipped lines, then newlines.
    let comments = opts.comments;
    let (mut counted_to, mut newlines) = (0usize, 0usize);
    let mut line_at = |byte: u64| {
        let mut byte = (byte as usize).min(bytes.len());
        if byte == 0 && bytes.starts_with("\u{feff}".as_bytes()) {
            byte = 3;
        }
        loop {
            match bytes.get(byte) {
                Some(b'\n' | b'\r') => byte += 1,
                Some(b'#') if comments => {
                    byte = bytes[byte..]
                        .iter()
                        .position(|&b| b == b'\n')
                        .map_or(bytes.len(), |k| byte + k + 1);
                }
                _ => break,
            }
        }
        if byte > counted_to {
            newlines += bytes[counted_to..byte]
                .iter()
                .filter(|&&b| b == b'\n')
                .count();
            counted_to = byte;
        }
        newlines + 1
    };
    for rec in reader.records() {
        let rec = rec.map_err(|e| CsvError::Malformed {
            path: path.to_path_buf(),
            line: e.position().map_or(0, |p| line_at(p.byte())),
            message: match e.kind() {
                ::csv::ErrorKind::Utf8 { err, .. } => {
                    format!("field {} is not UTF-8 text", err.field() + 1)
                }
                _ => e.to_string(),
            },
        })?;
        // The parser skips empty lines; a line of blanks is one empty field.
        if rec.len() == 1 && rec[0].is_empty() {
            continue;
        }
        // An indented comment is not the parser's comment (which must
        // start the line), but it is still a comment.
        if opts.comments && rec.get(0).is_some_and(|f| f.starts_with('#')) {
            continue;
        }
        let line = rec.position().map_or(0, |p| line_at(p.byte()));
        each(line, &rec)?;
    }
    Ok(())
}

/// The header of a file read by [`stream`], for finding columns and
/// reporting a record's errors at its line and column.
#[derive(Debug, Clone)]
pub struct Header {
    pub path: PathBuf,
    /// Column names, trimmed.
    pub names: Vec<String>,
    /// 1-based line of the header.
    pub line: usize,
}

impl Header {
    pub fn col(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|h| h == name)
    }
    /// Index of column `name`, or an error listing the columns there are.
    pub fn require(&self, name: &str) -> Result<usize, CsvError> {
        self.col(name).ok_or_else(|| CsvError::MissingColumn {
            path: self.path.clone(),
            line: self.line,
            name: name.to_string(),
            columns: self.names.join(", "),
        })
    }
    /// Field `c` of the record at `line`; an error if the record is too short.
    pub fn cell<'r>(
        &self,
        line: usize,
        rec: &'r ::csv::StringRecord,
        c: usize,
    ) -> Result<&'r str, CsvError> {
        rec.get(c).ok_or_else(|| CsvError::MissingField {
            path: self.path.clone(),
            line,
            column: self.names[c].clone(),
            found: rec.len(),
            needed: c + 1,
        })
    }
    /// Field `c` as an `f64`, exactly as written; an empty field is `None`.
    pub fn number(
        &self,
        line: usize,
        rec: &::csv::StringRecord,
        c: usize,
    ) -> Result<Option<f64>, CsvError> {
        let v = self.cell(line, rec, c)?;
        if v.is_empty() {
            return Ok(None);
        }
        v.parse().map(Some).map_err(|_| CsvError::Parse {
            path: self.path.clone(),
            line,
            column: self.names[c].clone(),
            text: v.to_string(),
            expected: "a number",
        })
    }
}

/// Read the text of `path` record by record: `header` sees the header
/// once, then `row` each record with its line. For files too large to hold
/// as strings (a state of 10⁶ spheres); [`Csv`] is simpler for everything else.
pub fn stream(
    path: &Path,
    bytes: &[u8],
    opts: Options,
    header: impl FnOnce(&Header) -> Result<(), CsvError>,
    mut row: impl FnMut(&Header, usize, &::csv::StringRecord) -> Result<(), CsvError>,
) -> Result<Header, CsvError> {
    let mut head: Option<Header> = None;
    let mut header = Some(header);
    visit(path, bytes, opts, |line, rec| match &head {
        None => {
            let h = Header {
                path: path.to_path_buf(),
                names: rec.iter().map(str::to_string).collect(),
                line,
            };
            if let Some(f) = header.take() {
                f(&h)?;
            }
            head = Some(h);
            Ok(())
        }
        Some(h) => {
            if opts.same_width && rec.len() != h.names.len() {
                return Err(CsvError::Width {
                    path: path.to_path_buf(),
                    line,
                    found: rec.len(),
                    expected: h.names.len(),
                    header: h.names.join(", "),
                });
            }
            row(h, line, rec)
        }
    })?;
    head.ok_or_else(|| CsvError::Empty {
        path: path.to_path_buf(),
    })
}

/// The 1-based character column where field `field` (0-based) of line
/// `line` (1-based) of `bytes` starts, past leading blanks: for pointing an
/// error at a cell. Quoted fields may hold commas; a field past the end of
/// the line points just after it.
pub fn column_of(bytes: &[u8], line: usize, field: usize) -> usize {
    let text = String::from_utf8_lossy(bytes);
    let Some(l) = text.split('\n').nth(line.saturating_sub(1)) else {
        return 1;
    };
    let l = l.strip_prefix('\u{feff}').unwrap_or(l);
    let (mut f, mut quoted) = (0usize, false);
    let mut start = 0usize;
    for (k, ch) in l.chars().enumerate() {
        if f == field {
            start = k;
            break;
        }
        match ch {
            '"' => quoted = !quoted,
            ',' if !quoted => {
                f += 1;
                start = k + 1;
            }
            _ => {}
        }
    }
    if f < field {
        return l.chars().count() + 1;
    }
    let blanks = l
        .chars()
        .skip(start)
        .take_while(|c| *c == ' ' || *c == '\t')
        .count();
    start + blanks + 1
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str, opts: Options) -> Result<Csv, CsvError> {
        Csv::parse(Path::new("t.csv"), text, opts)
    }

    #[test]
    fn header_rows_and_lines() {
        let t = parse("a, b ,c\n1,2,3\n\n4,5,6\n", Options::STRICT).unwrap();
        assert_eq!(t.header, ["a", "b", "c"]);
        assert_eq!(t.header_line, 1);
        assert_eq!(t.rows.len(), 2);
        assert_eq!(t.line(1), 4, "blank lines count for line numbers");
        assert_eq!(t.require("b").unwrap(), 1);
        assert_eq!(t.u64(1, 0).unwrap(), 4);
    }

    #[test]
    fn quotes_bom_crlf_comments() {
        let text = "\u{feff}# c\r\n  # indented\r\nname,value\r\n\"File(\"\"a, b.ron\"\")\",0.5\r\n   \r\n";
        let t = parse(text, Options::LENIENT).unwrap();
        assert_eq!(t.header_line, 3);
        assert_eq!(
            t.rows,
            vec![(4, vec!["File(\"a, b.ron\")".into(), "0.5".into()])]
        );
        // Without comments, a '#' line is the header.
        let t = parse("#x\na\n1\n", Options::STRICT).unwrap();
        assert_eq!(t.header, ["#x"]);
    }

    #[test]
    fn floats_round_trip_bit_for_bit() {
        let values = [0.1 + 0.2, 1e-300, -2.5e-320, f64::MAX, 123456.789e-17];
        let text: String = std::iter::once("x".to_string())
            .chain(values.iter().map(|v| format!("{v}")))
            .collect::<Vec<_>>()
            .join("\n");
        let t = parse(&text, Options::STRICT).unwrap();
        let back = t.f64_column("x").unwrap();
        for (a, b) in values.iter().zip(&back) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let msg = |r: Result<Csv, CsvError>| r.unwrap_err().to_string();
        assert_eq!(
            msg(parse("\n \n", Options::STRICT)),
            "t.csv: empty file: no header line"
        );
        assert_eq!(
            msg(parse("a,b\n1,2\n3\n", Options::STRICT)),
            "t.csv:3: 1 fields, but the header has 2 (a, b)"
        );
        let t = parse("a,b\n1,x\n7\n", Options::LENIENT).unwrap();
        assert_eq!(
            t.require("c").unwrap_err().to_string(),
            "t.csv:1: no column `c` (columns: a, b)"
        );
        assert_eq!(
            t.f64(0, 1).unwrap_err().to_string(),
            "t.csv:2: `b` = `x` is not a number"
        );
        assert_eq!(
            t.f64(1, 1).unwrap_err().to_string(),
            "t.csv:3: row has 1 fields but `b` is field 2"
        );
        assert_eq!(t.number(0, 0).unwrap(), Some(1.0));
        let e = Csv::read(Path::new("/nonexistent/x.csv")).unwrap_err();
        assert_eq!(e.to_string(), "/nonexistent/x.csv: file not found");
        let bad = Csv::parse_bytes(Path::new("t.csv"), b"a\n\xff\n", Options::STRICT).unwrap_err();
        assert!(matches!(bad, CsvError::Malformed { line: 2, .. }), "{bad}");
    }

    #[test]
    fn empty_fields_are_none() {
        let t = parse("a,b\n1,\n", Options::STRICT).unwrap();
        assert_eq!(t.number(0, 1).unwrap(), None);
        assert!(t.f64(0, 1).is_err());
    }
}
