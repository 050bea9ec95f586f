//! Unit tests of the renderer: PNG framing, depth order, views, planes,
//! bonds, palettes, overlays and byte-for-byte determinism.

use std::fs;

use super::*;

fn opts(w: u32, h: u32, view: View) -> RenderOpts {
    RenderOpts {
        width: w,
        height: h,
        view,
        ..RenderOpts::default()
    }
}

fn sphere(x: f64, y: f64, z: f64, r: f64, color: [u8; 3]) -> SphereGlyph {
    SphereGlyph {
        center: DVec3::new(x, y, z),
        radius: r,
        color,
    }
}

#[test]
fn png_signature_and_ihdr() {
    let img = Image::new(37, 21, [1, 2, 3]);
    let png = img.encode_png();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(&png[12..16], b"IHDR");
    assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), 37);
    assert_eq!(u32::from_be_bytes(png[20..24].try_into().unwrap()), 21);
    assert_eq!(png[24], 8, "bit depth");
    assert_eq!(png[25], 2, "colour type RGB");
}

#[test]
fn single_sphere_top_view() {
    let red = [220, 30, 30];
    let img = render(
        &[sphere(0.0, 0.0, 0.0, 2.4e-3, red)],
        &[],
        &[],
        &opts(101, 81, View::Top),
    );
    let c = img.pixel(50, 40);
    assert!(c[0] > 120 && c[0] > 2 * c[1] && c[0] > 2 * c[2], "{c:?}");
    for (x, y) in [(0, 0), (100, 0), (0, 80), (100, 80)] {
        assert_eq!(img.pixel(x, y), [255, 255, 255]);
    }
}

#[test]
fn nearer_sphere_wins_overlap() {
    let red = [220, 30, 30];
    let blue = [30, 30, 220];
    // Top view looks down −z, so larger z is nearer.
    let s = [
        sphere(-0.5, 0.0, 0.0, 1.0, blue),
        sphere(0.5, 0.0, 1.0, 1.0, red),
    ];
    for order in [[0, 1], [1, 0]] {
        let scene = [s[order[0]].clone(), s[order[1]].clone()];
        let img = render(&scene, &[], &[], &opts(120, 80, View::Top));
        // Scene spans x in [-1.5, 1.5]; x = 0 is the image centre.
        let c = img.pixel(60, 40);
        assert!(c[0] > 2 * c[2], "overlap should be red, got {c:?}");
    }
    // Seen from below (looking up +z) the blue one is nearer.
    let up = View::Custom {
        dir: DVec3::Z,
        up: DVec3::Y,
    };
    let img = render(&s, &[], &[], &opts(120, 80, up));
    let c = img.pixel(60, 40);
    assert!(
        c[2] > 2 * c[0],
        "overlap from below should be blue, got {c:?}"
    );
}

#[test]
fn side_differs_from_top_for_elongated_scene() {
    let col = bond_count_color(3);
    let scene: Vec<_> = (0..6)
        .map(|i| sphere(0.0, 0.0, i as f64 * 1.8, 1.0, col))
        .collect();
    let top = render(&scene, &[], &[], &opts(64, 64, View::Top));
    let side = render(&scene, &[], &[], &opts(64, 64, View::Side));
    assert_ne!(top.rgb, side.rgb);
    // From above the column is one large disc; from the side it is a
    // narrow vertical strip, so a point left of centre differs.
    assert_ne!(top.pixel(8, 32), [255, 255, 255]);
    assert_eq!(side.pixel(8, 32), [255, 255, 255]);
}

#[test]
fn empty_scene_is_background() {
    let bg = [12, 34, 56];
    let o = RenderOpts {
        background: bg,
        scale_bar_mm: Some(5.0),
        ..opts(40, 30, View::Iso)
    };
    let img = render(&[], &[], &[], &o);
    assert_eq!((img.width, img.height), (40, 30));
    assert!(img.rgb.chunks(3).all(|p| p == bg));
    // Zero size is clamped rather than producing an unencodable image.
    let img = render(&[], &[], &[], &opts(0, 0, View::Top));
    assert_eq!((img.width, img.height), (1, 1));
    assert!(!img.encode_png().is_empty());
}

