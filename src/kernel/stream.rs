//! The stream (wavefront) form of the `path` integrator: the same estimator as
//! [`super::path`], term for term, run a bounce at a time over a batch of paths so that
//! every bounce's closest-hit rays and every bounce's shadow rays reach the accelerator
//! together ([`crate::accel::Accel::intersect_many`], [`crate::accel::Accel::occluded_many`]),
//! where a backend can trace them as packets — the organisation of Mitsuba 3's JIT
//! variants (a wavefront of lanes per kernel launch, traced with Embree's
//! `rtcIntersect16`/`rtcOccluded16`, `src/render/scene_embree.inl`) and of Laine, Karras &
//! Aila, "Megakernels Considered Harmful" (HPG 2013).
//!
//! Why the image cannot change: a path's numbers are a function of `(pixel, index, dim)`
//! only (samplers are pure), the batch calls return for each ray exactly what the
//! single-ray calls return (their contract), and each path's radiance is summed in the
//! scalar loop's order — emission, then the emitter-sampled term once its shadow ray
//! returns, then the next bounce — so each path's radiance has the scalar kernel's bits.
//! Batches are filled pixel by pixel, samples in index order, and their radiances added to
//! the film in fill order, so each pixel still adds its samples in index order. The test
//! `stream_kernel_matches_scalar_bit_for_bit` (tests/stream.rs) holds this on every
//! integrator feature the data scenes exercise.
//!
//! Paths that end are dropped from the batch's live list between bounces (order kept, so
//! a packet's rays stay neighbours: samples of one pixel or of adjacent pixels).

use super::KernelStats;
use super::path::{self, PathState};
use crate::accel::Hit;
use crate::emitter::distribution::CellWalk;
use crate::emitter::envmap::EnvLookup;
use crate::emitter::{Emitter, EmitterSample, Envmap};
use crate::film::PixelAccum;
use crate::math::{Ray, Rgb, Vec2, Vec3};
use crate::sampler::{SampleKey, Sampler};
use crate::scene::camera::{RAY_LANES, RayGen};
use crate::scene::{HitScratch, Scene, SurfaceHit};
use std::mem::MaybeUninit;
use std::ops::Range;

/// Paths per batch: sixteen 16-ray packets at the first bounce, so that the live paths of
/// later bounces still fill packets. Measured against 64 (balanced A/B, 256², 32 spp, 2
/// threads): 64 ÷ 256 CPU time 1.01 / 1.03 / 1.03 on cbox / bunny_envmap / large-mesh,
/// inside the noise; the batch (≈ 140 KB) lives on the calling thread's stack.
pub const BATCH: usize = 256;
// Paths are indexed by `u8` in the live and shadow lists.
const _: () = assert!(BATCH <= 256);

/// Per-lane batch storage that every batch writes before it reads it, so that it is not
/// initialised per kernel call: initialising the whole batch (≈ 140 KB, paths, rays and
/// lookups) was what a call of a few pixels cost (`docs/accel.md`, stop 30).
struct Lanes<T>([MaybeUninit<T>; BATCH]);

impl<T: Copy> Lanes<T> {
    fn new() -> Self {
        Lanes([const { MaybeUninit::uninit() }; BATCH])
    }
    #[inline(always)]
    fn set(&mut self, i: usize, v: T) {
        self.0[i].write(v);
    }
    /// # Safety
    /// Lane `i` was [`Lanes::set`] in this batch.
    #[inline(always)]
    unsafe fn get(&self, i: usize) -> T {
        // SAFETY: the caller's.
        unsafe { self.0[i].assume_init() }
    }
    /// # Safety
    /// As [`Lanes::get`].
    #[inline(always)]
    unsafe fn get_mut(&mut self, i: usize) -> &mut T {
        // SAFETY: the caller's.
        unsafe { self.0[i].assume_init_mut() }
    }
    /// The first `n` lanes.
    ///
    /// # Safety
    /// Lanes `..n` were set in this batch.
    #[inline(always)]
    unsafe fn prefix(&self, n: usize) -> &[T] {
        assert!(n <= BATCH);
        // SAFETY: `MaybeUninit<T>` has `T`'s layout; the caller's for initialisation.
        unsafe { std::slice::from_raw_parts(self.0.as_ptr().cast::<T>(), n) }
    }
}

