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
    let src =
        r#"(bodies: [(name: "a", source: File("a.ron"), material: "glass", velocity: (0, 0, 0))])"#;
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
            "-2.5e-3", "1e5", "2.5E+3", ".5", "1.", "1.0f32", "inf", "-inf", "+inf", "NaN", "-NaN"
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
    assert!(matches!(&root.find(&path("type")).unwrap().kind, NodeKind::Ident(n) if n == "match"));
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
    assert!(matches!(&root.find(&path("type")).unwrap().kind, NodeKind::Ident(n) if n == "x.y"));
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
    "(", ")", "[", "]", "{", "}", ",", ":", "\"", "'", "r#", "#", "#![", "/*", "*/", "//", "\n",
    " ", "\r\n", "a", "Some", "None", "1", "-", "+", ".", "e", "0x", "\\", "\\u{", "é", "😀", "b",
    "r", "inf", "true", "!", "_", "9", "x:", "Time(", "br\"",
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

#[test]
fn duplicate_map_keys_are_found_at_the_second_key() {
    let src =
        "(materials: {\"glass\": (a: 1), \"steel\": (a: 2),\n  \"glass\": (a: 3)}, m: {1: 2})";
    let root = parse(src).unwrap();
    let d = duplicate_key(&root).expect("a duplicate");
    assert_eq!(d.key, "glass");
    assert_eq!(display_path(&d.map), "materials");
    assert_eq!(line_col(src, d.second.start), LineCol { line: 2, col: 3 });
    assert_eq!(line_col(src, d.first.start), LineCol { line: 1, col: 14 });
    // Nested maps, bare keys, and the earliest repeat wins.
    let src = "{a: {x: 1, y: 2, x: 3}, b: 1, a: 2}";
    let d = duplicate_key(&parse(src).unwrap()).unwrap();
    assert_eq!((d.key.as_str(), display_path(&d.map).as_str()), ("x", "a"));
    assert!(duplicate_key(&parse("{a: 1, b: {a: 1}}").unwrap()).is_none());
    // The map's path through structs, lists and map keys.
    let src = "(bodies: [(n: 1), (n: 2, m: {\"s\": {q: 1, q: 2}})])";
    let d = duplicate_key(&parse(src).unwrap()).unwrap();
    assert_eq!(d.key, "q");
    assert_eq!(display_path(&d.map), "bodies[1].m.s");
}
