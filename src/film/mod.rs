//! The film: per-pixel accumulation, and image output.
//!
//! Each pixel keeps f64 sums of its samples (and of their squares, for the per-pixel
//! standard error). f64 keeps the sum exact enough for 10⁶ samples of f32 radiance
//! (relative rounding ~1e-16 · 10⁶ ≪ f32's 6e-8), and samples are always added one at a
//! time in index order, so an image built progressively (interactive frames, resumed
//! checkpoints) is bit-identical to one built in a single pass.

pub mod channels;
pub mod exr_io;
pub mod filter;
pub mod nonfinite;
pub mod png_io;

use crate::math::Rgb;
use crate::scene::FilmDesc;
use crate::scene::plugins::Builder;
use crate::scene::plugins::registry::{Ctor, Registry};
use crate::scene::props::{Class, Props};
use filter::Filter;
use serde::{Deserialize, Serialize};

/// Sums of one pixel's samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PixelAccum {
    pub sum: [f64; 3],
    pub sum_sq: [f64; 3],
    /// Finite samples added.
    pub count: u32,
    /// Non-finite (NaN/Inf) samples seen and dropped.
    pub dropped: u32,
}

impl PixelAccum {
    /// Adds one sample; a non-finite one is counted and dropped, never accumulated.
    #[inline]
    pub fn add(&mut self, l: Rgb) {
        if !l.is_finite() {
            self.dropped += 1;
            return;
        }
        for c in 0..3 {
            let v = l[c] as f64;
            self.sum[c] += v;
            self.sum_sq[c] += v * v;
        }
        self.count += 1;
    }

    /// The pixel estimate (box filter: mean of the finite samples).
    pub fn mean(&self) -> [f64; 3] {
        if self.count == 0 {
            return [0.0; 3];
        }
        let n = self.count as f64;
        [self.sum[0] / n, self.sum[1] / n, self.sum[2] / n]
    }

    /// Standard error of the mean per channel, from the sample variance (valid for
    /// independent samples; correlated samplers need independent batches instead).
    pub fn std_error(&self) -> [f64; 3] {
        if self.count < 2 {
            return [0.0; 3];
        }
        let n = self.count as f64;
        let mut out = [0.0; 3];
        for (c, o) in out.iter_mut().enumerate() {
            let mean = self.sum[c] / n;
            let var = ((self.sum_sq[c] - n * mean * mean) / (n - 1.0)).max(0.0);
            *o = (var / n).sqrt();
        }
        out
    }
}

/// An axis-aligned pixel rectangle `[x0, x1) × [y0, y1)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Rect {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl Rect {
    pub fn new(x0: u32, y0: u32, x1: u32, y1: u32) -> Self {
        Rect { x0, y0, x1, y1 }
    }
    pub fn width(&self) -> u32 {
        self.x1 - self.x0
    }
    pub fn height(&self) -> u32 {
        self.y1 - self.y0
    }
    pub fn area(&self) -> u64 {
        self.width() as u64 * self.height() as u64
    }
}

/// Accumulated image.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Film {
    pub width: u32,
    pub height: u32,
    /// Row-major, top row first.
    pub pixels: Vec<PixelAccum>,
}

impl Film {
    pub fn new(width: u32, height: u32) -> Self {
        Film {
            width,
            height,
            pixels: vec![PixelAccum::default(); width as usize * height as usize],
        }
    }

    pub fn pixel(&self, x: u32, y: u32) -> &PixelAccum {
        &self.pixels[y as usize * self.width as usize + x as usize]
    }

    /// Copies a rectangle's accumulators (row-major, `rect.area()` long) into the film.
    pub fn write_rect(&mut self, rect: Rect, data: &[PixelAccum]) {
        let w = rect.width() as usize;
        for (row, y) in (rect.y0..rect.y1).enumerate() {
            let start = y as usize * self.width as usize + rect.x0 as usize;
            self.pixels[start..start + w].copy_from_slice(&data[row * w..(row + 1) * w]);
        }
    }

    /// Copies a rectangle's accumulators out of the film (row-major).
    pub fn read_rect(&self, rect: Rect, out: &mut Vec<PixelAccum>) {
        out.clear();
        for y in rect.y0..rect.y1 {
            let start = y as usize * self.width as usize + rect.x0 as usize;
            out.extend_from_slice(&self.pixels[start..start + rect.width() as usize]);
        }
    }

    /// Pixel means as f32 RGB (what the EXR holds).
    pub fn to_rgb(&self) -> Vec<[f32; 3]> {
        self.pixels
            .iter()
            .map(|p| {
                let m = p.mean();
                [m[0] as f32, m[1] as f32, m[2] as f32]
            })
            .collect()
    }

