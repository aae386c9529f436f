//! The kernel's hot path (issue #15): it allocates nothing per path, and the sampler
//! dispatch that runs the pixel loop monomorphised for the [`AnySampler`] variant gives the
//! same bits as calling the kernel with the concrete sampler or through `dyn Sampler`.
//!
//! Allocation is counted by a global allocator that tallies, per thread, the allocations
//! made while the counting flag of that thread is set: only the kernel call on the test's
//! own thread is measured (the harness and other tests' threads are not). Every scene is
//! rendered once before counting so that any lazily built state would show up as an
//! allocation of the first call only, and the counted call renders a whole image.

mod common;

use ptlab::film::{Film, PixelAccum, Rect};
use ptlab::kernel::{KernelStats, render_rect};
use ptlab::sampler::Sampler;
use ptlab::sampler::registry::{self as sampler_registry, AnySampler, SamplerConfig};
use ptlab::scene::Scene;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCS: Cell<u64> = const { Cell::new(0) };
}

fn note_alloc() {
    // `try_with`: the thread-locals may be gone while a thread is torn down.
    let _ = COUNTING.try_with(|c| {
        if c.get() {
            let _ = ALLOCS.try_with(|a| a.set(a.get() + 1));
        }
    });
}

// SAFETY: forwards to the system allocator; the bookkeeping touches only const-initialised
// thread-locals, which never allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note_alloc();
        // SAFETY: forwarded.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note_alloc();
        // SAFETY: forwarded.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note_alloc();
        // SAFETY: forwarded.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made on this thread while `f` runs.
fn allocations_in(f: impl FnOnce()) -> u64 {
    ALLOCS.with(|a| a.set(0));
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    ALLOCS.with(|a| a.get())
}

/// The project's data scenes at a small resolution (area lights, an environment map, the
/// feature scene's textures, instances and every light type, glossy and dielectric
/// materials), plus `features` under the `direct` integrator.
fn scenes() -> Vec<(String, Scene)> {
    common::data_scenes(
        &[
            "cornell-box",
            "features",
            "hdri-studio",
            "glossy-plates",
            "materials",
        ],
        12,
    )
}

fn film_of<S: Sampler + ?Sized>(scene: &Scene, sampler: &S, spp: u32) -> Film {
    let (w, h) = (scene.desc.film.width, scene.desc.film.height);
    let mut film = Film::new(w, h);
    let mut stats = KernelStats::default();
    render_rect(
        scene,
        sampler,
        Rect::new(0, 0, w, h),
        0..spp,
        &mut film.pixels,
        &mut stats,
    );
    film
}

/// Every registry sampler with the configuration the render uses (16 spp, so stratified's
/// square and orthogonal's prime power hold: orthogonal gets 25).
fn samplers() -> Vec<(String, AnySampler)> {
    sampler_registry::list()
        .into_iter()
        .map(|(name, _)| {
            let cfg = SamplerConfig::named(name);
            (name.to_string(), sampler_registry::build(&cfg).unwrap())
        })
        .collect()
}

/// Rendering a whole image (every pixel, every sample, every bounce) allocates nothing:
/// no per-path or per-sample heap use anywhere in the kernel, BSDFs, emitters, textures,
/// traversal or samplers. Fails with the scene, sampler and count of allocations.
#[test]
fn rendering_allocates_nothing() {
    // The counter sees an allocation made inside the closure (and only that one).
    let probe = allocations_in(|| {
        std::hint::black_box(vec![1u8; 10]);
    });
    assert_eq!(probe, 1, "the counting allocator does not count");
    let scenes = scenes();
    for (sname, s) in samplers() {
        let spp = if sname == "orthogonal" { 25 } else { 16 };
        for (name, scene) in &scenes {
            let (w, h) = (scene.desc.film.width, scene.desc.film.height);
            let mut pixels = vec![PixelAccum::default(); (w * h) as usize];
            let mut stats = KernelStats::default();
            let rect = Rect::new(0, 0, w, h);
            render_rect(scene, &s, rect, 0..1, &mut pixels, &mut stats);
            let n = allocations_in(|| {
                render_rect(scene, &s, rect, 1..spp, &mut pixels, &mut stats);
            });
            assert!(stats.rays > 0, "{name}: nothing traced");
            assert_eq!(
                n, 0,
                "{name} with `{sname}`: {n} heap allocations while rendering {w}x{h} at {spp} spp"
            );
        }
    }
}

/// The kernel matches once per pixel on the [`AnySampler`] variant and runs the pixel
/// loop for the concrete sampler: the film equals, bit for bit, the one rendered with the
/// concrete sampler directly and the one rendered through `&dyn Sampler`, for every
/// variant (so neither the dispatch nor its absence changes a sample).
#[test]
fn sampler_dispatch_is_bit_identical() {
    let scenes = scenes();
    for (sname, s) in samplers() {
        let spp = if sname == "orthogonal" { 25 } else { 4 };
        for (name, scene) in &scenes {
            let via_enum = film_of(scene, &s, spp).hash();
            let via_dyn = film_of(scene, &s as &dyn Sampler, spp).hash();
            let direct = match &s {
                AnySampler::Independent(x) => film_of(scene, x, spp),
                AnySampler::Sobol(x) => film_of(scene, x, spp),
                AnySampler::Burley(x) => film_of(scene, x, spp),
                AnySampler::Stratified(x) => film_of(scene, x, spp),
                AnySampler::Halton(x) => film_of(scene, x, spp),
                AnySampler::Multijitter(x) => film_of(scene, x, spp),
                AnySampler::Orthogonal(x) => film_of(scene, x, spp),
                AnySampler::LdSampler(x) => film_of(scene, x, spp),
            };
            assert!(
                direct.pixels.iter().any(|p| p.sum.iter().any(|&c| c > 0.0)),
                "{name}: black image proves nothing"
            );
            assert_eq!(
                via_enum,
                direct.hash(),
                "{name} with `{sname}`: enum vs concrete"
            );
            assert_eq!(
                via_dyn,
                direct.hash(),
                "{name} with `{sname}`: dyn vs concrete"
            );
        }
    }
}
