//! Inside a `.vtp`: checking a piece before anything is written (lengths,
//! names, cell indices, characters XML cannot carry), merging the line and
//! polygon cell data into VTK's single CellData block with fills, and
//! writing arrays as base64 with their byte-count header.

use std::fmt::Write as _;

use base64::Engine as _;
use base64::engine::general_purpose::STANDARD as BASE64;

use super::{DataArray, Kind, PolyData, VtkError};

/// A cell array after merging line and polygon sections, with fills.
pub(super) struct CellArray<'a> {
    pub(super) name: &'a str,
    pub(super) kind: Kind,
    pub(super) components: u8,
    pub(super) bytes: Vec<u8>,
}

/// One CellData array per distinct name in `line_data` then `poly_data`,
/// each covering verts, lines and polys in VTK's order, filled where a
/// section lacks the name (`validate` has checked the names agree in type).
pub(super) fn merged_cell_arrays(pd: &PolyData, n_verts: usize) -> Vec<CellArray<'_>> {
    let mut names: Vec<&DataArray> = pd.line_data.iter().collect();
    for a in &pd.poly_data {
        if !pd.line_data.iter().any(|l| l.name() == a.name()) {
            names.push(a);
        }
    }
    names
        .into_iter()
        .map(|proto| {
            let (kind, components) = (proto.kind(), proto.components());
            let fill = kind.fill_le();
            let mut bytes = Vec::new();
            let mut section = |data: &[DataArray], cells: usize| match data
                .iter()
                .find(|a| a.name() == proto.name())
            {
                Some(a) => a.extend_le(&mut bytes),
                None => {
                    for _ in 0..cells * usize::from(components) {
                        bytes.extend_from_slice(&fill);
                    }
                }
            };
            section(&[], n_verts);
            section(&pd.line_data, pd.lines.len());
            section(&pd.poly_data, pd.polys.len());
            CellArray {
                name: proto.name(),
                kind,
                components,
                bytes,
            }
        })
        .collect()
}

pub(super) fn validate(pd: &PolyData) -> Result<(), VtkError> {
    let n_points = pd.points.len();
    check_section("point_data", &pd.point_data, n_points)?;
    check_section("line_data", &pd.line_data, pd.lines.len())?;
    check_section("poly_data", &pd.poly_data, pd.polys.len())?;
    for p in &pd.poly_data {
        if let Some(l) = pd.line_data.iter().find(|l| l.name() == p.name())
            && (l.kind() != p.kind() || l.components() != p.components())
        {
            return Err(VtkError::CellArrayMismatch {
                name: p.name().to_owned(),
            });
        }
    }
    let mut seen: Vec<&str> = Vec::new();
    for (name, _) in &pd.field_data {
        check_name("field_data", name, &mut seen)?;
    }
    let in_range = |cell: &'static str, index: usize, point: u32| {
        if (point as usize) < n_points {
            Ok(())
        } else {
            Err(VtkError::PointIndex {
                cell,
                index,
                point,
                points: n_points,
            })
        }
    };
    for (index, line) in pd.lines.iter().enumerate() {
        line.iter().try_for_each(|&p| in_range("line", index, p))?;
    }
    for (index, poly) in pd.polys.iter().enumerate() {
        if poly.len() < 3 {
            return Err(VtkError::DegeneratePolygon {
                index,
                vertices: poly.len(),
            });
        }
        poly.iter()
            .try_for_each(|&p| in_range("polygon", index, p))?;
    }
    Ok(())
}

fn check_section(
    section: &'static str,
    arrays: &[DataArray],
    tuples: usize,
) -> Result<(), VtkError> {
    let mut seen: Vec<&str> = Vec::new();
    for a in arrays {
        check_name(section, a.name(), &mut seen)?;
        let components = a.components();
        if components == 0 {
            return Err(VtkError::ZeroComponents {
                section,
                name: a.name().to_owned(),
            });
        }
        if Some(a.len()) != tuples.checked_mul(usize::from(components)) {
            return Err(VtkError::Length {
                section,
                name: a.name().to_owned(),
                components,
                values: a.len(),
                tuples,
            });
        }
    }
    Ok(())
}

/// Names must be non-empty, unique in their section (VTK would keep only
/// one of two same-named arrays), and carry no XML-forbidden characters.
fn check_name<'a>(
    section: &'static str,
    name: &'a str,
    seen: &mut Vec<&'a str>,
) -> Result<(), VtkError> {
    if name.is_empty() {
        return Err(VtkError::EmptyName { section });
    }
    if seen.contains(&name) {
        return Err(VtkError::DuplicateName {
            section,
            name: name.to_owned(),
        });
    }
    seen.push(name);
    check_chars(name)
}

/// XML 1.0 allows no control characters other than tab, newline and
/// carriage return, not even escaped; a reader stops at them.
pub(super) fn check_chars(text: &str) -> Result<(), VtkError> {
    let bad = |c: char| {
        (c < ' ' && !matches!(c, '\t' | '\n' | '\r')) || matches!(c, '\u{FFFE}' | '\u{FFFF}')
    };
    if text.chars().any(bad) {
        Err(VtkError::BadChar {
            text: text.escape_debug().to_string(),
        })
    } else {
        Ok(())
    }
}

/// Escape for a double-quoted attribute. Tab, newline and carriage return
/// become character references because a parser would otherwise turn them
/// into plain spaces (attribute-value normalisation).
pub(super) fn escape_attr(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\t' => out.push_str("&#9;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            c => out.push(c),
        }
    }
    out
}

/// Write one `<DataArray format="binary">`. With UInt64 headers and no
/// compression, VTK reads header and data from one base64 stream, so they
/// are encoded together: a separately padded header would put `=` in the
/// middle of the stream.
pub(super) fn push_array(
    x: &mut String,
    indent: usize,
    kind: Kind,
    name: &str,
    components: Option<u8>,
    tuples: Option<usize>,
    data: &[u8],
) {
    let _ = write!(
        x,
        "{:indent$}<DataArray type=\"{}\" Name=\"{}\"",
        "",
        kind.vtk_name(),
        escape_attr(name)
    );
    if let Some(c) = components {
        let _ = write!(x, " NumberOfComponents=\"{c}\"");
    }
    // Field data arrays have no piece size to infer their length from.
    if let Some(t) = tuples {
        let _ = write!(x, " NumberOfTuples=\"{t}\"");
    }
    x.push_str(" format=\"binary\">\n");
    let mut blob = Vec::with_capacity(8 + data.len());
    blob.extend((data.len() as u64).to_le_bytes());
    blob.extend_from_slice(data);
    let _ = write!(x, "{:w$}", "", w = indent + 2);
    BASE64.encode_string(&blob, x);
    let _ = writeln!(x, "\n{:indent$}</DataArray>", "");
}

/// Write a Verts/Lines/Polys element: connectivity and end offsets.
pub(super) fn push_cells<C, I>(x: &mut String, element: &str, cells: C)
where
    C: Iterator<Item = I>,
    I: Iterator<Item = i64>,
{
    let mut connectivity = Vec::new();
    let mut offsets = Vec::new();
    let mut end = 0i64;
    for cell in cells {
        for p in cell {
            connectivity.extend(p.to_le_bytes());
            end += 1;
        }
        offsets.extend(end.to_le_bytes());
    }
    let _ = writeln!(x, "      <{element}>");
    push_array(x, 8, Kind::I64, "connectivity", None, None, &connectivity);
    push_array(x, 8, Kind::I64, "offsets", None, None, &offsets);
    let _ = writeln!(x, "      </{element}>");
}