    /// Per-pixel standard error of the mean as f32 RGB.
    pub fn to_stderr_rgb(&self) -> Vec<[f32; 3]> {
        self.pixels
            .iter()
            .map(|p| {
                let s = p.std_error();
                [s[0] as f32, s[1] as f32, s[2] as f32]
            })
            .collect()
    }

    /// Total non-finite samples dropped.
    pub fn dropped(&self) -> u64 {
        self.pixels.iter().map(|p| p.dropped as u64).sum()
    }

    /// FNV-1a hash of the exact accumulator bits: equal hashes ⇔ bit-identical images
    /// (what the determinism tests compare).
    pub fn hash(&self) -> u64 {
        let mut h = crate::scene::Fnv1a::default();
        for p in &self.pixels {
            for c in 0..3 {
                h.update(&p.sum[c].to_bits().to_le_bytes());
                h.update(&p.sum_sq[c].to_bits().to_le_bytes());
            }
            h.update(&p.count.to_le_bytes());
            h.update(&p.dropped.to_le_bytes());
        }
        h.finish()
    }
}

/// Peak bytes one film pixel costs over a render: its accumulator, the copy of it that
/// `checkpoint::render_passes` keeps while a pass is in flight, and three RGB f32 images
/// (mean, standard error, the EXR encoder's buffer).
pub const PEAK_BYTES_PER_PIXEL: u64 = 2 * std::mem::size_of::<PixelAccum>() as u64 + 3 * 12;

/// Estimated peak memory of rendering a `width × height` film ([`PEAK_BYTES_PER_PIXEL`]).
pub fn memory_estimate(width: u32, height: u32) -> u64 {
    width as u64 * height as u64 * PEAK_BYTES_PER_PIXEL
}

/// Refuses a film whose [`memory_estimate`] exceeds the memory available now (Linux
/// `MemAvailable`; no limit where that cannot be read), so that an absurd resolution is
/// an error before anything is allocated rather than an out-of-memory abort mid-render.
pub fn check_memory(width: u32, height: u32) -> crate::Result<()> {
    let need = memory_estimate(width, height);
    match available_memory() {
        Some(avail) if need > avail => Err(crate::Error::Invalid(format!(
            "a {width}x{height} film needs about {} of memory ({PEAK_BYTES_PER_PIXEL} bytes per \
             pixel), but only {} is available; expected a smaller resolution",
            gib(need),
            gib(avail)
        ))),
        _ => Ok(()),
    }
}

fn gib(bytes: u64) -> String {
    format!("{:.1} GiB", bytes as f64 / (1u64 << 30) as f64)
}

/// `MemAvailable` of `/proc/meminfo`, in bytes.
fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Checks, before any work, that `path` can be written the way [`write_atomic`] will
/// write it: its folder exists and a file can be created there (the probe is removed).
pub fn check_writable(path: &std::path::Path) -> crate::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => std::path::Path::new("."),
    };
    let not_writable = |why: String| {
        crate::Error::Invalid(format!(
            "{}: output path is not writable ({why}); expected a file in an existing, \
             writable folder",
            path.display()
        ))
    };
    if path.is_dir() {
        return Err(not_writable("it is a folder".into()));
    }
    if !dir.is_dir() {
        return Err(not_writable(format!(
            "folder {} does not exist",
            dir.display()
        )));
    }
    let file_name = path
        .file_name()
        .ok_or_else(|| not_writable("no file name".into()))?;
    let mut probe = std::ffi::OsString::from(".");
    probe.push(file_name);
    probe.push(format!(".{}.probe", std::process::id()));
    let probe = dir.join(probe);
    std::fs::File::create(&probe).map_err(|e| not_writable(e.to_string()))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Writes a file through a temporary sibling and renames it into place, so that an
/// interrupted or failed write never leaves a half-written file under the final name.
pub fn write_atomic(
    path: &std::path::Path,
    write: impl FnOnce(&std::path::Path) -> crate::Result<()>,
) -> crate::Result<()> {
    let file_name = path
        .file_name()
        .ok_or_else(|| crate::Error::Invalid(format!("{}: not a file path", path.display())))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(file_name);
    tmp_name.push(format!(".{}.tmp", std::process::id()));
    let tmp = path.with_file_name(tmp_name);
    match write(&tmp) {
        Ok(()) => std::fs::rename(&tmp, path).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            crate::Error::io(path, e)
        }),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

// ---------------------------------------------------------------- parameters

