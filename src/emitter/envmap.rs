//! Mitsuba 3's `envmap` (`src/emitters/envmap.cpp`), RGB variant.
//!
//! Conventions matched exactly:
//! * Direction ↔ uv in the emitter's frame (`local = to_world⁻¹ · world`, +Y up):
//!   `uv = (atan2(v.x, −v.z) / 2π, acos(v.y) / π)`, inverse
//!   `v = (sin φ sin θ, cos θ, −cos φ sin θ)` with `θ = π v`, `φ = 2π u`.
//! * Mitsuba stores the image with an **extra periodic column** (a copy of column 0), so
//!   the data grid is `(W + 1) × H`, and looks it up bilinearly with texel `x` at
//!   `u = (x + ½) / W` (the `half_texel` shift `½ / W`) and row `y` at `v = y / (H − 1)` —
//!   i.e. the first row sits on the +Y pole and the last on −Y, no half-texel offset in v:
//!   `u' = frac(u − ½/W) · W`, `v' = frac(v) · (H − 1)`, cell `min(⌊·⌋, (W − 1, H − 2))`.
//! * Sampling density: Mitsuba's `Hierarchical2D` over the same `(W + 1) × H` grid of
//!   `luminance · sin(y π / (H − 1))`, a piecewise-bilinear density on `[0,1]²`; the sampled
//!   point is shifted by `+½/W` in u, and the solid-angle pdf is
//!   `pdf_uv / (2π² sin θ)`. We sample the identical density with [`Bilinear2D`] (see
//!   there for how the mapping differs).
//!
//! The colour grid and the density grid are the same `(W + 1) × H` vertices and Mitsuba
//! looks both up with the same cell and weights (`eval_spectrum`'s `u', v'` are the warp's
//! `pdf` coordinates), so ptlab stores them interleaved — RGB and the normalised density
//! per vertex in one `Vec4` — and one cell lookup, one bilinear blend of four lanes, gives
//! an escaped ray's radiance and MIS pdf together. A sample takes both from the cell the
//! warp chose, at the in-cell position it placed the point, instead of mapping the point
//! back to uv and searching the grid again (issue #15: eval, pdf and their lookups were
//! ≈ 24 % of `bunny_envmap`'s render).

use super::distribution::{Bilinear2D, CellWalk, square_to_bilinear};
use super::{EmitterSample, Envmap};
use crate::error::{Error, Result};
use crate::math::{INV_PI, INV_TWO_PI, Mat3, Mat4, PI, Rgb, Vec2, Vec3, luminance, prefetch};
use crate::scene::plugins::Builder;
use crate::scene::props::Props;
use crate::warp::{atan2, sin_cos};
use glam::Vec4;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Dr.Jit's `Epsilon<float>` (2⁻²⁴).
const DR_EPSILON: f32 = f32::EPSILON * 0.5;
const INV_TWO_PI_SQ: f32 = 1.0 / (2.0 * PI * PI);

/// What an [`Envmap`] precomputes.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Tables {
    /// Per vertex of the padded `(width + 1) × height` grid (Mitsuba's extra periodic
    /// column included): the linear RGB texel in `xyz` and the sampling density's vertex
    /// value (`luminance · sin θ` over its integral, [`Bilinear2D::vertex_densities`]) in
    /// `w`, so that one 16-byte load per corner serves both lookups.
    texels: Vec<Vec4>,
    /// Sampling density over the padded grid (luminance · sin θ, piecewise bilinear).
    warp: Bilinear2D,
    /// Linear parts of `to_world⁻¹` and `to_world` (directions only).
    to_local: Mat3,
    to_world3: Mat3,
}

impl Envmap {
    pub(super) fn load_exr(path: &Path, scale: f32, to_world: Mat4) -> Result<Envmap> {
        let (w, h, pixels) = crate::texture::bitmap::load_linear_rgb(path)?;
        if w < 2 || h < 3 {
            return Err(Error::format(
                path,
                format!("the environment map resolution must be at least 2x3 pixels (is {w}x{h})"),
            ));
        }
        for (i, p) in pixels.iter().enumerate() {
            if !p.is_finite() || p.min_element() < 0.0 {
                return Err(Error::format(
                    path,
                    format!(
                        "texel ({}, {}) is {:?}: environment maps must be finite and non-negative",
                        i % w as usize,
                        i / w as usize,
                        p.to_array()
                    ),
                ));
            }
        }
        Ok(Envmap::build(w, h, &pixels, scale, to_world))
    }