/// Per-batch scratch, kept on the stack (no allocation per batch). Fields in [`Lanes`] are
/// written before they are read in every batch (samples at fill, each bounce's lists before
/// their use); the rest are passed to the accelerator and hit-record calls as initialised
/// slices.
struct Batch {
    paths: Lanes<PathState>,
    /// The samples being filled in, and their camera rays' film positions (a pinhole's
    /// rays are then generated 16 at a time, [`RayGen::pinhole_rays`]).
    keys: Lanes<SampleKey>,
    slots: Lanes<u32>,
    films: Lanes<Vec2>,
    /// The next ray of each path (by path index).
    rays: Lanes<Ray>,
    /// Live paths, in fill order.
    live: [u8; BATCH],
    /// The live paths' rays, gathered, and their hits.
    trace_rays: Lanes<Ray>,
    hits: [Option<Hit>; BATCH],
    /// Their surface records, written where `hits` is `Some` ([`Scene::surface_hits`]).
    records: [MaybeUninit<SurfaceHit>; BATCH],
    scratch: HitScratch,
    /// This bounce's shadow rays, the path each belongs to, the radiance it carries
    /// if unoccluded (the scalar loop's `throughput · f · weight · w / sel_pdf`).
    shadow_rays: [Ray; BATCH],
    shadow_path: [u8; BATCH],
    shadow_value: Lanes<Rgb>,
    occluded: [bool; BATCH],
    /// This bounce's emitter lookups, by live position ([`Precomputed`]); made at the
    /// first bounce of a scene with an environment map.
    looked_up: Option<Lookups>,
}

/// A bounce's emitter lookups for its live paths, computed before their vertices
/// ([`path::EmitterQueries`]) in scenes lit by an environment map: each path's next-event
/// sample and, for escaped rays, the map's radiance and pdf. The map's lookups, which miss
/// the cache (its tables are megabytes), run batched over the bounce
/// ([`Envmap::sample_many`], [`Envmap::eval_pdf_many`]); other emitters' samples per path.
struct Lookups {
    /// By live position: the next-event sample, and the environment's `(radiance, pdf)`.
    light: [Option<EmitterSample>; BATCH],
    env: [(Rgb, f32); BATCH],
    /// The batched requests: live positions, their variates or directions, scratch and
    /// results.
    env_sample_lane: [u8; BATCH],
    env_sample_u: [[f32; 2]; BATCH],
    env_sample_walk: [CellWalk; BATCH],
    env_sample_out: [Option<EmitterSample>; BATCH],
    escaped_lane: [u8; BATCH],
    escaped_d: [Vec3; BATCH],
    escaped_cell: [EnvLookup; BATCH],
    escaped_out: [(Rgb, f32); BATCH],
}

impl Lookups {
    fn new() -> Lookups {
        Lookups {
            light: [None; BATCH],
            env: [(Rgb::ZERO, 0.0); BATCH],
            env_sample_lane: [0; BATCH],
            env_sample_u: [[0.0; 2]; BATCH],
            env_sample_walk: [CellWalk::default(); BATCH],
            env_sample_out: [None; BATCH],
            escaped_lane: [0; BATCH],
            escaped_d: [Vec3::ZERO; BATCH],
            escaped_cell: [EnvLookup::default(); BATCH],
            escaped_out: [(Rgb::ZERO, 0.0); BATCH],
        }
    }
}

/// [`path::EmitterQueries`] from a bounce's [`Lookups`], for the path at live position
/// `lane`; without an environment map (`lookups` is `None`: nothing worth batching) the
/// lookups are made as the vertex asks, as [`path::AtOnce`] does.
struct Precomputed<'a> {
    lookups: Option<&'a Lookups>,
    lane: usize,
}

impl path::EmitterQueries for Precomputed<'_> {
    #[inline(always)]
    fn light<S: Sampler + ?Sized>(
        &mut self,
        scene: &Scene,
        sampler: &S,
        p: &PathState,
        si: &SurfaceHit,
    ) -> Option<EmitterSample> {
        match self.lookups {
            Some(l) => l.light[self.lane],
            None => path::AtOnce.light(scene, sampler, p, si),
        }
    }
    #[inline(always)]
    fn environment(&mut self, env: &Emitter, d: Vec3, pdf: bool) -> (Rgb, f32) {
        match self.lookups {
            Some(l) => l.env[self.lane],
            None => path::AtOnce.environment(env, d, pdf),
        }
    }
}

