//! `wide`: ptlab's own 8-wide BVH in pure Rust.
//!
//! * [`build`]: obvhs' PLOC binary BVH collapsed into 8-wide nodes (SAH dynamic programme);
//! * [`node`]: the node layout (f32 SoA child boxes, 224 bytes);
//! * [`simd`]: ray vs eight boxes — AVX-512 / AVX2 / SSE2 / scalar, picked at run time,
//!   bit-identical;
//! * [`traverse`]: ordered single-ray traversal with a fixed stack, any-hit for shadows;
//! * [`triangle`]: Möller–Trumbore, the same arithmetic as obvhs' `RtTriangle`, four
//!   triangles of a leaf at a time.
//!
//! Eight lanes rather than four: one AVX2 instruction tests all eight boxes, so a node
//! visit costs what a 4-wide one does on AVX2 while the tree has about half the levels
//! (Embree's `BVH8` on AVX2 machines, for the same reason); SSE2 machines pay two 4-lane
//! passes per node, still fewer visits than a binary tree.

pub mod build;
pub mod node;
pub mod simd;
pub mod traverse;
pub mod triangle;

use node::Node8;
pub use simd::SimdPath;
use std::mem::MaybeUninit;
use traverse::{Entry, stack_len};
use triangle::{Tri, Tri4};

/// Stack entries kept on the thread's stack; deeper trees (only pathological inputs)
/// use a heap stack per query instead.
const INLINE_STACK: usize = 256;

/// The wide BVH over triangles given in BVH space.
pub struct WideBvh {
    nodes: Vec<Node8>,
    /// Four-lane triangle packets; a leaf is one or two consecutive ones.
    tris: Vec<Tri4>,
    depth: u32,
    path: SimdPath,
    /// Whether the AVX-512 traversal prefetches the hit children (`traverse`): only for
    /// trees larger than [`PREFETCH_ABOVE`].
    prefetch: bool,
}

/// Tree size (nodes and packets) above which the AVX-512 traversal prefetches children:
/// 1 MiB, the L2 of one Zen 4 / Zen 5 core (Intel's server cores have 1–2 MiB). Measured
/// on the 38-triangle cbox (4 KiB) dropping the prefetch loop gains about 3–7 % rays/s,
/// on the 1 M-triangle large-mesh (73 MiB) it costs 2–6 %, on bunny_envmap (5 MiB) it is
/// even (`docs/accel.md`).
const PREFETCH_ABOVE: usize = 1 << 20;

impl WideBvh {
    /// Builds over `tris` (non-empty); returns the tree and, per leaf-order index (packet
    /// · 4 + lane, as [`WideBvh::closest`] reports hits), the input index (`u32::MAX` for
    /// unused lanes). Uses the widest SIMD path the CPU has.
    pub fn build(input: &[obvhs::triangle::Triangle]) -> Result<(WideBvh, Vec<u32>), String> {
        Ok(WideBvh::from_collapsed(input, build::build(input)?))
    }

    /// The tree over `input` from its collapsed form, with the leaves' triangles gathered
    /// into packets.
    fn from_collapsed(
        input: &[obvhs::triangle::Triangle],
        c: build::Collapsed,
    ) -> (WideBvh, Vec<u32>) {
        let mut tris = vec![Tri4::EMPTY; c.packets as usize];
        let mut ids = vec![u32::MAX; 4 * c.packets as usize];
        let mut p = 0;
        for &(first, count) in &c.leaves {
            for k in 0..count as usize {
                let i = c.order[first as usize + k];
                let t = &input[i as usize];
                tris[p + k / 4].set(k % 4, &Tri::new(t.v0.into(), t.v1.into(), t.v2.into()));
                ids[4 * p + k] = i;
            }
            p += (count as usize).div_ceil(4);
        }
        let bytes = c.nodes.len() * size_of::<Node8>() + tris.len() * size_of::<Tri4>();
        (
            WideBvh {
                nodes: c.nodes,
                tris,
                depth: c.depth,
                path: SimdPath::detect(),
                prefetch: bytes > PREFETCH_ABOVE,
            },
            ids,
        )
    }

    /// The SIMD path the node test uses.
    pub fn simd_path(&self) -> SimdPath {
        self.path
    }

    /// Uses `path` for the node test (for tests and measurements: every supported path
    /// gives identical results).
    pub fn set_simd_path(&mut self, path: SimdPath) -> Result<(), String> {
        if !path.is_supported() {
            return Err(format!(
                "SIMD path `{}` is not supported by this CPU",
                path.name()
            ));
        }
        self.path = path;
        Ok(())
    }

    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Heap bytes held (nodes and triangles).
    pub fn memory_bytes(&self) -> usize {
        self.nodes.len() * size_of::<Node8>() + self.tris.len() * size_of::<Tri4>()
    }

