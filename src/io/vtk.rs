//! VTK XML output for ParaView: particles, bonds and walls as `.vtp`
//! PolyData files, and `.pvd` collections that string frames into a time
//! series.
//!
//! # Layout
//!
//! Each output frame `k` is two files, each listed in its own `.pvd`:
//!
//! * `particles_{k:06}.vtp`: one point per particle, every point also a
//!   vertex cell (`verts: true`), because ParaView's Glyph filter and the
//!   Point Gaussian representation draw points, and a point that belongs to
//!   no cell is not rendered at all. Point data: `radius`, `velocity` (3),
//!   `angular_velocity` (3), `fragment` (I64), `bonds` (I32), `material`
//!   (I32), `id` (I64). Bonds are Lines cells between those same points:
//!   a bond's two ends are simply the particle indices of the frame, so no
//!   coordinate is stored twice and the lines move with the particles.
//!   Per-bond quantities go in `line_data`.
//! * `walls_{k:06}.vtp`: one quad (see [`plane_quad`]) per wall as Polys
//!   cells, per-wall quantities in `poly_data`. Walls live in a separate file
//!   because their corner points are not particles: in the particle file
//!   every point array would need made-up values at the corners, and a Glyph
//!   of the particles would also draw spheres at the wall corners.
//!
//! `particles.pvd` and `walls.pvd` ([`pvd_bytes`]) list the frames with
//! their times; ParaView opens either as one time-dependent source.
//!
//! # Cell data
//!
//! VTK keeps one CellData block per piece for all cells, in the order verts,
//! lines, polys. A cell array is given by name in `line_data` and/or
//! `poly_data`; the cells of a section that has no array of that name (the
//! vertex cells always) get a fill value: NaN for `F64`, -1 for the integer
//! arrays. So in the particle file a bond array reads NaN (or -1) on the N
//! vertex cells, then the bond values. ParaView's "Extract Cells By Type"
//! (Line) isolates the bonds for colouring or thresholding.
//!
//! # Encoding
//!
//! Every array is `format="binary"`: inline base64 of an 8-byte
//! little-endian byte count (`header_type="UInt64"`) followed by the
//! little-endian values. That keeps the exact bits (NaN, infinities and -0.0
//! round-trip), and unlike raw appended data the file stays well-formed XML
//! that any XML tool can check. The price is 4/3 the size of raw bytes; there
//! is no compression, which would need a zlib dependency. Connectivity and
//! offsets are `Int64`, VTK 9's `vtkIdType`. The output is a pure function of
//! the input, byte for byte, so runs can be compared by hash.
//!
//! # Time
//!
//! Each `field_data` entry becomes a one-value `Float64` field array. Name it
//! `TimeValue` and VTK >= 8.2 readers (ParaView's file series included) take
//! it as the frame's time even without a `.pvd`.
//!
//! # In ParaView
//!
//! Glyph filter: Glyph Type Sphere, Scale Array `radius`, Scale Factor 2
//! (the sphere source's radius is 0.5), and Glyph Mode "All Points": the
//! default mode samples at most 5000 points, silently dropping particles.
//!
//! # Checking
//!
//! `tests/vtk_readback.py` reads files back with the real VTK library
//! (Debian's `python3-vtk9`, imported by `/usr/bin/python3`) and prints or
//! checks a JSON summary; the `readback_with_real_vtk` test below drives it.

// Writing into a String cannot fail, so `write!` results are dropped.
use std::fmt::Write as _;

use base64::Engine as _;
use base64::engine::general_purpose::STANDARD as BASE64;

/// One named array of `components`-tuples, stored flat: tuple `i` is
/// `values[i * components .. (i + 1) * components]`.
#[derive(Debug, Clone, PartialEq)]
pub enum DataArray {
    F64 {
        name: String,
        components: u8,
        values: Vec<f64>,
    },
    I64 {
        name: String,
        components: u8,
        values: Vec<i64>,
    },
    I32 {
        name: String,
        components: u8,
        values: Vec<i32>,
    },
}

impl DataArray {
    /// A one-component `F64` array.
    pub fn scalars_f64(name: impl Into<String>, values: Vec<f64>) -> Self {
        Self::F64 {
            name: name.into(),
            components: 1,
            values,
        }
    }

    /// A three-component `F64` array from vectors.
    pub fn vectors_f64(name: impl Into<String>, vectors: &[[f64; 3]]) -> Self {
        Self::F64 {
            name: name.into(),
            components: 3,
            values: vectors.iter().flatten().copied().collect(),
        }
    }

    /// A one-component `I64` array.
    pub fn scalars_i64(name: impl Into<String>, values: Vec<i64>) -> Self {
        Self::I64 {
            name: name.into(),
            components: 1,
            values,
        }
    }

    /// A one-component `I32` array.
    pub fn scalars_i32(name: impl Into<String>, values: Vec<i32>) -> Self {
        Self::I32 {
            name: name.into(),
            components: 1,
            values,
        }
    }

    pub fn name(&self) -> &str {
        match self {
            Self::F64 { name, .. } | Self::I64 { name, .. } | Self::I32 { name, .. } => name,
        }
    }

    pub fn components(&self) -> u8 {
        match self {
            Self::F64 { components, .. }
            | Self::I64 { components, .. }
            | Self::I32 { components, .. } => *components,
        }
    }