/// Mitsuba's film plugins by name (the unsupported-plugin error's list).
pub(crate) static PLUGINS: Registry<Ctor<FilmDesc>> = Registry {
    kind: "film",
    plugins: &[("hdrfilm", hdrfilm_from_props)],
    first: &[],
    also: &[],
};

/// `hdrfilm` (`src/films/hdrfilm.cpp`): `width` 768, `height` 576, `pixel_format`
/// rgb|rgba, `component_format` and `file_format` (storage only), no crop, no
/// `sample_border`; one nested rfilter (`Builder::rfilter`), default gaussian as
/// Mitsuba's.
fn hdrfilm_from_props(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<FilmDesc> {
    let g = b.graph();
    let dim = |name: &'static str, default: i64| -> crate::Result<u32> {
        let v = p.int_or(name, default)?;
        if !(1..=65536).contains(&v) {
            return Err(p.err(format!("{name} = {v} is out of range (1 to 65536)")));
        }
        Ok(v as u32)
    };
    let width = dim("width", 768)?;
    let height = dim("height", 576)?;
    check_memory(width, height).map_err(|e| p.err(e.to_string()))?;
    if let Some((f, prop)) = p.string("pixel_format")?
        && !matches!(f.to_ascii_lowercase().as_str(), "rgb" | "rgba")
    {
        return Err(p.err_at(
            prop,
            format!("pixel_format \"{f}\" is not supported (rgb or rgba)"),
        ));
    }
    if let Some((f, prop)) = p.string("component_format")?
        && !matches!(
            f.to_ascii_lowercase().as_str(),
            "float16" | "float32" | "uint32"
        )
    {
        return Err(p.err_at(prop, format!("invalid component_format \"{f}\"")));
    }
    if let Some((f, prop)) = p.string("file_format")?
        && !matches!(f.to_ascii_lowercase().as_str(), "openexr" | "exr")
    {
        return Err(p.err_at(
            prop,
            format!("file_format \"{f}\" is not supported (openexr)"),
        ));
    }
    let crop = [
        ("crop_offset_x", 0),
        ("crop_offset_y", 0),
        ("crop_width", width as i64),
        ("crop_height", height as i64),
    ];
    for (name, full) in crop {
        if p.int_or(name, full)? != full {
            return Err(p.err(format!("{name}: crop windows are not supported")));
        }
    }
    if p.bool_or("sample_border", false)? {
        return Err(p.err("sample_border is not supported"));
    }
    let mut filter = None;
    for prop in p.objects() {
        let c = g.resolve(prop)?.expect("object property");
        if g.objs[c].class != Class::RFilter {
            continue;
        }
        p.consume(prop);
        if filter.is_some() {
            return Err(p.err_at(prop, "only one <rfilter> per film"));
        }
        filter = Some(b.rfilter(c)?);
    }
    // `Film::Film` (`src/render/film.cpp`): without a nested rfilter, a `gaussian` with
    // its defaults.
    let filter = filter.unwrap_or(Filter::MITSUBA_DEFAULT);
    Ok(FilmDesc {
        width,
        height,
        filter,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nonfinite_samples_are_dropped_and_counted() {
        let mut p = PixelAccum::default();
        p.add(Rgb::splat(1.0));
        p.add(Rgb::new(f32::NAN, 0.0, 0.0));
        p.add(Rgb::new(f32::INFINITY, 0.0, 0.0));
        p.add(Rgb::splat(3.0));
        assert_eq!(p.count, 2);
        assert_eq!(p.dropped, 2);
        assert_eq!(p.mean(), [2.0; 3]);
    }

    /// Standard error of {1, 3}: sample variance 2, se = sqrt(2/2) = 1.
    #[test]
    fn std_error_of_two_samples() {
        let mut p = PixelAccum::default();
        p.add(Rgb::splat(1.0));
        p.add(Rgb::splat(3.0));
        assert!((p.std_error()[0] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn rect_round_trip() {
        let mut f = Film::new(8, 6);
        let r = Rect::new(2, 1, 5, 4);
        let mut data = vec![PixelAccum::default(); r.area() as usize];
        for (i, d) in data.iter_mut().enumerate() {
            d.add(Rgb::splat(i as f32));
        }
        f.write_rect(r, &data);
        let mut back = Vec::new();
        f.read_rect(r, &mut back);
        assert_eq!(back, data);
        assert_eq!(f.pixel(2, 1).mean()[0], 0.0);
        assert_eq!(f.pixel(4, 3).mean()[0], 8.0);
        assert_eq!(f.pixel(0, 0).count, 0);
    }
}