    pub(super) fn build(
        width: u32,
        height: u32,
        pixels: &[Rgb],
        scale: f32,
        to_world: Mat4,
    ) -> Envmap {
        assert!(
            width >= 1 && height >= 2 && pixels.len() == (width * height) as usize,
            "Envmap::from_rgb: need width ≥ 1, height ≥ 2 and width·height pixels"
        );
        let (w, h) = (width as usize, height as usize);
        let nx = w + 1;
        let mut data = Vec::with_capacity(nx * h);
        for y in 0..h {
            data.extend_from_slice(&pixels[y * w..(y + 1) * w]);
            data.push(pixels[y * w]);
        }
        let theta_scale = 1.0 / (h - 1) as f32 * PI;
        let mut weights = Vec::with_capacity(nx * h);
        for y in 0..h {
            let sin_theta = (y as f32 * theta_scale).sin();
            for x in 0..nx {
                weights.push(luminance(data[y * nx + x]).max(0.0) * sin_theta);
            }
        }
        let warp = Bilinear2D::new(nx, h, weights);
        let texels = data
            .iter()
            .zip(warp.vertex_densities())
            .map(|(c, pdf)| c.extend(pdf))
            .collect();
        Envmap {
            width,
            height,
            scale,
            to_world,
            tables: Box::new(Tables {
                texels,
                warp,
                to_local: Mat3::from_mat4(to_world.inverse()),
                to_world3: Mat3::from_mat4(to_world),
            }),
        }
    }

    #[inline]
    fn half_texel(&self) -> f32 {
        0.5 / self.width as f32
    }

    /// Mitsuba's `eval_spectrum` (RGB branch): bilinear lookup in the padded grid, × scale.
    #[inline]
    pub fn eval_uv(&self, uv: Vec2) -> Rgb {
        let (i, w) = self.cell(uv);
        self.blend(i, w).truncate() * self.scale
    }

    /// The grid cell of `uv` and the position in it, as `eval_spectrum` finds them (and the
    /// warp's `eval`, on the same grid): `u' = frac(u − ½/W) · W`, `v' = frac(v) · (H − 1)`,
    /// cell `min(⌊·⌋, (W − 1, H − 2))`; returns the index of the cell's first vertex.
    #[inline]
    fn cell(&self, uv: Vec2) -> (usize, Vec2) {
        Self::cell_of(uv, self.half_texel(), self.width, self.height)
    }

    /// [`Envmap::cell`] of a map of `width × height` texels (half texel `half_texel`).
    #[inline(always)]
    fn cell_of(uv: Vec2, half_texel: f32, width: u32, height: u32) -> (usize, Vec2) {
        let mut u = uv.x - half_texel;
        let mut v = uv.y;
        u = frac(u);
        v = frac(v);
        u *= width as f32;
        v *= (height - 1) as f32;
        let px = (u as u32).min(width - 1);
        let py = (v as u32).min(height - 2);
        let i = py as usize * (width as usize + 1) + px as usize;
        (i, Vec2::new(u - px as f32, v - py as f32))
    }

    /// Bilinear blend of the four vertices of the cell starting at vertex `i`, at in-cell
    /// position `w`: RGB (unscaled) in `xyz`, the density `pdf_uv` in `w`.
    #[inline]
    fn blend(&self, i: usize, w: Vec2) -> Vec4 {
        let nx = self.width as usize + 1;
        let t = &self.tables.texels;
        let (r0, r1) = (&t[i..i + 2], &t[i + nx..i + nx + 2]);
        let v0 = r0[0] * (1.0 - w.x) + r0[1] * w.x;
        let v1 = r1[0] * (1.0 - w.x) + r1[1] * w.x;
        v0 * (1.0 - w.y) + v1 * w.y
    }

    /// Mitsuba's `direction_to_uv` of a world direction.
    #[inline]
    pub fn direction_to_uv(&self, d: Vec3) -> Vec2 {
        Self::local_to_uv(self.tables.to_local * d)
    }