    /// Number of scalar values (tuples times components).
    pub fn len(&self) -> usize {
        match self {
            Self::F64 { values, .. } => values.len(),
            Self::I64 { values, .. } => values.len(),
            Self::I32 { values, .. } => values.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn kind(&self) -> Kind {
        match self {
            Self::F64 { .. } => Kind::F64,
            Self::I64 { .. } => Kind::I64,
            Self::I32 { .. } => Kind::I32,
        }
    }

    /// Append the values as little-endian bytes, VTK's declared byte order.
    fn extend_le(&self, out: &mut Vec<u8>) {
        match self {
            Self::F64 { values, .. } => values.iter().for_each(|v| out.extend(v.to_le_bytes())),
            Self::I64 { values, .. } => values.iter().for_each(|v| out.extend(v.to_le_bytes())),
            Self::I32 { values, .. } => values.iter().for_each(|v| out.extend(v.to_le_bytes())),
        }
    }
}

/// Element type of an array, as VTK's XML names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    F64,
    I64,
    I32,
}

impl Kind {
    fn vtk_name(self) -> &'static str {
        match self {
            Self::F64 => "Float64",
            Self::I64 => "Int64",
            Self::I32 => "Int32",
        }
    }

    /// Bytes of the value that stands in for "no value" in cells of a
    /// section that has no array of this name (see the module docs).
    fn fill_le(self) -> Vec<u8> {
        match self {
            Self::F64 => f64::NAN.to_le_bytes().to_vec(),
            Self::I64 => (-1i64).to_le_bytes().to_vec(),
            Self::I32 => (-1i32).to_le_bytes().to_vec(),
        }
    }
}

/// One `.vtp` piece: points, optional one-vertex cells on every point,
/// two-point lines and polygons, with their data. See the module docs for
/// the layout sinter uses.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PolyData {
    pub points: Vec<[f64; 3]>,
    /// One tuple per point.
    pub point_data: Vec<DataArray>,
    /// Make every point a vertex cell (for particles); leave false where the
    /// points are only corners of lines or polygons (walls).
    pub verts: bool,
    /// Point indices of each line (bond).
    pub lines: Vec<[u32; 2]>,
    /// One tuple per line.
    pub line_data: Vec<DataArray>,
    /// Point indices of each polygon, at least 3, counter-clockwise seen
    /// from the side the normal points to.
    pub polys: Vec<Vec<u32>>,
    /// One tuple per polygon.
    pub poly_data: Vec<DataArray>,
    /// Scalars of the whole piece, e.g. `("TimeValue", t)`.
    pub field_data: Vec<(String, f64)>,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VtkError {
    #[error("array `{name}` in {section} has 0 components")]
    ZeroComponents { section: &'static str, name: String },
    #[error(
        "array `{name}` in {section} has {values} values, not {components} components x {tuples} {section} entries"
    )]
    Length {
        section: &'static str,
        name: String,
        components: u8,
        values: usize,
        tuples: usize,
    },
    #[error("an array name in {section} is empty")]
    EmptyName { section: &'static str },
    #[error("array name `{name}` appears twice in {section}")]
    DuplicateName { section: &'static str, name: String },
    #[error(
        "cell array `{name}` differs in type or components between line_data and poly_data; VTK has one cell array per name"
    )]
    CellArrayMismatch { name: String },
    #[error("{cell} {index} refers to point {point} but there are only {points} points")]
    PointIndex {
        cell: &'static str,
        index: usize,
        point: u32,
        points: usize,
    },
    #[error("polygon {index} has {vertices} vertices; a polygon needs at least 3")]
    DegeneratePolygon { index: usize, vertices: usize },
    #[error("`{text}` contains a control character that XML 1.0 cannot carry")]
    BadChar { text: String },
    #[error(".pvd entry {index} has time {time}; ParaView needs finite times")]
    NonFiniteTime { index: usize, time: f64 },
    #[error(".pvd entry {index} has an empty file name")]
    EmptyFile { index: usize },
}