pub(super) const NO_RAY: Ray = Ray {
    o: Vec3::ZERO,
    d: Vec3::Z,
    tmax: 0.0,
};

/// Where the stream kernel adds each sample's radiance: the accumulator of the pixel filled
/// in `slot`-th (slots count the pixels of a call in fill order). Each pixel's samples
/// arrive in index order.
pub(crate) trait SampleSink {
    fn add(&mut self, slot: u32, l: Rgb);
}

/// A rect's accumulators, row-major (`slot` is the index).
impl SampleSink for [PixelAccum] {
    #[inline]
    fn add(&mut self, slot: u32, l: Rgb) {
        self[slot as usize].add(l);
    }
}

/// A rect's rows rendered in place (a scheduler's work unit): slot `i` is pixel
/// `i mod width` of row `i / width`.
pub(crate) struct RowsSink<'a, 'b> {
    rows: &'a mut [&'b mut [PixelAccum]],
    width: u32,
}

impl<'a, 'b> RowsSink<'a, 'b> {
    pub(crate) fn new(rows: &'a mut [&'b mut [PixelAccum]], width: u32) -> Self {
        RowsSink { rows, width }
    }
}

impl SampleSink for RowsSink<'_, '_> {
    #[inline]
    fn add(&mut self, slot: u32, l: Rgb) {
        self.rows[(slot / self.width) as usize][(slot % self.width) as usize].add(l);
    }
}

/// Samples `samples` of each pixel of `pixels`, in that order, into `out` (slot `i` for
/// the `i`-th pixel): [`super::render_rect_with_camera`]'s work for the `path` integrator
/// in stream form. One call fills its batches across all its pixels, so a scheduler's
/// whole work unit (a tile's rows, a task's pixels) shares one batch set-up and fills
/// full packets.
#[allow(clippy::too_many_arguments)]
pub(crate) fn render_pixels<S: Sampler + ?Sized, O: SampleSink + ?Sized>(
    scene: &Scene,
    sampler: &S,
    ray_gen: &RayGen<'_>,
    pixels: impl Iterator<Item = [u32; 2]>,
    samples: Range<u32>,
    out: &mut O,
    stats: &mut KernelStats,
) {
    if scene.integrator().disable_mis {
        render_pixels_mis::<S, O, false>(scene, sampler, ray_gen, pixels, samples, out, stats)
    } else {
        render_pixels_mis::<S, O, true>(scene, sampler, ray_gen, pixels, samples, out, stats)
    }
}

#[allow(clippy::too_many_arguments)]
fn render_pixels_mis<S: Sampler + ?Sized, O: SampleSink + ?Sized, const MIS: bool>(
    scene: &Scene,
    sampler: &S,
    ray_gen: &RayGen<'_>,
    pixels: impl Iterator<Item = [u32; 2]>,
    samples: Range<u32>,
    out: &mut O,
    stats: &mut KernelStats,
) {
    let mut b = Batch {
        paths: Lanes::new(),
        keys: Lanes::new(),
        slots: Lanes::new(),
        films: Lanes::new(),
        rays: Lanes::new(),
        live: [0; BATCH],
        trace_rays: Lanes::new(),
        hits: [None; BATCH],
        records: [const { MaybeUninit::uninit() }; BATCH],
        scratch: HitScratch::default(),
        shadow_rays: [NO_RAY; BATCH],
        shadow_path: [0; BATCH],
        shadow_value: Lanes::new(),
        occluded: [false; BATCH],
        looked_up: None,
    };
    let pinhole = ray_gen.is_pinhole();
    let mut n = 0usize;
    for (slot, pixel) in pixels.enumerate() {
        let slot = slot as u32;
        for index in samples.clone() {
            let key = SampleKey { pixel, index };
            if pinhole {
                b.keys.set(n, key);
                b.slots.set(n, slot);
                b.films
                    .set(n, super::film_position(scene, sampler, ray_gen, key));
            } else {
                let ray = super::camera_ray_from(scene, sampler, ray_gen, key);
                b.paths.set(n, PathState::new(key, slot, &ray));
                b.rays.set(n, ray);
            }
            n += 1;
            if n == BATCH {
                if pinhole {
                    pinhole_camera_rays(ray_gen, &mut b, n);
                }
                run_batch::<S, O, MIS>(scene, sampler, &mut b, n, out, stats);
                n = 0;
            }
        }
    }
    if n > 0 {
        if pinhole {
            pinhole_camera_rays(ray_gen, &mut b, n);
        }
        run_batch::<S, O, MIS>(scene, sampler, &mut b, n, out, stats);
    }
}