    #[inline]
    pub(super) fn eval(&self, d: Vec3) -> Rgb {
        self.eval_uv(self.direction_to_uv(d))
    }

    /// Mitsuba's `sample_direction`: a point of the warp's density, shifted by `½/W` in u,
    /// mapped to a direction; radiance and pdf are blended in the cell the warp chose, at
    /// the point's position in it (the cell and weights `eval_spectrum` and `pdf_direction`
    /// find again from the direction, up to rounding).
    #[inline]
    pub(super) fn sample(&self, u: [f32; 2]) -> Option<EmitterSample> {
        let (i, j, st) = self.tables.warp.sample_cell(u)?;
        self.sample_at(i, j, st)
    }

    /// [`Envmap::sample`] of many variates (`out[k]` of `us[k]`, the same bits), staged over
    /// the batch ([`CellWalk`]): each stage prefetches what the next one reads, so a
    /// batch's table misses overlap. The texel rows of the chosen cell are prefetched with
    /// the warp's vertices. `walks` is scratch of `us.len()` entries.
    pub fn sample_many(
        &self,
        us: &[[f32; 2]],
        walks: &mut [CellWalk],
        out: &mut [Option<EmitterSample>],
    ) {
        let (walks, out) = (&mut walks[..us.len()], &mut out[..us.len()]);
        let warp = &self.tables.warp;
        if !warp.can_sample() {
            out.fill(None);
            return;
        }
        for (w, u) in walks.iter_mut().zip(us) {
            *w = warp.walk_strip(*u);
            prefetch(warp.guide_entry(w));
        }
        for w in walks.iter_mut() {
            warp.walk_guide(w);
            let [a, b] = warp.cdf_range(w);
            prefetch(a);
            prefetch(b);
        }
        let nx = self.width as usize + 1;
        for w in walks.iter_mut() {
            warp.walk_cell(w);
            let [a, b] = warp.cell_corners(w);
            prefetch(a);
            prefetch(b);
            self.prefetch_cell(w.j as usize * nx + w.i as usize);
        }
        for (ws, os) in walks.chunks(LANES).zip(out.chunks_mut(LANES)) {
            self.sample_lanes(ws, os);
        }
    }

    /// Stage 4 of [`Bilinear2D::sample_cell`] and [`Envmap::sample_at`] for up to
    /// [`LANES`] walks past stage 3, computed across them in vector form
    /// ([`sample_lanes_math`]): the corner values and texels gathered per lane, the
    /// arithmetic — two `sin_cos`, two square roots and four divisions a sample — run a
    /// vector at a time, the samples written per lane.
    fn sample_lanes(&self, walks: &[CellWalk], out: &mut [Option<EmitterSample>]) {
        let warp = &self.tables.warp;
        let nx = self.width as usize + 1;
        let mut v = SampleLanes::default();
        for (k, w) in walks.iter().enumerate() {
            let c = warp.walk_corners(w);
            for (q, x) in c.into_iter().enumerate() {
                v.f[q][k] = x;
            }
            let [rx, ry] = w.variates();
            (v.rx[k], v.ry[k]) = (rx, ry);
            (v.ci[k], v.cj[k]) = (w.i as f32, w.j as f32);
            let t0 = w.j as usize * nx + w.i as usize;
            let t = &self.tables.texels;
            for (q, tv) in [t[t0], t[t0 + 1], t[t0 + nx], t[t0 + nx + 1]]
                .iter()
                .enumerate()
            {
                for (ch, x) in tv.to_array().into_iter().enumerate() {
                    v.t[q][ch][k] = x;
                }
            }
        }
        let c = SampleConsts {
            cx: self.width as f32,
            cy: (self.height - 1) as f32,
            half_texel: self.half_texel(),
            m: self.tables.to_world3.to_cols_array(),
            scale: self.scale,
        };
        sample_lanes_run(&c, &mut v);
        for (k, o) in out.iter_mut().enumerate().take(walks.len()) {
            *o = v.ok[k].then(|| EmitterSample {
                d: Vec3::new(v.d[0][k], v.d[1][k], v.d[2][k]),
                dist: f32::INFINITY,
                pdf: v.pdf[k],
                weight: Rgb::new(v.w[0][k], v.w[1][k], v.w[2][k]),
                delta: false,
            });
        }
    }