    /// Closest hit with `0 ≤ t < tmax`: `(t, leaf-order triangle index, barycentrics)`
    /// (see [`Tri::hit`](triangle::Tri::hit) for the barycentrics).
    #[inline]
    pub fn closest(&self, o: [f32; 3], d: [f32; 3], tmax: f32) -> Option<(f32, u32, [f32; 2])> {
        let need = stack_len(self.depth);
        if need <= INLINE_STACK {
            let mut stack = [const { MaybeUninit::<Entry>::uninit() }; INLINE_STACK];
            self.closest_with(o, d, tmax, &mut stack)
        } else {
            let mut stack = vec![MaybeUninit::<Entry>::uninit(); need];
            self.closest_with(o, d, tmax, &mut stack)
        }
    }

    #[inline(always)]
    fn closest_with(
        &self,
        o: [f32; 3],
        d: [f32; 3],
        tmax: f32,
        stack: &mut [MaybeUninit<Entry>],
    ) -> Option<(f32, u32, [f32; 2])> {
        let (n, t) = (&self.nodes[..], &self.tris[..]);
        // SAFETY: `path` is supported (checked when set); the stack holds `stack_len`.
        unsafe {
            match self.path {
                #[cfg(target_arch = "x86_64")]
                SimdPath::Avx512 if self.prefetch => {
                    closest_avx512::<true>(n, t, o, d, tmax, stack)
                }
                #[cfg(target_arch = "x86_64")]
                SimdPath::Avx512 => closest_avx512::<false>(n, t, o, d, tmax, stack),
                #[cfg(target_arch = "x86_64")]
                SimdPath::Avx2 => closest_avx2::<true>(n, t, o, d, tmax, stack),
                #[cfg(target_arch = "x86_64")]
                SimdPath::Sse2 => closest_sse2::<true>(n, t, o, d, tmax, stack),
                _ => closest_scalar::<true>(n, t, o, d, tmax, stack),
            }
        }
    }

    /// Whether any triangle is hit with `0 ≤ t < tmax`.
    #[inline]
    pub fn occluded(&self, o: [f32; 3], d: [f32; 3], tmax: f32) -> bool {
        let need = stack_len(self.depth);
        if need <= INLINE_STACK {
            let mut stack = [const { MaybeUninit::<u32>::uninit() }; INLINE_STACK];
            self.occluded_with(o, d, tmax, &mut stack)
        } else {
            let mut stack = vec![MaybeUninit::<u32>::uninit(); need];
            self.occluded_with(o, d, tmax, &mut stack)
        }
    }

    #[inline(always)]
    fn occluded_with(
        &self,
        o: [f32; 3],
        d: [f32; 3],
        tmax: f32,
        stack: &mut [MaybeUninit<u32>],
    ) -> bool {
        let (n, t) = (&self.nodes[..], &self.tris[..]);
        // SAFETY: as in `closest_with`.
        unsafe {
            match self.path {
                #[cfg(target_arch = "x86_64")]
                SimdPath::Avx512 if self.prefetch => {
                    occluded_avx512::<true>(n, t, o, d, tmax, stack)
                }
                #[cfg(target_arch = "x86_64")]
                SimdPath::Avx512 => occluded_avx512::<false>(n, t, o, d, tmax, stack),
                #[cfg(target_arch = "x86_64")]
                SimdPath::Avx2 => occluded_avx2::<true>(n, t, o, d, tmax, stack),
                #[cfg(target_arch = "x86_64")]
                SimdPath::Sse2 => occluded_sse2::<true>(n, t, o, d, tmax, stack),
                _ => occluded_scalar::<true>(n, t, o, d, tmax, stack),
            }
        }
    }
}