/// The camera rays and fresh path states of the first `n` samples filled in (keys, slots,
/// film positions), a pinhole's rays [`RAY_LANES`] at a time: the rays
/// [`super::camera_ray_from`] gives, bit for bit.
fn pinhole_camera_rays(ray_gen: &RayGen<'_>, b: &mut Batch, n: usize) {
    // SAFETY: the fill set the first `n` keys, slots and film positions.
    let films = unsafe { b.films.prefix(n) };
    let mut rays = [NO_RAY; RAY_LANES];
    for c in (0..n).step_by(RAY_LANES) {
        let e = (c + RAY_LANES).min(n);
        ray_gen.pinhole_rays(&films[c..e], &mut rays[..e - c]);
        for (k, r) in rays[..e - c].iter().enumerate() {
            b.rays.set(c + k, *r);
        }
    }
    for i in 0..n {
        // SAFETY: as above, and the rays were set just now.
        let (key, slot, ray) = unsafe { (b.keys.get(i), b.slots.get(i), b.rays.get(i)) };
        b.paths.set(i, PathState::new(key, slot, &ray));
    }
}

/// Traces the first `n` paths of `b` to the end and adds their radiance to the film in
/// fill order.
fn run_batch<S: Sampler + ?Sized, O: SampleSink + ?Sized, const MIS: bool>(
    scene: &Scene,
    sampler: &S,
    b: &mut Batch,
    n: usize,
    out: &mut O,
    stats: &mut KernelStats,
) {
    let accel = scene.accel();
    let envmap = match scene.environment() {
        Some((i, Emitter::Envmap(e))) => Some((i, e)),
        _ => None,
    };
    for (i, l) in b.live[..n].iter_mut().enumerate() {
        *l = i as u8;
    }
    let mut n_live = n;
    while n_live > 0 {
        for j in 0..n_live {
            // SAFETY: a live path's ray was set at fill or by its last vertex.
            let r = unsafe { b.rays.get(b.live[j] as usize) };
            b.trace_rays.set(j, r);
        }
        // SAFETY: set just now.
        let trace_rays = unsafe { b.trace_rays.prefix(n_live) };
        accel.intersect_many(trace_rays, &mut b.hits[..n_live]);
        scene.surface_hits(
            &mut b.scratch,
            trace_rays,
            &b.hits[..n_live],
            &mut b.records[..n_live],
        );
        stats.rays += n_live as u64;
        if let Some((ei, e)) = envmap {
            look_up_emitters(scene, sampler, b, n_live, ei, e);
        }
        // SAFETY: gathered above.
        let trace_rays = unsafe { b.trace_rays.prefix(n_live) };

        let mut n_shadow = 0usize;
        let mut n_next = 0usize;
        for (j, &ray) in trace_rays.iter().enumerate() {
            let i = b.live[j] as usize;
            // SAFETY: `surface_hits` wrote the record of every hit.
            let si = b.hits[j].map(|_| unsafe { b.records[j].assume_init_ref() });
            let shadow = &mut b.shadow_rays[n_shadow];
            let mut queries = Precomputed {
                lookups: b.looked_up.as_ref(),
                lane: j,
            };
            let (next, value) = path::vertex::<S, _, MIS>(
                scene,
                sampler,
                // SAFETY: every path of the batch was set at fill.
                unsafe { b.paths.get_mut(i) },
                &ray,
                si,
                shadow,
                &mut queries,
            );
            if let Some(v) = value {
                b.shadow_path[n_shadow] = i as u8;
                b.shadow_value.set(n_shadow, v);
                n_shadow += 1;
            }
            if let Some(r) = next {
                b.rays.set(i, r);
                b.live[n_next] = i as u8;
                n_next += 1;
            }
        }

        if n_shadow > 0 {
            accel.occluded_many(&b.shadow_rays[..n_shadow], &mut b.occluded[..n_shadow]);
            stats.shadow_rays += n_shadow as u64;
            for k in 0..n_shadow {
                if !b.occluded[k] {
                    // SAFETY: paths set at fill; the first `n_shadow` values this bounce.
                    unsafe {
                        let v = b.shadow_value.get(k);
                        b.paths.get_mut(b.shadow_path[k] as usize).result += v;
                    }
                }
            }
        }
        n_live = n_next;
    }

    // SAFETY: the first `n` paths were set at fill.
    for p in unsafe { b.paths.prefix(n) } {
        let l = p.radiance();
        stats.samples += 1;
        if !l.is_finite() {
            stats.nonfinite += 1;
        }
        out.add(p.slot, l);
    }
}