    /// Prefetches the four texels of the cell whose first vertex is `i` (what
    /// [`Envmap::blend`] reads; a hint only).
    #[inline(always)]
    fn prefetch_cell(&self, i: usize) {
        let nx = self.width as usize + 1;
        let t = self.tables.texels.as_ptr().wrapping_add(i);
        for p in [
            t,
            t.wrapping_add(1),
            t.wrapping_add(nx),
            t.wrapping_add(nx + 1),
        ] {
            prefetch(p);
        }
    }

    /// The sample at position `st` of cell `(i, j)` of the warp's grid.
    #[inline(always)]
    fn sample_at(&self, i: usize, j: usize, st: [f32; 2]) -> Option<EmitterSample> {
        let (cx, cy) = (self.width as f32, (self.height - 1) as f32);
        let uv = Vec2::new(
            ((i as f32 + st[0]) / cx).min(1.0) + self.half_texel(),
            ((j as f32 + st[1]) / cy).min(1.0),
        );
        let (sin_theta, cos_theta) = sin_cos(uv.y * PI);
        let (sin_phi, cos_phi) = sin_cos(uv.x * 2.0 * PI);
        let inv_sin_theta = 1.0 / sin_theta.max(DR_EPSILON);
        let local = Vec3::new(sin_phi * sin_theta, cos_theta, -cos_phi * sin_theta);
        let d = (self.tables.to_world3 * local).normalize();
        let c = self.blend(j * (self.width as usize + 1) + i, Vec2::from(st));
        let pdf = c.w * inv_sin_theta * INV_TWO_PI_SQ;
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        Some(EmitterSample {
            d,
            dist: f32::INFINITY,
            pdf,
            weight: c.truncate() * (self.scale / pdf),
            delta: false,
        })
    }

    /// Mitsuba's `pdf_direction`.
    pub(super) fn pdf(&self, d: Vec3) -> f32 {
        self.eval_pdf(d).1
    }

    /// [`Envmap::eval`] and [`Envmap::pdf`] of one direction: one frame change, one
    /// `atan2`/`acos` for the uv, one cell lookup and one four-lane blend for both (an
    /// escaped ray weighed by MIS needs both).
    #[inline]
    pub(super) fn eval_pdf(&self, d: Vec3) -> (Rgb, f32) {
        self.eval_pdf_at(self.lookup(d))
    }

    /// [`Envmap::eval_pdf`] of many directions (`out[k]` of `ds[k]`, the same bits): every
    /// direction's cell first, its four texels prefetched, then the blends, so that a
    /// batch's misses overlap. `cells` is scratch of `ds.len()` entries.
    pub fn eval_pdf_many(&self, ds: &[Vec3], cells: &mut [EnvLookup], out: &mut [(Rgb, f32)]) {
        let (cells, out) = (&mut cells[..ds.len()], &mut out[..ds.len()]);
        for (cs, dk) in cells.chunks_mut(LANES).zip(ds.chunks(LANES)) {
            self.lookup_lanes(dk, cs);
        }
        for c in cells.iter() {
            self.prefetch_cell(c.i as usize);
        }
        for (c, o) in cells.iter().zip(out) {
            *o = self.eval_pdf_at(*c);
        }
    }

    /// [`Envmap::lookup`] of up to [`LANES`] directions into `cells`, computed across them
    /// in vector form ([`lookup_lanes_math`]: the frame change, the root and the two
    /// `atan2` of each, a vector at a time).
    fn lookup_lanes(&self, ds: &[Vec3], cells: &mut [EnvLookup]) {
        let mut v = LookupLanes::default();
        for (k, d) in ds.iter().enumerate() {
            (v.d[0][k], v.d[1][k], v.d[2][k]) = (d.x, d.y, d.z);
        }
        let c = LookupConsts {
            m: self.tables.to_local.to_cols_array(),
            half_texel: self.half_texel(),
            width: self.width,
            height: self.height,
        };
        lookup_lanes_run(&c, &mut v);
        for (k, cell) in cells.iter_mut().enumerate().take(ds.len()) {
            *cell = EnvLookup {
                i: v.i[k],
                w: Vec2::new(v.wx[k], v.wy[k]),
                sin_theta: v.sin_theta[k],
            };
        }
    }

