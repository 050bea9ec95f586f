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

//!
//! # Layout of the code
//!
//! This file holds the data model ([`DataArray`], [`PolyData`]), the
//! errors and the three entry points; `xml` validates a piece and writes
//! its XML (arrays, cells, escaping), the part no caller needs to read.

// Writing into a String cannot fail, so `write!` results are dropped.
use std::fmt::Write as _;

#[cfg(test)]
mod tests;
mod xml;

use xml::{check_chars, escape_attr, merged_cell_arrays, push_array, push_cells, validate};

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