/// The `.vtp` (VTK XML PolyData) bytes of `pd`: little-endian, UInt64
/// headers, inline base64 binary arrays. Fails when array lengths, indices
/// or names do not fit together, because VTK would reject or misread such a
/// file, often without saying so.
pub fn vtp_bytes(pd: &PolyData) -> Result<Vec<u8>, VtkError> {
    validate(pd)?;
    let n_points = pd.points.len();
    let n_verts = if pd.verts { n_points } else { 0 };

    let mut x = String::new();
    x.push_str("<?xml version=\"1.0\"?>\n");
    x.push_str(
        "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n",
    );
    x.push_str("  <PolyData>\n");

    // Field data sits beside the piece, where VTK's readers look for
    // `TimeValue`.
    if !pd.field_data.is_empty() {
        x.push_str("    <FieldData>\n");
        for (name, value) in &pd.field_data {
            let bytes = value.to_le_bytes();
            push_array(&mut x, 6, Kind::F64, name, None, Some(1), &bytes);
        }
        x.push_str("    </FieldData>\n");
    }

    let _ = writeln!(
        x,
        "    <Piece NumberOfPoints=\"{n_points}\" NumberOfVerts=\"{n_verts}\" NumberOfLines=\"{}\" NumberOfStrips=\"0\" NumberOfPolys=\"{}\">",
        pd.lines.len(),
        pd.polys.len()
    );

    if !pd.point_data.is_empty() {
        x.push_str("      <PointData>\n");
        for a in &pd.point_data {
            let mut bytes = Vec::with_capacity(a.len() * 8);
            a.extend_le(&mut bytes);
            push_array(
                &mut x,
                8,
                a.kind(),
                a.name(),
                Some(a.components()),
                None,
                &bytes,
            );
        }
        x.push_str("      </PointData>\n");
    }

    let cell_arrays = merged_cell_arrays(pd, n_verts);
    if !cell_arrays.is_empty() {
        x.push_str("      <CellData>\n");
        for c in &cell_arrays {
            push_array(
                &mut x,
                8,
                c.kind,
                c.name,
                Some(c.components),
                None,
                &c.bytes,
            );
        }
        x.push_str("      </CellData>\n");
    }

    // VTK requires a Points element even for an empty piece.
    let mut bytes = Vec::with_capacity(n_points * 24);
    for p in &pd.points {
        p.iter().for_each(|c| bytes.extend(c.to_le_bytes()));
    }
    x.push_str("      <Points>\n");
    push_array(&mut x, 8, Kind::F64, "Points", Some(3), None, &bytes);
    x.push_str("      </Points>\n");

    // VTK's offsets are the end of each cell in the connectivity array,
    // without a leading 0 (XML format version 1.0).
    if n_verts > 0 {
        let cells = (0..n_verts).map(|i| std::iter::once(i as i64));
        push_cells(&mut x, "Verts", cells);
    }
    if !pd.lines.is_empty() {
        let cells = pd.lines.iter().map(|l| l.iter().map(|&i| i64::from(i)));
        push_cells(&mut x, "Lines", cells);
    }
    if !pd.polys.is_empty() {
        let cells = pd.polys.iter().map(|p| p.iter().map(|&i| i64::from(i)));
        push_cells(&mut x, "Polys", cells);
    }

    x.push_str("    </Piece>\n");
    x.push_str("  </PolyData>\n");
    x.push_str("</VTKFile>\n");
    Ok(x.into_bytes())
}

/// The `.pvd` bytes of a collection listing `(time, file)` per frame, in the
/// given order. File names are taken relative to the `.pvd`'s folder by
/// ParaView, so pass names beside it (e.g. `particles_000042.vtp`).
pub fn pvd_bytes(entries: &[(f64, String)]) -> Result<Vec<u8>, VtkError> {
    let mut x = String::new();
    x.push_str("<?xml version=\"1.0\"?>\n");
    x.push_str(
        "<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n",
    );
    x.push_str("  <Collection>\n");
    for (index, (time, file)) in entries.iter().enumerate() {
        if !time.is_finite() {
            return Err(VtkError::NonFiniteTime { index, time: *time });
        }
        if file.is_empty() {
            return Err(VtkError::EmptyFile { index });
        }
        check_chars(file)?;
        // `{:?}` prints the shortest text that parses back to the same f64,
        // switching to exponent form for very large or small magnitudes
        // where `{}` would print hundreds of digits.
        let _ = writeln!(
            x,
            "    <DataSet timestep=\"{time:?}\" group=\"\" part=\"0\" file=\"{}\"/>",
            escape_attr(file)
        );
    }
    x.push_str("  </Collection>\n");
    x.push_str("</VTKFile>\n");
    Ok(x.into_bytes())
}

/// Corners of a square patch, side `2 * half_size`, centred on `point`, of
/// the plane through `point` with normal `normal` (any length). They run
/// counter-clockwise seen from the side `normal` points to, so the polygon's
/// normal as VTK computes it is the wall's. A zero or non-finite `normal`
/// gives NaN corners: there is no plane to draw, and NaN shows the bug in
/// ParaView rather than hiding it as a plausible-looking wall.
pub fn plane_quad(point: [f64; 3], normal: [f64; 3], half_size: f64) -> [[f64; 3]; 4] {
    let len = (normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]).sqrt();
    let n = if len > 0.0 && len.is_finite() {
        normal.map(|c| c / len)
    } else {
        [f64::NAN; 3]
    };
    // Duff et al. 2017, "Building an Orthonormal Basis, Revisited": a
    // branch-free (u, v, n) right-handed orthonormal basis that stays
    // accurate for every unit n, including n = -z where simpler
    // cross-product recipes lose precision.
    let sign = 1.0f64.copysign(n[2]);
    let a = -1.0 / (sign + n[2]);
    let b = n[0] * n[1] * a;
    let u = [1.0 + sign * n[0] * n[0] * a, sign * b, -sign * n[0]];
    let v = [b, sign + n[1] * n[1] * a, -n[1]];
    let corner = |su: f64, sv: f64| -> [f64; 3] {
        std::array::from_fn(|i| point[i] + half_size * (su * u[i] + sv * v[i]))
    };
    [
        corner(-1.0, -1.0),
        corner(1.0, -1.0),
        corner(1.0, 1.0),
        corner(-1.0, 1.0),
    ]
}

/// A cell array after merging line and polygon sections, with fills.
struct CellArray<'a> {
    name: &'a str,
    kind: Kind,
    components: u8,
    bytes: Vec<u8>,
}

/// One CellData array per distinct name in `line_data` then `poly_data`,
/// each covering verts, lines and polys in VTK's order, filled where a
/// section lacks the name (`validate` has checked the names agree in type).
fn merged_cell_arrays(pd: &PolyData, n_verts: usize) -> Vec<CellArray<'_>> {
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