    /// The cell of a world direction ([`Envmap::eval_pdf`]'s first half).
    #[inline(always)]
    fn lookup(&self, d: Vec3) -> EnvLookup {
        let v = self.tables.to_local * d;
        // `sin θ` of the direction itself, `√(x² + z²)`, rather than `sin(acos(y))`; the
        // same root gives θ (`local_to_uv_sin`).
        let sin_theta = (v.x * v.x + v.z * v.z).sqrt();
        let (i, w) = self.cell(Self::local_to_uv_sin(v, sin_theta));
        EnvLookup {
            i: i as u32,
            w,
            sin_theta,
        }
    }

    /// Radiance and pdf from a looked-up cell ([`Envmap::eval_pdf`]'s second half).
    #[inline(always)]
    fn eval_pdf_at(&self, l: EnvLookup) -> (Rgb, f32) {
        let c = self.blend(l.i as usize, l.w);
        let inv_sin_theta = 1.0 / l.sin_theta.max(DR_EPSILON);
        (
            c.truncate() * self.scale,
            c.w * inv_sin_theta * INV_TWO_PI_SQ,
        )
    }

    /// `direction_to_uv` of a direction already in the emitter's frame.
    #[inline]
    fn local_to_uv(v: Vec3) -> Vec2 {
        Self::local_to_uv_sin(v, (v.x * v.x + v.z * v.z).sqrt())
    }

    /// `direction_to_uv` given the direction's `sin θ = √(x² + z²)`: `θ = atan2(sin θ, y)`,
    /// which equals Mitsuba's `safe_acos(y)` for a unit direction (and is better
    /// conditioned near the poles); both angles by [`atan2`], ptlab's own polynomial,
    /// instead of libm's `atan2f` and `acosf` (issue #15: those two were about half of an
    /// escaped ray's lookup).
    #[inline]
    fn local_to_uv_sin(v: Vec3, sin_theta: f32) -> Vec2 {
        Vec2::new(
            atan2(v.x, -v.z) * INV_TWO_PI,
            atan2(sin_theta, v.y) * INV_PI,
        )
    }
}

/// Lanes of the vector forms of [`Envmap::sample_many`]'s last stage and of
/// [`Envmap::eval_pdf_many`]'s lookups.
pub const LANES: usize = 16;

/// [`Envmap::sample_lanes`]' per-lane inputs (cell, variates, the warp's corner values,
/// the four texels' RGB + density) and outputs (direction, pdf, weight, validity).
#[derive(Default)]
struct SampleLanes {
    ci: [f32; LANES],
    cj: [f32; LANES],
    rx: [f32; LANES],
    ry: [f32; LANES],
    /// `v00, v10, v01, v11`.
    f: [[f32; LANES]; 4],
    /// Texels `(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)`, four channels each.
    t: [[[f32; LANES]; 4]; 4],
    d: [[f32; LANES]; 3],
    pdf: [f32; LANES],
    w: [[f32; LANES]; 3],
    ok: [bool; LANES],
}

struct SampleConsts {
    cx: f32,
    cy: f32,
    half_texel: f32,
    /// `to_world3`, column-major.
    m: [f32; 9],
    scale: f32,
}

/// Glam's `Mat3 * Vec3` (`(x·X + y·Y) + z·Z`) on a column-major array.
#[inline(always)]
fn mat3_mul(m: &[f32; 9], x: f32, y: f32, z: f32) -> [f32; 3] {
    [0, 1, 2].map(|r| (m[r] * x + m[3 + r] * y) + m[6 + r] * z)
}

/// Glam's `Vec3::normalize` (`v · (1 / √((x² + y²) + z²))`).
#[inline(always)]
fn normalize3([x, y, z]: [f32; 3]) -> [f32; 3] {
    let r = 1.0 / ((x * x + y * y) + z * z).sqrt();
    [x * r, y * r, z * r]
}