fn busy_scene() -> (Vec<SphereGlyph>, Vec<LineGlyph>, Vec<PlaneGlyph>) {
    let mut s = Vec::new();
    let mut l = Vec::new();
    for i in 0..40u32 {
        let a = i as f64 * 0.7;
        let c = DVec3::new(a.cos() * 5.0, a.sin() * 5.0, (i % 3) as f64);
        s.push(SphereGlyph {
            center: c,
            radius: 1.0,
            color: fragment_color(i as u64, i == 0),
        });
        if i > 0 {
            l.push(LineGlyph {
                a: s[i as usize - 1].center,
                b: c,
                radius: 0.2,
                color: [90, 90, 90],
            });
        }
    }
    let p = vec![PlaneGlyph {
        point: DVec3::new(0.0, 0.0, -1.0),
        normal: DVec3::Z,
        half_size: 7.0,
        color: [80, 120, 200],
        alpha: 0.3,
    }];
    (s, l, p)
}

#[test]
fn deterministic_bytes() {
    let (s, l, p) = busy_scene();
    let o = RenderOpts {
        label: Some("t = 1.20 ms".into()),
        scale_bar_mm: Some(2000.0),
        ..opts(160, 120, View::Iso)
    };
    let a = render(&s, &l, &p, &o).encode_png();
    let b = render(&s, &l, &p, &o).encode_png();
    assert_eq!(a, b);
    // Thread count must not matter either.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let c = pool.install(|| render(&s, &l, &p, &o).encode_png());
    assert_eq!(a, c);
}

#[test]
fn edge_on_plane_still_visible() {
    let plate = PlaneGlyph {
        point: DVec3::ZERO,
        normal: DVec3::Z,
        half_size: 1.0,
        color: [0, 0, 200],
        alpha: 0.3,
    };
    let o = RenderOpts {
        bounds: Some((DVec3::splat(-1.5), DVec3::splat(1.5))),
        ..opts(60, 60, View::Side)
    };
    let img = render(&[], &[], &[plate], &o);
    assert_ne!(img.pixel(30, 30), [255, 255, 255]);
    assert_eq!(img.pixel(30, 10), [255, 255, 255]);
}

#[test]
fn bond_line_drawn_between_spheres() {
    let s = [
        sphere(-3.0, 0.0, 0.0, 1.0, [200, 0, 0]),
        sphere(3.0, 0.0, 0.0, 1.0, [200, 0, 0]),
    ];
    let l = [LineGlyph {
        a: s[0].center,
        b: s[1].center,
        radius: 0.2,
        color: [0, 160, 0],
    }];
    let o = opts(100, 40, View::Top);
    let img = render(&s, &l, &[], &o);
    let c = img.pixel(50, 20);
    assert!(c[1] > c[0] && c[1] > c[2], "{c:?}");
    let img = render(&s, &[], &[], &o);
    assert_eq!(img.pixel(50, 20), [255, 255, 255]);
}

#[test]
fn palettes() {
    assert_eq!(bond_count_color(7), bond_count_color(3));
    let all: Vec<_> = (0..4).map(bond_count_color).collect();
    for i in 0..4 {
        for j in i + 1..4 {
            assert_ne!(all[i], all[j]);
        }
    }
    assert_eq!(fragment_color(5, false), fragment_color(5, false));
    assert_ne!(fragment_color(1, false), fragment_color(2, false));
    assert_eq!(fragment_color(1, true), fragment_color(99, true));
}

#[test]
fn legend_and_label_draw_ink() {
    let mut img = Image::new(400, 300, [255, 255, 255]);
    legend_bonds(&mut img);
    let green = bond_count_color(3);
    assert!(img.rgb.chunks(3).any(|p| p == green));
    let o = RenderOpts {
        label: Some("t = 1.20 ms".into()),
        ..opts(200, 100, View::Top)
    };
    let img = render(&[], &[], &[], &o);
    assert!(img.rgb.chunks(3).any(|p| p[0] < 100));
}

#[test]
fn write_png_roundtrip_file() {
    let dir = std::env::temp_dir().join(format!("sinter_render_{}", std::process::id()));
    fs::create_dir_all(&dir).unwrap();
    let path = dir.join("frame.png");
    let img = Image::new(8, 4, [9, 9, 9]);
    img.write_png(&path).unwrap();
    assert_eq!(fs::read(&path).unwrap(), img.encode_png());
    // No temporary file left behind.
    assert_eq!(fs::read_dir(&dir).unwrap().count(), 1);
    fs::remove_dir_all(&dir).unwrap();
}