fn validate(pd: &PolyData) -> Result<(), VtkError> {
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
fn check_chars(text: &str) -> Result<(), VtkError> {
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
fn escape_attr(text: &str) -> String {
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
fn push_array(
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
fn push_cells<C, I>(x: &mut String, element: &str, cells: C)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Minimal XML checks without an XML crate: a prolog, every tag closed
    /// in order, every attribute quoted, no stray `<`/`&` in text.
    fn check_well_formed(xml: &str) -> Vec<String> {
        let body = xml
            .strip_prefix("<?xml version=\"1.0\"?>\n")
            .expect("XML prolog");
        let mut stack: Vec<String> = Vec::new();
        let mut seen = Vec::new();
        let mut rest = body;
        while let Some(start) = rest.find('<') {
            let text = &rest[..start];
            assert!(!text.contains('>'), "stray > in text {text:?}");
            assert!(
                text.chars().all(|c| c.is_ascii_alphanumeric()
                    || matches!(c, '+' | '/' | '=' | ' ' | '\n')),
                "text is not base64/whitespace: {text:?}"
            );
            let end = rest[start..].find('>').expect("unclosed tag") + start;
            let tag = &rest[start + 1..end];
            rest = &rest[end + 1..];
            if let Some(name) = tag.strip_prefix('/') {
                assert_eq!(stack.pop().as_deref(), Some(name), "mismatched close");
                continue;
            }
            let self_closing = tag.ends_with('/');
            let tag = tag.trim_end_matches('/');
            let (name, mut attrs) = tag.split_once(' ').unwrap_or((tag, ""));
            assert!(name.chars().all(|c| c.is_ascii_alphabetic()), "{name}");
            // Attributes: name="value" pairs, values without < or raw ".
            loop {
                attrs = attrs.trim_start();
                if attrs.is_empty() {
                    break;
                }
                let (key, after) = attrs.split_once("=\"").expect("attr=\"");
                assert!(key.chars().all(|c| c.is_ascii_alphabetic() || c == '_'));
                let close = after.find('"').expect("closing quote");
                let value = &after[..close];
                assert!(!value.contains('<'), "< in attribute {value:?}");
                for (i, _) in value.match_indices('&') {
                    let ent = &value[i..];
                    assert!(
                        ["&amp;", "&lt;", "&gt;", "&quot;", "&apos;", "&#"]
                            .iter()
                            .any(|e| ent.starts_with(e)),
                        "bare & in {value:?}"
                    );
                }
                attrs = &after[close + 1..];
            }
            seen.push(name.to_owned());
            if !self_closing {
                stack.push(name.to_owned());
            }
        }
        assert!(rest.trim().is_empty(), "trailing text {rest:?}");
        assert!(stack.is_empty(), "unclosed {stack:?}");
        seen
    }

    /// Every `<DataArray ... Name="X" ...>payload</DataArray>` in order:
    /// (name, full open tag, decoded bytes after the header). Asserts the
    /// header and base64 length rules on the way.
    fn payloads(xml: &str) -> Vec<(String, String, Vec<u8>)> {
        use base64::Engine as _;
        let mut out = Vec::new();
        for chunk in xml.split("<DataArray ").skip(1) {
            let (open, rest) = chunk.split_once('>').unwrap();
            let name = open.split("Name=\"").nth(1).unwrap();
            let name = name[..name.find('"').unwrap()].to_owned();
            let text = rest[..rest.find("</DataArray>").unwrap()].trim();
            let blob = BASE64.decode(text).expect("valid base64");
            assert_eq!(text.len(), 4 * blob.len().div_ceil(3), "padded length");
            assert!(blob.len() >= 8, "UInt64 header present");
            let n = u64::from_le_bytes(blob[..8].try_into().unwrap());
            assert_eq!(n as usize, blob.len() - 8, "header counts data bytes");
            out.push((name, open.to_owned(), blob[8..].to_vec()));
        }
        out
    }

    fn f64s(b: &[u8]) -> Vec<u64> {
        b.chunks(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()).to_bits())
            .collect()
    }
    fn i64s(b: &[u8]) -> Vec<i64> {
        b.chunks(8)
            .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }
    fn i32s(b: &[u8]) -> Vec<i32> {
        b.chunks(4)
            .map(|c| i32::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }

    /// 3 particles, 2 bonds, every array type, awkward float values.
    fn sample() -> PolyData {
        let weird = f64::from_bits(0x7ff8_0000_dead_beef); // NaN with payload
        PolyData {
            points: vec![[0.0, 0.0, 0.0], [1.5e-3, -2.0, 1e300], [0.1, 0.2, 0.3]],
            point_data: vec![
                DataArray::scalars_f64("radius", vec![5e-4, f64::NAN, -0.0]),
                DataArray::vectors_f64(
                    "velocity",
                    &[
                        [1.0, -1.0, f64::INFINITY],
                        [f64::NEG_INFINITY, 5e-324, f64::MAX],
                        [weird, f64::MIN_POSITIVE, 1.0 / 3.0],
                    ],
                ),
                DataArray::vectors_f64("angular_velocity", &[[0.0; 3], [1.0; 3], [-2.5; 3]]),
                DataArray::scalars_i64("fragment", vec![i64::MIN, 0, i64::MAX]),
                DataArray::scalars_i32("bonds", vec![1, 2, 1]),
                DataArray::scalars_i32("material", vec![i32::MIN, -7, i32::MAX]),
                DataArray::scalars_i64("id", vec![10, 11, 12]),
            ],
            verts: true,
            lines: vec![[0, 1], [1, 2]],
            line_data: vec![
                DataArray::scalars_f64("bond_force", vec![1.25, f64::NAN]),
                DataArray::scalars_i32("bond_state", vec![0, 3]),
                DataArray::I64 {
                    name: "bond_ends".into(),
                    components: 2,
                    values: vec![10, 11, 11, 12],
                },
            ],
            field_data: vec![("TimeValue".into(), 0.125), ("step".into(), 4.0)],
            ..PolyData::default()
        }
    }

    fn walls() -> PolyData {
        let mut points = Vec::new();
        points.extend(plane_quad([0.0; 3], [0.0, 0.0, 1.0], 2.0));
        points.extend(plane_quad([1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], 2.0));
        PolyData {
            points,
            polys: vec![vec![0, 1, 2, 3], vec![4, 5, 6, 7]],
            poly_data: vec![DataArray::scalars_i32("wall", vec![0, 1])],
            field_data: vec![("TimeValue".into(), 0.125)],
            ..PolyData::default()
        }
    }

    fn vtp(pd: &PolyData) -> String {
        String::from_utf8(vtp_bytes(pd).unwrap()).unwrap()
    }

    #[test]
    fn vtp_is_well_formed_with_expected_structure() {
        let xml = vtp(&sample());
        let tags = check_well_formed(&xml);
        assert_eq!(tags[0], "VTKFile");
        assert!(xml.contains(
            "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
        ));
        assert!(xml.contains(
            "<Piece NumberOfPoints=\"3\" NumberOfVerts=\"3\" NumberOfLines=\"2\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">"
        ));
        for t in [
            "FieldData",
            "PointData",
            "CellData",
            "Points",
            "Verts",
            "Lines",
        ] {
            assert_eq!(tags.iter().filter(|x| *x == t).count(), 1, "{t}");
        }
        assert!(!tags.iter().any(|t| t == "Polys"));
        assert!(xml.contains(
            "<DataArray type=\"Float64\" Name=\"velocity\" NumberOfComponents=\"3\" format=\"binary\">"
        ));
        assert!(xml.contains(
            "<DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"binary\">"
        ));
        assert!(xml.contains("<DataArray type=\"Int64\" Name=\"fragment\""));
        assert!(xml.contains("<DataArray type=\"Int32\" Name=\"material\""));

        let wall_xml = vtp(&walls());
        let tags = check_well_formed(&wall_xml);
        assert!(tags.iter().any(|t| t == "Polys"));
        assert!(
            !tags
                .iter()
                .any(|t| t == "Verts" || t == "Lines" || t == "PointData")
        );
    }

    #[test]
    fn base64_payloads_keep_exact_bits_and_headers() {
        let pd = sample();
        let xml = vtp(&pd);
        let p = payloads(&xml);
        let get = |name: &str| p.iter().find(|(n, _, _)| n == name).unwrap().2.clone();
        let names: Vec<&str> = p.iter().map(|(n, _, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "TimeValue",
                "step",
                "radius",
                "velocity",
                "angular_velocity",
                "fragment",
                "bonds",
                "material",
                "id",
                "bond_force",
                "bond_state",
                "bond_ends",
                "Points",
                "connectivity",
                "offsets",
                "connectivity",
                "offsets"
            ]
        );
        for a in &pd.point_data {
            let got = get(a.name());
            match a {
                DataArray::F64 { values, .. } => {
                    assert_eq!(
                        f64s(&got),
                        values.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
                    )
                }
                DataArray::I64 { values, .. } => assert_eq!(&i64s(&got), values),
                DataArray::I32 { values, .. } => assert_eq!(&i32s(&got), values),
            }
        }
        assert_eq!(f64s(&get("TimeValue")), [0.125f64.to_bits()]);
        let pts: Vec<u64> = pd.points.iter().flatten().map(|v| v.to_bits()).collect();
        assert_eq!(f64s(&get("Points")), pts);
        // The NaN payload survives, not just "some NaN".
        assert!(f64s(&get("velocity")).contains(&0x7ff8_0000_dead_beef));
        // Verts then lines: connectivity and end offsets.
        let cells: Vec<Vec<i64>> = p
            .iter()
            .filter(|(n, _, _)| n == "connectivity" || n == "offsets")
            .map(|(_, _, b)| i64s(b))
            .collect();
        assert_eq!(
            cells,
            [vec![0, 1, 2], vec![1, 2, 3], vec![0, 1, 1, 2], vec![2, 4]]
        );
    }

    #[test]
    fn cell_arrays_cover_verts_lines_and_polys_with_fills() {
        let mut pd = sample();
        // Add a polygon section too, sharing one name with the lines.
        pd.polys = vec![vec![0, 1, 2]];
        pd.poly_data = vec![
            DataArray::scalars_i32("bond_state", vec![9]),
            DataArray::scalars_f64("area", vec![2.0]),
        ];
        let xml = vtp(&pd);
        let p = payloads(&xml);
        let get = |name: &str| p.iter().find(|(n, _, _)| n == name).unwrap().2.clone();
        let nan = f64::NAN.to_bits();
        // 3 verts, 2 lines, 1 poly = 6 cells in VTK's order.
        assert_eq!(
            f64s(&get("bond_force")),
            [nan, nan, nan, 1.25f64.to_bits(), nan, nan]
        );
        assert_eq!(i32s(&get("bond_state")), [-1, -1, -1, 0, 3, 9]);
        assert_eq!(
            i64s(&get("bond_ends")),
            [-1, -1, -1, -1, -1, -1, 10, 11, 11, 12, -1, -1]
        );
        assert_eq!(
            f64s(&get("area")),
            [nan, nan, nan, nan, nan, 2.0f64.to_bits()]
        );
        // Lines-only piece: no fill at all.
        let pd = PolyData {
            points: vec![[0.0; 3]; 2],
            lines: vec![[0, 1]],
            line_data: vec![DataArray::scalars_i32("k", vec![7])],
            ..PolyData::default()
        };
        assert_eq!(i32s(&payloads(&vtp(&pd))[0].2), [7]);
    }

    #[test]
    fn empty_piece_is_still_complete() {
        let xml = vtp(&PolyData::default());
        let tags = check_well_formed(&xml);
        assert_eq!(
            tags,
            ["VTKFile", "PolyData", "Piece", "Points", "DataArray"]
        );
        let p = payloads(&xml);
        assert_eq!(p.len(), 1);
        assert!(p[0].2.is_empty());
    }

    #[test]
    fn names_are_escaped() {
        let pd = PolyData {
            points: vec![[0.0; 3]],
            verts: true,
            point_data: vec![DataArray::scalars_f64("a<b>&\"c'\td", vec![1.0])],
            ..PolyData::default()
        };
        let xml = vtp(&pd);
        check_well_formed(&xml);
        assert!(xml.contains("Name=\"a&lt;b&gt;&amp;&quot;c&apos;&#9;d\""));
    }

    #[test]
    fn invalid_input_is_rejected() {
        let err = |f: &dyn Fn(&mut PolyData)| {
            let mut pd = sample();
            f(&mut pd);
            vtp_bytes(&pd).unwrap_err()
        };
        assert!(matches!(
            err(&|pd| pd
                .point_data
                .push(DataArray::scalars_f64("short", vec![1.0]))),
            VtkError::Length {
                values: 1,
                tuples: 3,
                ..
            }
        ));
        assert!(matches!(
            err(&|pd| pd.point_data.push(DataArray::F64 {
                name: "z".into(),
                components: 0,
                values: vec![]
            })),
            VtkError::ZeroComponents { .. }
        ));
        assert!(matches!(
            err(&|pd| pd.point_data.push(DataArray::scalars_i32("id", vec![0; 3]))),
            VtkError::DuplicateName { .. }
        ));
        assert!(matches!(
            err(&|pd| pd.point_data.push(DataArray::scalars_i32("", vec![0; 3]))),
            VtkError::EmptyName { .. }
        ));
        assert!(matches!(
            err(&|pd| pd
                .point_data
                .push(DataArray::scalars_i32("a\u{1}", vec![0; 3]))),
            VtkError::BadChar { .. }
        ));
        assert!(matches!(
            err(&|pd| pd.lines[1] = [2, 3]),
            VtkError::PointIndex {
                index: 1,
                point: 3,
                points: 3,
                ..
            }
        ));
        assert!(matches!(
            err(&|pd| pd.polys = vec![vec![0, 1, 2], vec![0, 1]]),
            VtkError::DegeneratePolygon {
                index: 1,
                vertices: 2
            }
        ));
        assert!(matches!(
            err(&|pd| {
                pd.polys = vec![vec![0, 1, 2]];
                pd.poly_data = vec![DataArray::scalars_f64("bond_state", vec![1.0])];
            }),
            VtkError::CellArrayMismatch { .. }
        ));
        assert!(matches!(
            err(&|pd| pd.field_data.push(("step".into(), 1.0))),
            VtkError::DuplicateName {
                section: "field_data",
                ..
            }
        ));
    }

    #[test]
    fn pvd_lists_frames_in_order() {
        let entries = vec![
            (0.0, "particles_000000.vtp".to_string()),
            (0.1, "particles_000001.vtp".to_string()),
            (1e-300, "a&b.vtp".to_string()),
            (2.5e20, "dir/particles_000003.vtp".to_string()),
        ];
        let xml = String::from_utf8(pvd_bytes(&entries).unwrap()).unwrap();
        let tags = check_well_formed(&xml);
        assert_eq!(
            tags,
            [
                "VTKFile",
                "Collection",
                "DataSet",
                "DataSet",
                "DataSet",
                "DataSet"
            ]
        );
        assert!(xml.contains("<VTKFile type=\"Collection\" version=\"1.0\""));
        let sets: Vec<(f64, String)> = xml
            .lines()
            .filter(|l| l.contains("<DataSet"))
            .map(|l| {
                let attr = |k: &str| {
                    let v = l.split(&format!("{k}=\"")).nth(1).unwrap();
                    v[..v.find('"').unwrap()].to_owned()
                };
                (attr("timestep").parse().unwrap(), attr("file"))
            })
            .collect();
        let times: Vec<u64> = sets.iter().map(|s| s.0.to_bits()).collect();
        let expect: Vec<u64> = entries.iter().map(|e| e.0.to_bits()).collect();
        assert_eq!(times, expect, "timesteps round-trip exactly");
        assert_eq!(sets[2].1, "a&amp;b.vtp");
        assert_eq!(sets[3].1, "dir/particles_000003.vtp");
        assert!(xml.contains("timestep=\"1e-300\""), "no 300-digit decimals");

        assert!(matches!(
            pvd_bytes(&[(f64::NAN, "x.vtp".into())]),
            Err(VtkError::NonFiniteTime { index: 0, .. })
        ));
        assert!(matches!(
            pvd_bytes(&[(0.0, "a.vtp".into()), (f64::INFINITY, "b.vtp".into())]),
            Err(VtkError::NonFiniteTime { index: 1, .. })
        ));
        assert_eq!(
            pvd_bytes(&[(0.0, String::new())]),
            Err(VtkError::EmptyFile { index: 0 })
        );
        let empty = String::from_utf8(pvd_bytes(&[]).unwrap()).unwrap();
        assert_eq!(check_well_formed(&empty), ["VTKFile", "Collection"]);
    }

    #[test]
    fn plane_quad_is_a_ccw_square_on_the_plane() {
        let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let normals = [
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
            [0.0, 0.0, -3.0],
            [1.0, 0.0, 0.0],
            [0.0, -2.0, 0.0],
            [1.0, 2.0, -3.0],
            [-1e-9, 1e-9, -1.0],
        ];
        let p = [0.5, -1.0, 2.0];
        let h = 3.0;
        for n in normals {
            let q = plane_quad(p, n, h);
            let len = dot(n, n).sqrt();
            let unit = n.map(|c| c / len);
            // Centred on p.
            for i in 0..3 {
                let mean = q.iter().map(|c| c[i]).sum::<f64>() / 4.0;
                assert!((mean - p[i]).abs() < 1e-12, "{n:?}");
            }
            for k in 0..4 {
                let e = sub(q[(k + 1) % 4], q[k]);
                let e_next = sub(q[(k + 2) % 4], q[(k + 1) % 4]);
                // In the plane, side 2h, right angles, turning about +n.
                assert!(dot(sub(q[k], p), unit).abs() < 1e-12, "{n:?}");
                assert!((dot(e, e).sqrt() - 2.0 * h).abs() < 1e-12, "{n:?}");
                assert!(dot(e, e_next).abs() < 1e-9, "{n:?}");
                let turn = cross(e, e_next);
                assert!((dot(turn, unit) - 4.0 * h * h).abs() < 1e-9, "{n:?}");
            }
        }
        assert!(
            plane_quad(p, [0.0; 3], h)
                .iter()
                .flatten()
                .all(|c| c.is_nan())
        );
        assert!(
            plane_quad(p, [f64::NAN, 0.0, 1.0], h)
                .iter()
                .flatten()
                .all(|c| c.is_nan())
        );
    }

    #[test]
    fn output_is_deterministic() {
        assert_eq!(vtp_bytes(&sample()), vtp_bytes(&sample()));
    }

    // ---- Read-back with the real VTK library ------------------------------

    /// JSON for an f64 as `tests/vtk_readback.py` prints it: plain numbers,
    /// non-finite values as strings because JSON has no NaN.
    fn jf(v: f64) -> serde_json::Value {
        if v.is_nan() {
            "NaN".into()
        } else if v == f64::INFINITY {
            "Infinity".into()
        } else if v == f64::NEG_INFINITY {
            "-Infinity".into()
        } else {
            v.into()
        }
    }

    fn sha256_hex(bytes: &[u8]) -> String {
        use sha2::Digest as _;
        sha2::Sha256::digest(bytes)
            .iter()
            .fold(String::new(), |mut s, b| {
                let _ = write!(s, "{b:02x}");
                s
            })
    }

    /// The summary the script must print for an array: computed here from
    /// the values, independently of the writer's encoding.
    fn expect_array(
        name: &str,
        kind: &str,
        components: u8,
        values: &[serde_json::Value],
        raw: &[u8],
        minmax: (serde_json::Value, serde_json::Value),
    ) -> serde_json::Value {
        let c = usize::from(components);
        serde_json::json!({
            "name": name,
            "type": kind,
            "components": components,
            "tuples": values.len() / c,
            "min": minmax.0,
            "max": minmax.1,
            "first": if values.is_empty() { serde_json::Value::Null } else { values[..c].to_vec().into() },
            "sha256": sha256_hex(raw),
        })
    }

    fn expect_data(a: &DataArray) -> serde_json::Value {
        let mut raw = Vec::new();
        a.extend_le(&mut raw);
        match a {
            DataArray::F64 { values, .. } => {
                let finite = values.iter().copied().filter(|v| !v.is_nan());
                let min = finite
                    .clone()
                    .reduce(f64::min)
                    .map_or(serde_json::Value::Null, jf);
                let max = finite.reduce(f64::max).map_or(serde_json::Value::Null, jf);
                let vals: Vec<_> = values.iter().map(|&v| jf(v)).collect();
                expect_array(a.name(), "Float64", a.components(), &vals, &raw, (min, max))
            }
            DataArray::I64 { values, .. } => {
                let vals: Vec<_> = values.iter().map(|&v| v.into()).collect();
                let mm = (
                    values.iter().copied().min().into(),
                    values.iter().copied().max().into(),
                );
                expect_array(a.name(), "Int64", a.components(), &vals, &raw, mm)
            }
            DataArray::I32 { values, .. } => {
                let vals: Vec<_> = values.iter().map(|&v| v.into()).collect();
                let mm = (
                    values.iter().copied().min().into(),
                    values.iter().copied().max().into(),
                );
                expect_array(a.name(), "Int32", a.components(), &vals, &raw, mm)
            }
        }
    }

    /// VTK 9 stores cell offsets with a leading 0; hash them that way.
    fn expect_topology(cells: &[Vec<i64>]) -> serde_json::Value {
        let mut conn = Vec::new();
        let mut offs = 0i64.to_le_bytes().to_vec();
        let mut end = 0i64;
        for c in cells {
            for p in c {
                conn.extend(p.to_le_bytes());
            }
            end += c.len() as i64;
            offs.extend(end.to_le_bytes());
        }
        serde_json::json!({"connectivity_sha256": sha256_hex(&conn), "offsets_sha256": sha256_hex(&offs)})
    }

    fn expected_summary(pd: &PolyData, cell_data: &[DataArray]) -> serde_json::Value {
        let n_verts = if pd.verts { pd.points.len() } else { 0 };
        let mut pts = Vec::new();
        pd.points
            .iter()
            .flatten()
            .for_each(|v| pts.extend(v.to_le_bytes()));
        let verts: Vec<Vec<i64>> = (0..n_verts as i64).map(|i| vec![i]).collect();
        let lines: Vec<Vec<i64>> = pd.lines.iter().map(|l| l.map(i64::from).to_vec()).collect();
        let polys: Vec<Vec<i64>> = pd
            .polys
            .iter()
            .map(|p| p.iter().map(|&i| i64::from(i)).collect())
            .collect();
        let field: Vec<_> = pd
            .field_data
            .iter()
            .map(|(n, v)| expect_data(&DataArray::scalars_f64(n.clone(), vec![*v])))
            .collect();
        serde_json::json!({
            "points": pd.points.len(),
            "verts": n_verts,
            "lines": pd.lines.len(),
            "polys": pd.polys.len(),
            "strips": 0,
            "points_sha256": sha256_hex(&pts),
            "topology": {
                "verts": expect_topology(&verts),
                "lines": expect_topology(&lines),
                "polys": expect_topology(&polys),
            },
            "point_data": pd.point_data.iter().map(expect_data).collect::<Vec<_>>(),
            "cell_data": cell_data.iter().map(expect_data).collect::<Vec<_>>(),
            "field_data": field,
        })
    }

    /// Writes sample files with expected summaries, then, where an
    /// interpreter that imports `vtk` exists ($SINTER_VTK_PYTHON, default
    /// /usr/bin/python3), has `tests/vtk_readback.py` check them with the
    /// real reader. Without one it says so and passes, unless
    /// $SINTER_REQUIRE_VTK is set (for CI that installs python3-vtk9).
    #[test]
    fn readback_with_real_vtk() {
        let dir = std::env::temp_dir().join(format!("sinter_vtk_readback_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let write = |name: &str, bytes: &[u8]| std::fs::write(dir.join(name), bytes).unwrap();

        // The particle sample's cell data, padded by hand here (3 verts
        // first) rather than by the writer's merge, to check it.
        let particles = sample();
        let nan = f64::NAN;
        let particle_cells = [
            DataArray::scalars_f64("bond_force", vec![nan, nan, nan, 1.25, nan]),
            DataArray::scalars_i32("bond_state", vec![-1, -1, -1, 0, 3]),
            DataArray::I64 {
                name: "bond_ends".into(),
                components: 2,
                values: vec![-1, -1, -1, -1, -1, -1, 10, 11, 11, 12],
            },
        ];
        let wall = walls();
        let wall_cells = wall.poly_data.clone();
        let mut later = sample();
        later.points.iter_mut().for_each(|p| p[0] += 1.0);
        later.field_data[0].1 = 0.25;

        write("particles_0.vtp", &vtp_bytes(&particles).unwrap());
        write("particles_1.vtp", &vtp_bytes(&later).unwrap());
        write("walls_0.vtp", &vtp_bytes(&wall).unwrap());
        write("empty.vtp", &vtp_bytes(&PolyData::default()).unwrap());
        let pvd = pvd_bytes(&[
            (0.125, "particles_0.vtp".into()),
            (0.25, "particles_1.vtp".into()),
        ])
        .unwrap();
        write("particles.pvd", &pvd);

        let mut particles_expected = expected_summary(&particles, &particle_cells);
        particles_expected["time_steps"] = serde_json::json!([0.125]);
        let expectations = [
            ("particles_0.vtp", particles_expected.clone()),
            ("walls_0.vtp", expected_summary(&wall, &wall_cells)),
            ("empty.vtp", expected_summary(&PolyData::default(), &[])),
            (
                "particles.pvd",
                serde_json::json!({"collection": [
                    {"timestep": 0.125, "file": "particles_0.vtp", "summary": particles_expected},
                    {"timestep": 0.25, "file": "particles_1.vtp",
                     "summary": expected_summary(&later, &particle_cells)},
                ]}),
            ),
        ];
        for (file, expected) in &expectations {
            write(
                &format!("{file}.expected.json"),
                expected.to_string().as_bytes(),
            );
        }

        let python =
            std::env::var("SINTER_VTK_PYTHON").unwrap_or_else(|_| "/usr/bin/python3".into());
        let has_vtk = std::process::Command::new(&python)
            .args(["-c", "import vtk"])
            .output()
            .is_ok_and(|o| o.status.success());
        if !has_vtk {
            assert!(
                std::env::var_os("SINTER_REQUIRE_VTK").is_none(),
                "{python} cannot import vtk (apt-get install python3-vtk9)"
            );
            eprintln!("SKIPPED real-VTK read-back: {python} cannot import vtk; files in {dir:?}");
            return;
        }
        let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/vtk_readback.py");
        for (file, _) in &expectations {
            let out = std::process::Command::new(&python)
                .arg(&script)
                .arg("--check")
                .arg(dir.join(format!("{file}.expected.json")))
                .arg(dir.join(file))
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "{file}: {}\n{}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            );
        }
        // A broken file must fail the reader, so a pass above means something.
        write("broken.vtp", &vtp_bytes(&particles).unwrap()[..400]);
        let out = std::process::Command::new(&python)
            .arg(&script)
            .arg(dir.join("broken.vtp"))
            .output()
            .unwrap();
        assert!(!out.status.success(), "truncated file read without error");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