/// [`square_to_bilinear`] then [`Envmap::sample_at`], lane by lane, in their operations
/// and order (the blend as `Vec4`'s per-channel `a·(1 − w) + b·w`).
#[inline(always)]
fn sample_lanes_math(c: &SampleConsts, v: &mut SampleLanes) {
    for k in 0..LANES {
        let [s, t] = square_to_bilinear(
            v.f[0][k],
            v.f[1][k],
            v.f[2][k],
            v.f[3][k],
            [v.rx[k], v.ry[k]],
        );
        let uvx = ((v.ci[k] + s) / c.cx).min(1.0) + c.half_texel;
        let uvy = ((v.cj[k] + t) / c.cy).min(1.0);
        let (sin_theta, cos_theta) = sin_cos(uvy * PI);
        let (sin_phi, cos_phi) = sin_cos(uvx * 2.0 * PI);
        let inv_sin_theta = 1.0 / sin_theta.max(DR_EPSILON);
        let world = mat3_mul(&c.m, sin_phi * sin_theta, cos_theta, -cos_phi * sin_theta);
        let d = normalize3(world);
        let blend = |ch: usize| {
            let v0 = v.t[0][ch][k] * (1.0 - s) + v.t[1][ch][k] * s;
            let v1 = v.t[2][ch][k] * (1.0 - s) + v.t[3][ch][k] * s;
            v0 * (1.0 - t) + v1 * t
        };
        let pdf = blend(3) * inv_sin_theta * INV_TWO_PI_SQ;
        let inv = c.scale / pdf;
        for (ch, dc) in d.into_iter().enumerate() {
            v.d[ch][k] = dc;
            v.w[ch][k] = blend(ch) * inv;
        }
        v.pdf[k] = pdf;
        v.ok[k] = pdf > 0.0 && pdf.is_finite();
    }
}

lane_kernel!(
    sample_lanes_run,
    SampleConsts,
    SampleLanes,
    sample_lanes_math
);

/// [`Envmap::lookup_lanes`]' directions in and cells out.
#[derive(Default)]
struct LookupLanes {
    d: [[f32; LANES]; 3],
    i: [u32; LANES],
    wx: [f32; LANES],
    wy: [f32; LANES],
    sin_theta: [f32; LANES],
}

struct LookupConsts {
    /// `to_local`, column-major.
    m: [f32; 9],
    half_texel: f32,
    width: u32,
    height: u32,
}

/// [`Envmap::lookup`] lane by lane, in its operations and order.
#[inline(always)]
fn lookup_lanes_math(c: &LookupConsts, v: &mut LookupLanes) {
    for k in 0..LANES {
        let [x, y, z] = mat3_mul(&c.m, v.d[0][k], v.d[1][k], v.d[2][k]);
        let sin_theta = (x * x + z * z).sqrt();
        let uv = Envmap::local_to_uv_sin(Vec3::new(x, y, z), sin_theta);
        let (i, w) = Envmap::cell_of(uv, c.half_texel, c.width, c.height);
        v.i[k] = i as u32;
        (v.wx[k], v.wy[k]) = (w.x, w.y);
        v.sin_theta[k] = sin_theta;
    }
}

lane_kernel!(
    lookup_lanes_run,
    LookupConsts,
    LookupLanes,
    lookup_lanes_math
);

/// An escaped direction's place in an [`Envmap`]'s grid, between the two halves of
/// [`Envmap::eval_pdf`] (the batched form prefetches the cell's texels in between).
#[derive(Clone, Copy, Debug, Default)]
pub struct EnvLookup {
    /// The cell's first vertex (index into the padded grid).
    i: u32,
    /// The position in the cell.
    w: Vec2,
    sin_theta: f32,
}

/// `x − ⌊x⌋` (the same bits, up to the sign of a zero result), with the floor taken by comparisons on `[−1, 2)`
/// (every coordinate `cell` wraps lies there): `floor` is a libm call on baseline x86-64.
#[inline]
fn frac(x: f32) -> f32 {
    if (0.0..1.0).contains(&x) {
        x
    } else if (-1.0..0.0).contains(&x) {
        x + 1.0
    } else if (1.0..2.0).contains(&x) {
        x - 1.0
    } else {
        x - x.floor()
    }
}

// ---------------------------------------------------------------- parameters

