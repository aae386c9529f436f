//! Textures: sRGB decoding, texel precision (f32 for 8-bit, FP16 for 16-bit, as Mitsuba 3.9.1), Mitsuba's uv → texel mapping (no v flip, texel
//! centres at half-integers), filters and wrap modes, `to_uv`, checkerboard, file loading.

use ptlab::math::{Mat3, Rgb, Vec2, Vec3};
use ptlab::texture::{Bitmap, BitmapOptions, TexFilter, Texture, WrapMode};
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ptlab-texture-test-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn write_png(
    path: &Path,
    w: u32,
    h: u32,
    color: png::ColorType,
    depth: png::BitDepth,
    data: &[u8],
    palette: Option<&[u8]>,
) {
    let f = std::fs::File::create(path).unwrap();
    let mut enc = png::Encoder::new(std::io::BufWriter::new(f), w, h);
    enc.set_color(color);
    enc.set_depth(depth);
    if let Some(p) = palette {
        enc.set_palette(p.to_vec());
    }
    enc.write_header().unwrap().write_image_data(data).unwrap();
}

/// Mitsuba's sRGB → linear curve in f32: Mitsuba 3.9.1 keeps 8-bit textures as `uint8` and
/// decodes at lookup (no FP16 rounding; its texel values equal this to 10⁻⁷).
fn mitsuba_8bit(v: u8) -> f32 {
    let x = v as f32 / 255.0;
    if x <= 0.04045 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }
}

