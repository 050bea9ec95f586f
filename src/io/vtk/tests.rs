//! Unit tests of the VTK writer: well-formed XML, exact bits through
//! base64, cell data fills, escaping, refused input, collections, and a
//! read-back with the real VTK library when it is installed.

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
            text.chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '/' | '=' | ' ' | '\n')),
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
    use base64::engine::general_purpose::STANDARD as BASE64;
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

    let python = std::env::var("SINTER_VTK_PYTHON").unwrap_or_else(|_| "/usr/bin/python3".into());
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