/// `envmap.cpp`'s parameters: `filename` (required), `scale` (default 1), `to_world`,
/// `filter_type` only bilinear (Mitsuba's default), no `mis_compensation`. Unknown
/// parameters are reported before the image is decoded.
pub(crate) fn from_props(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<super::Emitter> {
    let scale = p.float_or("scale", 1.0)? as f32;
    let to_world = Builder::to_world(p)?;
    if let Some((f, prop)) = p.string("filter_type")?
        && f != "bilinear"
    {
        return Err(p.err_at(
            prop,
            format!("filter_type \"{f}\" is not supported (only \"bilinear\", Mitsuba's default)"),
        ));
    }
    if p.bool_or("mis_compensation", false)? {
        return Err(p.err("mis_compensation is not supported"));
    }
    let (path, _) = b.filename(p)?;
    p.finish(b.graph())?;
    let env = Envmap::load(&path, scale, to_world)
        .map_err(|e| p.err(format!("cannot load \"{}\": {e}", path.display())))?;
    Ok(super::Emitter::Envmap(env))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::emitter::Emitter;
    use rand::{RngExt, SeedableRng, rngs::SmallRng};

    /// The batched lookups return, lane by lane, the bits of the single ones: the stream
    /// kernel's image rests on it. A map with black rows and columns (empty strips and
    /// cells, which the guided searches must skip) and a rotated frame; the batch of
    /// variates includes 0, values next to 1 and the CDF's own steps, of every batch length
    /// up to 70.
    #[test]
    fn batched_lookups_equal_single_lookups_bit_for_bit() {
        let (w, h) = (37u32, 19u32);
        let mut rng = SmallRng::seed_from_u64(7);
        let pixels: Vec<Rgb> = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                if x % 7 == 3 || y == 5 {
                    Rgb::ZERO
                } else {
                    Rgb::new(rng.random(), rng.random::<f32>() * 4.0, rng.random())
                }
            })
            .collect();
        let to_world = Mat4::from_rotation_y(0.7) * Mat4::from_rotation_x(-0.3);
        let env = Envmap::from_rgb(w, h, pixels, 1.5, to_world);
        let em = Emitter::Envmap(env.clone());
        let mut us: Vec<[f32; 2]> = (0..200).map(|_| [rng.random(), rng.random()]).collect();
        us.extend([
            [0.0, 0.0],
            [1.0 - f32::EPSILON / 2.0; 2],
            [0.5, 0.0],
            [0.0, 0.999_999],
        ]);
        let ds: Vec<Vec3> = (0..200)
            .map(|_| crate::warp::square_to_uniform_sphere([rng.random(), rng.random()]))
            .chain([Vec3::Y, -Vec3::Y, Vec3::X, -Vec3::Z])
            .collect();
        let key = |s: &Option<EmitterSample>| {
            s.map(|s| (s.d.to_array(), s.pdf, s.weight.to_array()).map_bits())
        };
        for n in (0..=70).chain([us.len()]) {
            let (u, d) = (&us[..n.min(us.len())], &ds[..n.min(ds.len())]);
            let mut walks = vec![CellWalk::default(); u.len()];
            let mut out = vec![None; u.len()];
            env.sample_many(u, &mut walks, &mut out);
            for (k, uk) in u.iter().enumerate() {
                assert_eq!(
                    key(&out[k]),
                    key(&em.sample_direction(Vec3::ZERO, *uk)),
                    "u = {uk:?}"
                );
            }
            let mut cells = vec![EnvLookup::default(); d.len()];
            let mut looked = vec![(Rgb::ZERO, 0.0); d.len()];
            env.eval_pdf_many(d, &mut cells, &mut looked);
            for (k, dk) in d.iter().enumerate() {
                let (le, pdf) = em.eval_pdf_environment(*dk);
                assert_eq!(
                    looked[k].0.to_array().map(f32::to_bits),
                    le.to_array().map(f32::to_bits)
                );
                assert_eq!(looked[k].1.to_bits(), pdf.to_bits(), "d = {dk:?}");
            }
        }
    }

    trait MapBits {
        type Out;
        fn map_bits(self) -> Self::Out;
    }
    impl MapBits for ([f32; 3], f32, [f32; 3]) {
        type Out = ([u32; 3], u32, [u32; 3]);
        fn map_bits(self) -> Self::Out {
            (
                self.0.map(f32::to_bits),
                self.1.to_bits(),
                self.2.map(f32::to_bits),
            )
        }
    }
}