/// 8-bit RGB: texels are sRGB-decoded in f32 (Mitsuba 3.9.1's values for 128 and 10:
/// 0.21586041, 0.0030352699); `raw` keeps `v/255`. uv (¼, ¼) of a 2×2 image is the centre of the top-left
/// texel, i.e. the first pixel of the file (no v flip).
#[test]
fn png_srgb_decoding_and_orientation() {
    let p = tmp("rgb8.png");
    #[rustfmt::skip]
    let data = [128, 10, 255,   0, 0, 0,
                  0,  0,   0,  64, 64, 64];
    write_png(
        &p,
        2,
        2,
        png::ColorType::Rgb,
        png::BitDepth::Eight,
        &data,
        None,
    );
    let t = Texture::load_bitmap(&p, BitmapOptions::default()).unwrap();
    let c = t.eval(Vec2::new(0.25, 0.25));
    assert_eq!(
        c,
        Rgb::new(mitsuba_8bit(128), mitsuba_8bit(10), mitsuba_8bit(255))
    );
    assert!((c.x - 0.215_860_41).abs() < 2e-7 && (c.y - 0.003_035_27).abs() < 2e-9 && c.z == 1.0);
    assert_eq!(t.eval(Vec2::new(0.75, 0.75)), Rgb::splat(mitsuba_8bit(64)));
    let raw = Texture::load_bitmap(
        &p,
        BitmapOptions {
            raw: true,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(raw.eval(Vec2::new(0.25, 0.25)).x, 128.0 / 255.0);
}

/// 16-bit grey is decoded with the same curve, rounded to f16 (Mitsuba stores 16-bit
/// textures as FP16) and broadcast; palette images are expanded.
#[test]
fn png_16bit_grey_and_palette() {
    let p = tmp("grey16.png");
    let v: u16 = 40000;
    let data = [
        v.to_be_bytes(),
        v.to_be_bytes(),
        v.to_be_bytes(),
        v.to_be_bytes(),
    ]
    .concat();
    write_png(
        &p,
        2,
        2,
        png::ColorType::Grayscale,
        png::BitDepth::Sixteen,
        &data,
        None,
    );
    let t = Texture::load_bitmap(&p, BitmapOptions::default()).unwrap();
    let x = v as f32 / 65535.0;
    let e = half::f16::from_f32(((x + 0.055) / 1.055).powf(2.4)).to_f32();
    assert_eq!(t.eval(Vec2::new(0.3, 0.6)), Rgb::splat(e));
    let q = tmp("pal.png");
    write_png(
        &q,
        2,
        1,
        png::ColorType::Indexed,
        png::BitDepth::Eight,
        &[0, 1],
        Some(&[255, 0, 0, 0, 0, 255]),
    );
    let t = Texture::load_bitmap(
        &q,
        BitmapOptions {
            filter: TexFilter::Nearest,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(t.eval(Vec2::new(0.2, 0.5)), Rgb::new(1.0, 0.0, 0.0));
    assert_eq!(t.eval(Vec2::new(0.8, 0.5)), Rgb::new(0.0, 0.0, 1.0));
}

/// EXR textures load linear and unrounded; a missing JPEG is an error naming the file.
#[test]
fn exr_texture_and_jpeg_error() {
    let p = tmp("tex.exr");
    exr::prelude::write_rgb_file(&p, 3, 2, |x, y| {
        (x as f32 * 0.1, y as f32 * 0.3, 0.123_456_7f32)
    })
    .unwrap();
    let t = Texture::load_bitmap(
        &p,
        BitmapOptions {
            filter: TexFilter::Nearest,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(t.eval(Vec2::new(0.9, 0.9)), Rgb::new(0.2, 0.3, 0.123_456_7));
    assert_eq!(t.max_value(), 0.3);
    let err = Texture::load_bitmap(
        Path::new("/nonexistent/photo.jpg"),
        BitmapOptions::default(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("photo.jpg"), "{err}");
    let p = tmp("broken.jpg");
    std::fs::write(&p, b"\xff\xd8\xff\xe0 not really a jpeg").unwrap();
    let err = Texture::load_bitmap(&p, BitmapOptions::default()).unwrap_err();
    assert!(
        err.to_string().contains("not a readable JPEG") && err.to_string().contains("broken.jpg"),
        "{err}"
    );
    let err = Texture::load_bitmap(Path::new("/nonexistent/a.png"), BitmapOptions::default())
        .unwrap_err();
    assert!(err.to_string().contains("/nonexistent/a.png"));
}

fn bitmap(filter: TexFilter, wrap: WrapMode, to_uv: Mat3) -> Texture {
    // 2×2: top row (a, b), bottom row (c, d).
    Texture::Bitmap(Bitmap {
        width: 2,
        height: 2,
        pixels: vec![
            Vec3::splat(1.0),
            Vec3::splat(2.0),
            Vec3::splat(3.0),
            Vec3::splat(5.0),
        ],
        options: BitmapOptions {
            raw: false,
            filter,
            wrap,
            to_uv,
        },
    })
}

/// Bilinear lookup by hand: `p = uv · res − ½`; at uv (½, ½) all four texels weigh ¼ →
/// (1 + 2 + 3 + 5)/4 = 2.75; at uv (0.375, 0.25): p = (0.25, 0) → 0.75·1 + 0.25·2 = 1.25;
/// at uv (0, 0): p = (−½, −½), texels −1 and 0 → repeat: all four ¼ = 2.75; clamp: texel
/// (0,0) = 1; mirror: −1 ↦ 0, so also 1. Nearest: texel ⌊uv · res⌋.
#[test]
fn bilinear_and_nearest_by_hand() {
    let id = Mat3::IDENTITY;
    let b = bitmap(TexFilter::Bilinear, WrapMode::Repeat, id);
    assert_eq!(b.eval(Vec2::new(0.5, 0.5)).x, 2.75);
    assert_eq!(b.eval(Vec2::new(0.375, 0.25)).x, 1.25);
    assert_eq!(b.eval(Vec2::new(0.0, 0.0)).x, 2.75);
    assert_eq!(
        bitmap(TexFilter::Bilinear, WrapMode::Clamp, id)
            .eval(Vec2::ZERO)
            .x,
        1.0
    );
    assert_eq!(
        bitmap(TexFilter::Bilinear, WrapMode::Mirror, id)
            .eval(Vec2::ZERO)
            .x,
        1.0
    );
    // Mirror vs repeat one tile over: u = 1.25 mirrors to texel 1, repeats to texel 0.
    assert_eq!(
        bitmap(TexFilter::Nearest, WrapMode::Mirror, id)
            .eval(Vec2::new(1.25, 0.25))
            .x,
        2.0
    );
    assert_eq!(
        bitmap(TexFilter::Nearest, WrapMode::Repeat, id)
            .eval(Vec2::new(1.25, 0.25))
            .x,
        1.0
    );
    assert_eq!(
        bitmap(TexFilter::Nearest, WrapMode::Clamp, id)
            .eval(Vec2::new(7.0, -3.0))
            .x,
        2.0
    );
    let n = bitmap(TexFilter::Nearest, WrapMode::Repeat, id);
    assert_eq!(n.eval(Vec2::new(0.74, 0.2)).x, 2.0);
    assert_eq!(n.eval(Vec2::new(0.2, 0.74)).x, 3.0);
    // to_uv scales uv before the lookup: uv' = 2 uv.
    let s = bitmap(
        TexFilter::Nearest,
        WrapMode::Repeat,
        Mat3::from_scale(Vec2::splat(2.0)),
    );
    assert_eq!(s.eval(Vec2::new(0.37, 0.12)).x, 2.0);
    assert_eq!(b.max_value(), 5.0);
}

/// Mitsuba's checkerboard: `color0` where `frac(u) > ½` and `frac(v) > ½` agree.
#[test]
fn checkerboard() {
    let (c0, c1) = (Rgb::splat(0.4), Rgb::splat(0.2));
    let t = Texture::Checkerboard {
        color0: c0,
        color1: c1,
        to_uv: Mat3::IDENTITY,
    };
    assert_eq!(t.eval(Vec2::new(0.1, 0.1)), c0);
    assert_eq!(t.eval(Vec2::new(0.6, 0.6)), c0);
    assert_eq!(t.eval(Vec2::new(0.6, 0.1)), c1);
    assert_eq!(t.eval(Vec2::new(0.1, 0.6)), c1);
    assert_eq!(t.eval(Vec2::new(0.5, 0.1)), c0); // 0.5 is the lower half
    assert_eq!(t.eval(Vec2::new(-0.3, 0.2)), c1); // frac(−0.3) = 0.7
    let s = Texture::Checkerboard {
        color0: c0,
        color1: c1,
        to_uv: Mat3::from_scale(Vec2::splat(4.0)),
    };
    assert_eq!(s.eval(Vec2::new(0.15, 0.05)), c1); // uv' = (0.6, 0.2)
    assert_eq!(t.max_value(), 0.4);
}

/// JPEG textures decode like Mitsuba's (libjpeg, sRGB → linear in f32). The reference
/// values are Mitsuba 3.9.1's decoded linear channel means, printed by
/// `scripts/make-materials-jpeg.py`. `jpeg-decoder` is not bit-exact with libjpeg: its
/// integer IDCT rounds differently from libjpeg's `islow` (greyscale mean measured +0.053 %,
/// held to 0.1 %), and its chroma upsampling and colour conversion add more on the 4:2:0
/// colour file (measured +0.03 %, −0.07 %, +0.40 %, held to 0.5 %) — which is why the
/// `materials` scene uses the greyscale file.
#[test]
fn jpeg_textures_decode_like_mitsuba() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/scenes/materials/textures");
    let mean = |name: &str| {
        let Texture::Bitmap(b) =
            Texture::load_bitmap(&dir.join(name), BitmapOptions::default()).unwrap()
        else {
            panic!("{name}: not a bitmap");
        };
        assert_eq!((b.width, b.height), (64, 64));
        let mut m = [0f64; 3];
        for p in &b.pixels {
            for (a, v) in m.iter_mut().zip(p.to_array()) {
                *a += v as f64 / b.pixels.len() as f64;
            }
        }
        m
    };
    let grey = mean("tiles.jpg");
    for g in grey {
        assert!(
            (g / 0.187_333_8 - 1.0).abs() < 1e-3,
            "greyscale mean {g} vs Mitsuba 0.1873338"
        );
    }
    let rgb = mean("tiles-rgb.jpg");
    for (ch, want) in [0.266_633_3, 0.241_801_0, 0.157_654_2]
        .into_iter()
        .enumerate()
    {
        assert!(
            (rgb[ch] / want - 1.0).abs() < 5e-3,
            "channel {ch}: mean {} vs Mitsuba {want}",
            rgb[ch]
        );
    }
}

/// The other formats Mitsuba reads, from small files written here: Radiance RGBE (flat
/// and run-length encoded, written by the `image` crate's encoder, which uses RLE for
/// widths 8..32767), PFM (bottom-up rows, little-endian), BMP and TGA (uncompressed and
/// RLE, hand-written). Float formats keep their values (RGBE to its 8-bit mantissa
/// precision), 8-bit formats get the same sRGB decoding as PNG; every file reads top row
/// first; the environment map reads them too; lying headers are refused.
#[test]
fn hdr_pfm_bmp_tga_textures() {
    use ptlab::texture::bitmap::{load, load_linear_rgb};
    let opts = BitmapOptions::default();
    // RGBE, 9 × 2 (RLE rows) and 3 × 1 (flat).
    for w in [9u32, 3] {
        let h = if w == 9 { 2 } else { 1 };
        let px: Vec<image::Rgb<f32>> = (0..w * h)
            .map(|i| image::Rgb([0.5 + i as f32, 2.0f32.powi(i as i32 % 5), 0.125]))
            .collect();
        let p = tmp(&format!("t{w}.hdr"));
        let f = std::io::BufWriter::new(std::fs::File::create(&p).unwrap());
        image::codecs::hdr::HdrEncoder::new(f)
            .encode(&px, w as usize, h as usize)
            .unwrap();
        let b = load(&p, opts).unwrap();
        assert_eq!((b.width, b.height), (w, h));
        for (got, want) in b.pixels.iter().zip(&px) {
            let want = Vec3::new(want[0], want[1], want[2]);
            assert!(
                ((*got - want).abs() / want.max(Vec3::splat(1e-3))).max_element() < 1.0 / 64.0,
                "{got} {want}"
            );
        }
        let (lw, lh, lin) = load_linear_rgb(&p).unwrap();
        assert_eq!((lw, lh, &lin), (w, h, &b.pixels));
    }
    // PFM: 2 × 2, rows bottom-up on disk.
    let p = tmp("t.pfm");
    let mut f = b"PF\n2 2\n-1.0\n".to_vec();
    for v in [1.0f32, 0., 0., 2., 0., 0., 3., 0., 0., 4., 0., 0.] {
        f.extend_from_slice(&v.to_le_bytes());
    }
    std::fs::write(&p, &f).unwrap();
    let b = load(&p, opts).unwrap();
    assert_eq!(
        b.pixels.iter().map(|c| c.x).collect::<Vec<_>>(),
        [3.0, 4.0, 1.0, 2.0]
    );
    // BMP: 2 × 2, 24-bit, bottom-up rows padded to 4 bytes, pixels stored BGR.
    let (a, c) = ([200u8, 100, 50], [10u8, 128, 255]); // RGB of the top-left and bottom-right
    let mut bmp = Vec::new();
    bmp.extend_from_slice(b"BM");
    bmp.extend_from_slice(&(54u32 + 16).to_le_bytes());
    bmp.extend_from_slice(&[0, 0, 0, 0]);
    bmp.extend_from_slice(&54u32.to_le_bytes());
    bmp.extend_from_slice(&40u32.to_le_bytes());
    bmp.extend_from_slice(&2i32.to_le_bytes());
    bmp.extend_from_slice(&2i32.to_le_bytes());
    bmp.extend_from_slice(&1u16.to_le_bytes());
    bmp.extend_from_slice(&24u16.to_le_bytes());
    bmp.extend_from_slice(&[0u8; 24]);
    let bgr = |p: [u8; 3]| [p[2], p[1], p[0]];
    let z = [0u8; 3];
    for row in [[z, c], [a, z]] {
        // bottom row first
        bmp.extend_from_slice(&bgr(row[0]));
        bmp.extend_from_slice(&bgr(row[1]));
        bmp.extend_from_slice(&[0, 0]);
    }
    let p = tmp("t.bmp");
    std::fs::write(&p, &bmp).unwrap();
    let b = load(&p, opts).unwrap();
    let dec = |p: [u8; 3]| Vec3::new(mitsuba_8bit(p[0]), mitsuba_8bit(p[1]), mitsuba_8bit(p[2]));
    assert!(
        (b.pixels[0] - dec(a)).abs().max_element() < 1e-6,
        "{}",
        b.pixels[0]
    );
    assert!(
        (b.pixels[3] - dec(c)).abs().max_element() < 1e-6,
        "{}",
        b.pixels[3]
    );
    let raw = load(&p, BitmapOptions { raw: true, ..opts }).unwrap();
    assert!(
        (raw.pixels[0] - Vec3::new(200.0, 100.0, 50.0) / 255.0)
            .abs()
            .max_element()
            < 1e-6
    );
    // TGA: 3 × 1 true-colour, top-left origin (descriptor bit 5), uncompressed (type 2) and
    // run-length encoded (type 10: one run of 2 `a` pixels, one raw packet with `c`).
    for (ty, body) in [
        (2u8, [bgr(a), bgr(a), bgr(c)].concat()),
        (
            10u8,
            [vec![0x81], bgr(a).to_vec(), vec![0x00], bgr(c).to_vec()].concat(),
        ),
    ] {
        let mut tga = vec![0u8, 0, ty, 0, 0, 0, 0, 0, 0, 0, 0, 0];
        tga.extend_from_slice(&3u16.to_le_bytes());
        tga.extend_from_slice(&1u16.to_le_bytes());
        tga.extend_from_slice(&[24, 0x20]);
        tga.extend_from_slice(&body);
        let p = tmp(&format!("t{ty}.tga"));
        std::fs::write(&p, &tga).unwrap();
        let b = load(&p, opts).unwrap_or_else(|e| panic!("type {ty}: {e}"));
        assert_eq!((b.width, b.height), (3, 1));
        for (got, want) in b.pixels.iter().zip([a, a, c]) {
            assert!(
                (*got - dec(want)).abs().max_element() < 1e-6,
                "type {ty}: {got}"
            );
        }
    }
    // A BMP header claiming 60000² pixels in a 70-byte file is refused before decoding.
    let mut lie = bmp.clone();
    lie[18..22].copy_from_slice(&60000i32.to_le_bytes());
    lie[22..26].copy_from_slice(&60000i32.to_le_bytes());
    let p = tmp("lie.bmp");
    std::fs::write(&p, &lie).unwrap();
    let e = load(&p, opts).unwrap_err().to_string();
    assert!(e.contains("lie.bmp") && e.contains("at most"), "{e}");
    // Unknown extensions name every format.
    let e = load(&tmp("t.gif"), opts).unwrap_err().to_string();
    assert!(e.contains(".hdr/.rgbe, .pfm, .bmp or .tga"), "{e}");
}