/// One instantiation of the traversal, `closest` and `occluded` over node test `$test`, with
/// the attributes given: the AVX ones compiled with their target features so the node and leaf
/// tests inline into the loop (no FMA: see [`simd`]); SSE2 and scalar out of line like them
/// (inlined, their loops made every caller of [`WideBvh::closest`], `Scene::intersect`, tens of
/// kilobytes long for paths that run only on CPUs without AVX2). `PREFETCH` as [`WideBvh`]'s
/// `prefetch` (only the AVX-512 path reads it).
macro_rules! instantiate {
    ($(#[$attr:meta])* $closest:ident, $occluded:ident, $test:ty) => {
        $(#[$attr])*
        unsafe fn $closest<const PREFETCH: bool>(
            n: &[Node8],
            t: &[Tri4],
            o: [f32; 3],
            d: [f32; 3],
            tmax: f32,
            stack: &mut [MaybeUninit<Entry>],
        ) -> Option<(f32, u32, [f32; 2])> {
            // SAFETY: forwarded.
            unsafe { traverse::closest::<$test, PREFETCH>(n, t, o, d, tmax, stack) }
        }

        $(#[$attr])*
        unsafe fn $occluded<const PREFETCH: bool>(
            n: &[Node8],
            t: &[Tri4],
            o: [f32; 3],
            d: [f32; 3],
            tmax: f32,
            stack: &mut [MaybeUninit<u32>],
        ) -> bool {
            // SAFETY: forwarded.
            unsafe { traverse::occluded::<$test, PREFETCH>(n, t, o, d, tmax, stack) }
        }
    };
}

instantiate!(
    #[inline(never)]
    closest_scalar,
    occluded_scalar,
    simd::Scalar
);
instantiate!(
    #[cfg(target_arch = "x86_64")]
    #[inline(never)]
    closest_sse2,
    occluded_sse2,
    simd::Sse2
);
instantiate!(
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    closest_avx2,
    occluded_avx2,
    simd::Avx2
);
instantiate!(
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl")]
    closest_avx512,
    occluded_avx512,
    simd::Avx512
);

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng, rngs::SmallRng};

    /// A tree built in eight-way median-split parts (40 triangles each) finds on every
    /// ray the distance a brute-force loop over all triangles finds (bit for bit: the box
    /// test culls nothing it touches and the triangle test is the same), a triangle hit at
    /// that distance, and occlusion exactly when a hit exists.
    #[test]
    fn split_tree_matches_brute_force() {
        let mut rng = SmallRng::seed_from_u64(29);
        let input: Vec<obvhs::triangle::Triangle> = (0..3000)
            .map(|_| {
                let c = [0; 3].map(|_| rng.random_range(0.0f32..1.0));
                let mut v = || {
                    glam::Vec3A::from([0, 1, 2].map(|a| c[a] + rng.random_range(-0.05f32..0.05)))
                };
                obvhs::triangle::Triangle {
                    v0: v(),
                    v1: v(),
                    v2: v(),
                }
            })
            .collect();
        let tris: Vec<Tri> = input
            .iter()
            .map(|t| Tri::new(t.v0.into(), t.v1.into(), t.v2.into()))
            .collect();
        let (bvh, ids) = WideBvh::from_collapsed(&input, build::build_chunked(&input, 40).unwrap());
        let mut hits = 0;
        for _ in 0..3000 {
            let o = [0; 3].map(|_| rng.random_range(-0.3f32..1.3));
            let p = [0; 3].map(|_| rng.random_range(0.0f32..1.0));
            let d = [0, 1, 2].map(|a| p[a] - o[a]);
            let tmax = if rng.random::<bool>() {
                f32::INFINITY
            } else {
                1.0
            };
            let brute = tris
                .iter()
                .filter_map(|t| t.intersect(o, d, tmax))
                .min_by(f32::total_cmp);
            let got = bvh.closest(o, d, tmax);
            assert_eq!(got.map(|h| h.0.to_bits()), brute.map(f32::to_bits));
            if let Some((t, id, _)) = got {
                let i = ids[id as usize] as usize;
                assert_eq!(
                    tris[i].intersect(o, d, tmax),
                    Some(t),
                    "the reported triangle"
                );
                hits += 1;
            }
            assert_eq!(bvh.occluded(o, d, tmax), brute.is_some());
        }
        assert!(hits > 1000, "{hits} hits");
    }

    /// The child prefetch is only a hint: every path, with it and without it, reports the
    /// scalar path's closest hit (distance bits, triangle, barycentric bits) and occlusion
    /// on every ray, so the size threshold that picks it cannot change an image.
    #[test]
    fn prefetch_choice_changes_no_result() {
        let mut rng = SmallRng::seed_from_u64(31);
        let input: Vec<obvhs::triangle::Triangle> = (0..4000)
            .map(|_| {
                let c = [0; 3].map(|_| rng.random_range(0.0f32..1.0));
                let mut v = || {
                    glam::Vec3A::from([0, 1, 2].map(|a| c[a] + rng.random_range(-0.04f32..0.04)))
                };
                obvhs::triangle::Triangle {
                    v0: v(),
                    v1: v(),
                    v2: v(),
                }
            })
            .collect();
        let (mut bvh, _) = WideBvh::build(&input).unwrap();
        let rays: Vec<([f32; 3], [f32; 3])> = (0..4000)
            .map(|_| {
                let o = [0; 3].map(|_| rng.random_range(-0.3f32..1.3));
                let p = [0; 3].map(|_| rng.random_range(0.0f32..1.0));
                (o, [0, 1, 2].map(|a| p[a] - o[a]))
            })
            .collect();
        bvh.set_simd_path(SimdPath::Scalar).unwrap();
        let bits = |h: Option<(f32, u32, [f32; 2])>| {
            h.map(|(t, id, uv)| (t.to_bits(), id, uv.map(f32::to_bits)))
        };
        let want: Vec<_> = rays
            .iter()
            .map(|&(o, d)| (bits(bvh.closest(o, d, 1.0)), bvh.occluded(o, d, 1.0)))
            .collect();
        assert!(want.iter().filter(|w| w.1).count() > 500, "too few hits");
        for path in SimdPath::available() {
            bvh.set_simd_path(path).unwrap();
            for prefetch in [false, true] {
                bvh.prefetch = prefetch;
                for (&(o, d), w) in rays.iter().zip(&want) {
                    let got = (bits(bvh.closest(o, d, 1.0)), bvh.occluded(o, d, 1.0));
                    assert_eq!(&got, w, "{path:?} prefetch {prefetch}");
                }
            }
        }
    }
}