/// The emitter lookups of the live paths' vertices this bounce ([`Lookups`]) in a scene
/// whose environment is the map `env` (emitter `env_index`): every lookup [`path::vertex`]
/// will ask for, and no other (the same [`path::light_query`] decides), so that a vertex's
/// [`Precomputed`] answer is the one [`path::AtOnce`] would compute.
fn look_up_emitters<S: Sampler + ?Sized>(
    scene: &Scene,
    sampler: &S,
    b: &mut Batch,
    n_live: usize,
    env_index: u32,
    env: &Envmap,
) {
    let emitters = scene.emitters();
    let l = b.looked_up.get_or_insert_with(Lookups::new);
    let (mut n_env_sample, mut n_escaped) = (0usize, 0usize);
    for j in 0..n_live {
        if b.hits[j].is_some() {
            // SAFETY: `surface_hits` wrote the record of every hit.
            let si = unsafe { b.records[j].assume_init_ref() };
            // SAFETY: every path of the batch was set at fill.
            let p = &unsafe { b.paths.get(b.live[j] as usize) };
            l.light[j] = None;
            match path::light_query(scene, sampler, p, si) {
                Some((li, u)) if li == env_index => {
                    l.env_sample_lane[n_env_sample] = j as u8;
                    l.env_sample_u[n_env_sample] = u;
                    n_env_sample += 1;
                }
                Some((li, u)) => l.light[j] = emitters[li as usize].sample_direction(si.p, u),
                None => {}
            }
        } else {
            l.escaped_lane[n_escaped] = j as u8;
            // SAFETY: the live paths' rays were gathered this bounce.
            l.escaped_d[n_escaped] = unsafe { b.trace_rays.get(j) }.d;
            n_escaped += 1;
        }
    }
    if n_env_sample > 0 {
        env.sample_many(
            &l.env_sample_u[..n_env_sample],
            &mut l.env_sample_walk,
            &mut l.env_sample_out,
        );
        for k in 0..n_env_sample {
            l.light[l.env_sample_lane[k] as usize] = l.env_sample_out[k];
        }
    }
    if n_escaped > 0 {
        env.eval_pdf_many(
            &l.escaped_d[..n_escaped],
            &mut l.escaped_cell,
            &mut l.escaped_out,
        );
        for k in 0..n_escaped {
            l.env[l.escaped_lane[k] as usize] = l.escaped_out[k];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A batch's lanes read back what was set, through `get`, `get_mut` and `prefix`
    /// (the slice view over `MaybeUninit` lanes the accelerator calls take).
    #[test]
    fn lanes_read_back_what_was_set() {
        let mut l: Lanes<Ray> = Lanes::new();
        for i in 0..BATCH {
            l.set(
                i,
                Ray {
                    o: Vec3::splat(i as f32),
                    d: Vec3::X,
                    tmax: i as f32 + 0.5,
                },
            );
        }
        // SAFETY: every lane was set above.
        unsafe {
            l.get_mut(7).tmax = -1.0;
            assert_eq!(l.get(7).tmax, -1.0);
            let p = l.prefix(BATCH);
            assert_eq!(p.len(), BATCH);
            for (i, r) in p.iter().enumerate().filter(|(i, _)| *i != 7) {
                assert_eq!((r.o.x, r.tmax), (i as f32, i as f32 + 0.5));
            }
        }
    }
}
