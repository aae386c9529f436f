//! `wide`: ptlab's own 8-wide BVH in pure Rust.
//!
//! * [`sah`]: the binned SAH binary BVH (one triangle per leaf) the collapse starts from;
//! * [`build`]: that binary BVH collapsed into 8-wide nodes (SAH dynamic programme), and
//!   the eight-part split of large scenes;
//! * [`node`]: the node layout (f32 SoA child boxes, 224 bytes);
//! * [`simd`]: ray vs eight boxes — AVX-512 / AVX2 / SSE2 / scalar, picked at run time,
//!   bit-identical;
//! * [`traverse`]: ordered single-ray traversal with a fixed stack, any-hit for shadows;
//! * [`packet`]: the same answers for up to 16 rays at once (one box or triangle vs 16
//!   rays per vector op), for batches of coherent rays;
//! * [`triangle`]: Möller–Trumbore, the same arithmetic as obvhs' `RtTriangle`, four
//!   triangles of a leaf at a time.
//!
//! Eight lanes rather than four: one AVX2 instruction tests all eight boxes, so a node
//! visit costs what a 4-wide one does on AVX2 while the tree has about half the levels
//! (Embree's `BVH8` on AVX2 machines, for the same reason); SSE2 machines pay two 4-lane
//! passes per node, still fewer visits than a binary tree.

pub mod build;
pub mod node;
pub mod packet;
pub mod sah;
pub mod simd;
pub mod traverse;
pub mod triangle;

use super::hugepages::HugeArray;
use node::Node8;
use packet::{LANES, Packet, PacketHits};
pub use simd::SimdPath;
use std::mem::MaybeUninit;
use traverse::{Entry, stack_len};
use triangle::{Tri, Tri4};

/// Stack entries kept on the thread's stack; deeper trees (only pathological inputs)
/// use a heap stack per query instead.
const INLINE_STACK: usize = 256;

/// The wide BVH over triangles given in BVH space.
pub struct WideBvh {
    /// Nodes and packets in huge-page-advised memory when large (`accel::hugepages`).
    nodes: HugeArray<Node8>,
    /// Four-lane triangle packets; a leaf is one or two consecutive ones.
    tris: HugeArray<Tri4>,
    depth: u32,
    path: SimdPath,
    /// Whether the AVX-512 and AVX2 traversals (single rays and packets) prefetch the hit
    /// children (`traverse`): only for trees larger than [`PREFETCH_ABOVE`].
    prefetch: bool,
    /// Rays at or below which a packet's subtree is handed to the single-ray traversal,
    /// one ray at a time ([`packet`]; [`PACKET_SWITCH`] unless set for a measurement).
    packet_switch: u32,
}

/// Default of [`WideBvh::set_packet_switch`] (`docs/accel.md`, "Packet traversal").
pub const PACKET_SWITCH: u32 = 8;

/// Tree size (nodes and packets) above which the AVX traversals prefetch children:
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
        // Both arrays are read at random by every traversal step: huge pages where they
        // are large (`accel::hugepages`).
        let mut tris = HugeArray::filled(c.packets as usize, Tri4::EMPTY);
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
                nodes: HugeArray::from_vec(c.nodes),
                tris,
                depth: c.depth,
                path: SimdPath::detect(),
                prefetch: bytes > PREFETCH_ABOVE,
                packet_switch: PACKET_SWITCH,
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

    /// The packet traversal goes on ray by ray in a subtree entered by at most `rays`
    /// rays (0: never; 16: always, as the per-ray loop). Any value gives the same results.
    pub fn set_packet_switch(&mut self, rays: u32) {
        self.packet_switch = rays;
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
                SimdPath::Avx2 if self.prefetch => closest_avx2::<true>(n, t, o, d, tmax, stack),
                #[cfg(target_arch = "x86_64")]
                SimdPath::Avx2 => closest_avx2::<false>(n, t, o, d, tmax, stack),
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
                SimdPath::Avx2 if self.prefetch => occluded_avx2::<true>(n, t, o, d, tmax, stack),
                #[cfg(target_arch = "x86_64")]
                SimdPath::Avx2 => occluded_avx2::<false>(n, t, o, d, tmax, stack),
                #[cfg(target_arch = "x86_64")]
                SimdPath::Sse2 => occluded_sse2::<true>(n, t, o, d, tmax, stack),
                _ => occluded_scalar::<true>(n, t, o, d, tmax, stack),
            }
        }
    }
}

impl WideBvh {
    /// [`WideBvh::closest`] of each ray of `p` in `active` (bit `i` for lane `i`), bit for
    /// bit (distance, index, barycentrics), traced together ([`packet`]); lanes outside
    /// `active` report no hit.
    #[inline]
    pub fn closest_packet(&self, p: &Packet, active: u32) -> PacketHits {
        let need = stack_len(self.depth);
        if need <= INLINE_STACK {
            let mut tn = [const { MaybeUninit::<[f32; LANES]>::uninit() }; INLINE_STACK];
            let mut cm = [const { MaybeUninit::<(u32, u32)>::uninit() }; INLINE_STACK];
            let mut one = [const { MaybeUninit::<Entry>::uninit() }; INLINE_STACK];
            self.closest_packet_with(p, active, &mut tn, &mut cm, &mut one)
        } else {
            let mut tn = vec![MaybeUninit::<[f32; LANES]>::uninit(); need];
            let mut cm = vec![MaybeUninit::<(u32, u32)>::uninit(); need];
            let mut one = vec![MaybeUninit::<Entry>::uninit(); need];
            self.closest_packet_with(p, active, &mut tn, &mut cm, &mut one)
        }
    }

    #[inline(always)]
    fn closest_packet_with(
        &self,
        p: &Packet,
        active: u32,
        tn: &mut [MaybeUninit<[f32; LANES]>],
        cm: &mut [MaybeUninit<(u32, u32)>],
        one: &mut [MaybeUninit<Entry>],
    ) -> PacketHits {
        let (n, t) = (&self.nodes[..], &self.tris[..]);
        let active = active & ((1u32 << LANES) - 1);
        let s = self.packet_switch;
        // SAFETY: `path` is supported (checked when set); the stacks hold `stack_len`.
        unsafe {
            match self.path {
                #[cfg(target_arch = "x86_64")]
                SimdPath::Avx512 if self.prefetch => {
                    packet_closest_avx512::<true>(n, t, p, active, s, tn, cm, one)
                }
                #[cfg(target_arch = "x86_64")]
                SimdPath::Avx512 => packet_closest_avx512::<false>(n, t, p, active, s, tn, cm, one),
                #[cfg(target_arch = "x86_64")]
                SimdPath::Avx2 if self.prefetch => {
                    packet_closest_avx2::<true>(n, t, p, active, s, tn, cm, one)
                }
                #[cfg(target_arch = "x86_64")]
                SimdPath::Avx2 => packet_closest_avx2::<false>(n, t, p, active, s, tn, cm, one),
                #[cfg(target_arch = "x86_64")]
                SimdPath::Sse2 => packet_closest_sse2::<false>(n, t, p, active, s, tn, cm, one),
                _ => packet_closest_scalar::<false>(n, t, p, active, s, tn, cm, one),
            }
        }
    }

    /// The lanes of `active` whose ray [`WideBvh::occluded`] reports blocked, traced
    /// together ([`packet`]).
    #[inline]
    pub fn occluded_packet(&self, p: &Packet, active: u32) -> u32 {
        let need = stack_len(self.depth);
        if need <= INLINE_STACK {
            let mut cm = [const { MaybeUninit::<(u32, u32)>::uninit() }; INLINE_STACK];
            let mut one = [const { MaybeUninit::<u32>::uninit() }; INLINE_STACK];
            self.occluded_packet_with(p, active, &mut cm, &mut one)
        } else {
            let mut cm = vec![MaybeUninit::<(u32, u32)>::uninit(); need];
            let mut one = vec![MaybeUninit::<u32>::uninit(); need];
            self.occluded_packet_with(p, active, &mut cm, &mut one)
        }
    }

    #[inline(always)]
    fn occluded_packet_with(
        &self,
        p: &Packet,
        active: u32,
        cm: &mut [MaybeUninit<(u32, u32)>],
        one: &mut [MaybeUninit<u32>],
    ) -> u32 {
        let (n, t) = (&self.nodes[..], &self.tris[..]);
        let active = active & ((1u32 << LANES) - 1);
        let s = self.packet_switch;
        // SAFETY: as in `closest_packet_with`.
        unsafe {
            match self.path {
                #[cfg(target_arch = "x86_64")]
                SimdPath::Avx512 if self.prefetch => {
                    packet_occluded_avx512::<true>(n, t, p, active, s, cm, one)
                }
                #[cfg(target_arch = "x86_64")]
                SimdPath::Avx512 => packet_occluded_avx512::<false>(n, t, p, active, s, cm, one),
                #[cfg(target_arch = "x86_64")]
                SimdPath::Avx2 if self.prefetch => {
                    packet_occluded_avx2::<true>(n, t, p, active, s, cm, one)
                }
                #[cfg(target_arch = "x86_64")]
                SimdPath::Avx2 => packet_occluded_avx2::<false>(n, t, p, active, s, cm, one),
                #[cfg(target_arch = "x86_64")]
                SimdPath::Sse2 => packet_occluded_sse2::<false>(n, t, p, active, s, cm, one),
                _ => packet_occluded_scalar::<false>(n, t, p, active, s, cm, one),
            }
        }
    }
}

/// One instantiation of the packet traversal over lanes `$lanes`, as [`instantiate`]
/// does for the single-ray one: AVX-512 with its registers and mask compares, AVX2 and
/// the rest with the portable lanes compiled for their vector width.
macro_rules! instantiate_packet {
    ($(#[$attr:meta])* $closest:ident, $occluded:ident, $lanes:ty, $test:ty) => {
        $(#[$attr])*
        #[allow(clippy::too_many_arguments)]
        unsafe fn $closest<const PREFETCH: bool>(
            n: &[Node8],
            t: &[Tri4],
            p: &Packet,
            active: u32,
            switch: u32,
            tn: &mut [MaybeUninit<[f32; LANES]>],
            cm: &mut [MaybeUninit<(u32, u32)>],
            one: &mut [MaybeUninit<Entry>],
        ) -> PacketHits {
            // SAFETY: forwarded.
            unsafe { packet::closest::<$lanes, $test, PREFETCH>(n, t, p, active, switch, tn, cm, one) }
        }

        $(#[$attr])*
        unsafe fn $occluded<const PREFETCH: bool>(
            n: &[Node8],
            t: &[Tri4],
            p: &Packet,
            active: u32,
            switch: u32,
            cm: &mut [MaybeUninit<(u32, u32)>],
            one: &mut [MaybeUninit<u32>],
        ) -> u32 {
            // SAFETY: forwarded.
            unsafe { packet::occluded::<$lanes, $test, PREFETCH>(n, t, p, active, switch, cm, one) }
        }
    };
}

instantiate_packet!(
    #[inline(never)]
    packet_closest_scalar,
    packet_occluded_scalar,
    packet::Portable,
    simd::Scalar
);
instantiate_packet!(
    #[cfg(target_arch = "x86_64")]
    #[inline(never)]
    packet_closest_sse2,
    packet_occluded_sse2,
    packet::Portable,
    simd::Sse2
);
instantiate_packet!(
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    packet_closest_avx2,
    packet_occluded_avx2,
    packet::Avx2,
    simd::Avx2
);
instantiate_packet!(
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl")]
    packet_closest_avx512,
    packet_occluded_avx512,
    packet::Avx512,
    simd::Avx512
);

/// One instantiation of the traversal, `closest` and `occluded` over node test `$test`, with
/// the attributes given: the AVX ones compiled with their target features so the node and leaf
/// tests inline into the loop (no FMA: see [`simd`]); SSE2 and scalar out of line like them
/// (inlined, their loops made every caller of [`WideBvh::closest`], `Scene::intersect`, tens of
/// kilobytes long for paths that run only on CPUs without AVX2). `PREFETCH` as [`WideBvh`]'s
/// `prefetch` (the AVX-512 and AVX2 paths read it).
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

    type Bits = Option<(u32, u32, [u32; 2])>;

    fn bits(h: Option<(f32, u32, [f32; 2])>) -> Bits {
        h.map(|(t, id, uv)| (t.to_bits(), id, uv.map(f32::to_bits)))
    }

    fn tri(v0: [f32; 3], v1: [f32; 3], v2: [f32; 3]) -> obvhs::triangle::Triangle {
        obvhs::triangle::Triangle {
            v0: v0.into(),
            v1: v1.into(),
            v2: v2.into(),
        }
    }

    /// A 12 × 12 grid of quads in z = 0.5 (shared edges and vertices), the same grid again
    /// (every triangle duplicated at another index), a tilted grid crossing it, and a
    /// random soup: rays through it tie in `t` often.
    fn tie_scene(rng: &mut SmallRng) -> Vec<obvhs::triangle::Triangle> {
        let mut v = Vec::new();
        for copy in 0..2 {
            for i in 0..12 {
                for j in 0..12 {
                    let (x0, y0) = (i as f32 / 12.0, j as f32 / 12.0);
                    let (x1, y1) = (x0 + 1.0 / 12.0, y0 + 1.0 / 12.0);
                    let z = |x: f32| if copy == 0 { 0.5 } else { 0.5 + 0.0 * x };
                    v.push(tri([x0, y0, z(x0)], [x1, y0, z(x1)], [x1, y1, z(x1)]));
                    v.push(tri([x0, y0, z(x0)], [x1, y1, z(x1)], [x0, y1, z(x0)]));
                }
            }
        }
        for i in 0..8 {
            let x0 = i as f32 / 8.0;
            let x1 = x0 + 0.125;
            v.push(tri([x0, 0.0, 0.0], [x1, 0.0, 0.2], [x1, 1.0, 1.0]));
            v.push(tri([x0, 0.0, 0.0], [x1, 1.0, 1.0], [x0, 1.0, 0.8]));
        }
        for _ in 0..400 {
            let c = [0; 3].map(|_| rng.random_range(0.0f32..1.0));
            let mut p = || [0, 1, 2].map(|a| c[a] + rng.random_range(-0.05f32..0.05));
            v.push(tri(p(), p(), p()));
        }
        v
    }

    /// Rays of every class the packet tests need: random; coherent bundles (jittered rays
    /// from one eye through one pixel); a common origin in random directions; through grid
    /// vertices and edge midpoints; with zero and negative-zero direction components; with
    /// `tmax` cut at a hit (exactly the hit's `t`, so it is excluded) and just above it.
    fn ray_classes(rng: &mut SmallRng, bvh: &WideBvh) -> Vec<([f32; 3], [f32; 3], f32)> {
        let mut rays = Vec::new();
        let inf = f32::INFINITY;
        for _ in 0..64 {
            let o = [0; 3].map(|_| rng.random_range(-0.3f32..1.3));
            let p = [0; 3].map(|_| rng.random_range(0.0f32..1.0));
            rays.push((o, [0, 1, 2].map(|a| p[a] - o[a]), inf));
        }
        for _ in 0..8 {
            let eye = [0.5, 0.5, 2.0];
            let (px, py) = (rng.random_range(0.0f32..1.0), rng.random_range(0.0f32..1.0));
            for _ in 0..16 {
                let (jx, jy) = (rng.random::<f32>() / 64.0, rng.random::<f32>() / 64.0);
                rays.push((eye, [px + jx - 0.5, py + jy - 0.5, -1.5], inf));
            }
        }
        for _ in 0..4 {
            let o = [0; 3].map(|_| rng.random_range(0.2f32..0.8));
            for _ in 0..16 {
                let d = [0; 3].map(|_| rng.random_range(-1.0f32..1.0));
                rays.push((o, d, inf));
            }
        }
        for _ in 0..64 {
            let (i, j) = (rng.random_range(0..=12), rng.random_range(0..=12));
            let mut p = [i as f32 / 12.0, j as f32 / 12.0, 0.5];
            match rng.random_range(0..3) {
                0 => p[0] += 0.5 / 12.0,
                1 => p[1] += 0.5 / 12.0,
                _ => {}
            }
            let o = [
                p[0] + rng.random_range(-0.5f32..0.5),
                p[1] + rng.random_range(-0.5f32..0.5),
                1.5,
            ];
            rays.push((o, [0, 1, 2].map(|a| p[a] - o[a]), inf));
        }
        for k in 0..48 {
            let o = [0; 3].map(|_| rng.random_range(0.1f32..0.9));
            let mut d = [0.0f32; 3];
            d[k % 3] = if k % 2 == 0 { 1.0 } else { -1.0 };
            d[(k + 1) % 3] = if k % 4 < 2 { 0.0 } else { -0.0 };
            if k % 5 == 0 {
                d[(k + 2) % 3] = rng.random_range(-1.0f32..1.0);
            }
            rays.push((o, d, inf));
        }
        let cut: Vec<_> = rays
            .iter()
            .filter_map(|&(o, d, _)| bvh.closest(o, d, inf).map(|h| (o, d, h.0)))
            .take(64)
            .collect();
        for (i, (o, d, t)) in cut.into_iter().enumerate() {
            let t = if i % 2 == 0 {
                t
            } else {
                f32::from_bits(t.to_bits() + 1)
            };
            rays.push((o, d, t));
        }
        rays
    }

    /// The canonical tie-break: on every SIMD path the closest hit is the lexicographic
    /// minimum of `(t, leaf-order index)` over all triangles a brute-force loop finds with
    /// `0 ≤ t < tmax` (bit for bit: distance, index, barycentrics), on rays through shared
    /// edges and vertices and through duplicated triangles, where the lower index must win
    /// whichever leaf the traversal visits first.
    #[test]
    fn closest_is_the_lowest_index_of_equal_distances() {
        let mut rng = SmallRng::seed_from_u64(37);
        let input = tie_scene(&mut rng);
        let (mut bvh, ids) =
            WideBvh::from_collapsed(&input, build::build_chunked(&input, 6).unwrap());
        // Rays along an axis can graze a box face where the triangle test (other rounding)
        // still reports an edge hit that no traversal reaches: left out of this check
        // (the packet test keeps them, where both traversals apply the same box test).
        let rays: Vec<_> = ray_classes(&mut rng, &bvh)
            .into_iter()
            .filter(|r| r.1.iter().all(|c| c.abs() > 1e-3))
            .collect();
        let brute = |o, d, tmax| {
            let mut best: Option<(f32, u32, [f32; 2])> = None;
            for (id, &i) in ids.iter().enumerate() {
                if i == u32::MAX {
                    continue;
                }
                let t = bvh.tris[id / 4].get(id % 4);
                if let Some((t, uv)) = t.hit(o, d, tmax)
                    && t < tmax
                    && best.is_none_or(|b| t < b.0)
                {
                    best = Some((t, id as u32, uv));
                }
            }
            best
        };
        let mut ties = 0;
        let want: Vec<Bits> = rays
            .iter()
            .map(|&(o, d, tmax)| {
                let b = brute(o, d, tmax);
                if let Some((t, ..)) = b {
                    let n = ids
                        .iter()
                        .enumerate()
                        .filter(|&(id, &i)| {
                            i != u32::MAX
                                && bvh.tris[id / 4].get(id % 4).intersect(o, d, tmax) == Some(t)
                        })
                        .count();
                    ties += usize::from(n > 1);
                }
                bits(b)
            })
            .collect();
        assert!(ties > 100, "only {ties} rays with tied hits");
        for path in SimdPath::available() {
            bvh.set_simd_path(path).unwrap();
            for (&(o, d, tmax), w) in rays.iter().zip(&want) {
                assert_eq!(
                    &bits(bvh.closest(o, d, tmax)),
                    w,
                    "{path:?} {o:?} {d:?} {tmax}"
                );
            }
        }
    }

    /// Checks the packet traversal against the single-ray one on `rays` in packets of 16
    /// with random active masks (full, partial, with gaps): every active lane reports the
    /// single-ray closest hit (distance, index, barycentric bits) and occlusion, every
    /// inactive lane nothing, on every SIMD path. Returns the hits seen.
    fn check_packets(
        bvh: &mut WideBvh,
        rays: &[([f32; 3], [f32; 3], f32)],
        rng: &mut SmallRng,
    ) -> usize {
        let mut hits = 0;
        for path in SimdPath::available() {
            bvh.set_simd_path(path).unwrap();
            for (c, chunk) in rays.chunks(LANES).enumerate() {
                let full = (1u32 << chunk.len()) - 1;
                let masks = [
                    full,
                    full & rng.random::<u32>(),
                    full & (1 << (c % chunk.len())),
                    full & !(1 << (c % chunk.len())),
                ];
                let mut p = Packet::EMPTY;
                for (i, &(o, d, tmax)) in chunk.iter().enumerate() {
                    p.set(i, o, d, tmax);
                }
                for active in masks {
                    let h = bvh.closest_packet(&p, active);
                    let occ = bvh.occluded_packet(&p, active);
                    assert_eq!(h.mask & !active, 0, "{path:?}: inactive lanes hit");
                    assert_eq!(occ & !active, 0, "{path:?}: inactive lanes blocked");
                    for (i, &(o, d, tmax)) in chunk.iter().enumerate() {
                        if active >> i & 1 == 0 {
                            continue;
                        }
                        let got =
                            (h.mask >> i & 1 != 0).then(|| (h.t[i], h.id[i], [h.u[i], h.v[i]]));
                        let want = bvh.closest(o, d, tmax);
                        assert_eq!(
                            bits(got),
                            bits(want),
                            "{path:?} lane {i}: {o:?} {d:?} {tmax}"
                        );
                        assert_eq!(
                            occ >> i & 1 != 0,
                            bvh.occluded(o, d, tmax),
                            "{path:?} lane {i}"
                        );
                        hits += usize::from(want.is_some());
                    }
                }
            }
        }
        hits
    }

    /// The packet traversal reports the single-ray answers bit for bit on every ray class
    /// of [`ray_classes`] through the tie scene (leaves of up to 6 and of up to 8
    /// triangles) and on a random soup.
    #[test]
    fn packets_match_single_rays_bit_for_bit() {
        let mut rng = SmallRng::seed_from_u64(41);
        let input = tie_scene(&mut rng);
        for chunk in [6, 40] {
            let (mut bvh, _) =
                WideBvh::from_collapsed(&input, build::build_chunked(&input, chunk).unwrap());
            let rays = ray_classes(&mut rng, &bvh);
            let hits = check_packets(&mut bvh, &rays, &mut rng);
            assert!(hits > 1000, "{hits} hits");
        }
        let (mut bvh, _) = WideBvh::build(&input).unwrap();
        let rays = ray_classes(&mut rng, &bvh);
        assert!(check_packets(&mut bvh, &rays, &mut rng) > 1000);
    }

    /// Every (leaf, triangle) hit of a ray, with the boxes on the way to its leaf: for
    /// each hit the triangle's own `t` and the path's `(node, lane)` pairs.
    fn hits_with_paths(bvh: &WideBvh, o: [f32; 3], d: [f32; 3]) -> Vec<(f32, Vec<(u32, usize)>)> {
        let mut out = Vec::new();
        let mut todo = vec![(0u32, Vec::new())];
        while let Some((n, path)) = todo.pop() {
            let node = &bvh.nodes[n as usize];
            for lane in 0..node::WIDTH {
                let c = node.child[lane];
                let mut p = path.clone();
                p.push((n, lane));
                if c & node::LEAF_BIT == 0 {
                    todo.push((c, p));
                    continue;
                }
                let (first, count) = node::leaf_range(c);
                for k in 0..count.div_ceil(4) {
                    let l = bvh.tris[(first + k) as usize].hits(
                        o,
                        d,
                        f32::INFINITY,
                        (count - 4 * k).min(4),
                    );
                    for i in 0..4 {
                        if l.mask >> i & 1 != 0 {
                            out.push((l.t[i], p.clone()));
                        }
                    }
                }
            }
        }
        out
    }

    /// Property (the canonical tie-break's premise, `traverse` module docs): a triangle the
    /// leaf test hits at `t` sits in boxes that the node test keeps when the closest hit so
    /// far is that same `t`, i.e. with the cull distance `t · CULL_SCALE` — on every box of
    /// the way from the root. Where this failed, a leaf holding a hit at (or just under)
    /// `t_best` could be culled in one visiting order and entered in another, and the
    /// packet and single-ray traversals (and so the stream and scalar kernels) could report
    /// different triangles. Checked on the rays that stress the margin: the tie scene from
    /// origins near and far (10³ scene sizes away), grazing rays (direction components of
    /// 10⁻³–10⁻⁶ across the grid's normal), axis-parallel rays with ±0 components, and the
    /// same scene moved to coordinates near 10⁴ (where an ulp is 10⁻³ of a cell).
    #[test]
    fn cull_margin_keeps_every_hit_leaf() {
        let mut rng = SmallRng::seed_from_u64(77);
        let base = tie_scene(&mut rng);
        let shifted: Vec<_> = base
            .iter()
            .map(|t| {
                tri(
                    (t.v0 + glam::Vec3A::splat(1.0e4)).into(),
                    (t.v1 + glam::Vec3A::splat(1.0e4)).into(),
                    (t.v2 + glam::Vec3A::splat(1.0e4)).into(),
                )
            })
            .collect();
        let (mut checked, mut missed, mut worst) = (0usize, 0usize, 0.0f64);
        for (input, offset) in [(&base, 0.0f32), (&shifted, 1.0e4)] {
            let (bvh, _) = WideBvh::build(input).unwrap();
            let mut rays: Vec<([f32; 3], [f32; 3])> = Vec::new();
            for _ in 0..3000 {
                let target = [0; 3].map(|_| rng.random_range(0.0f32..1.0) + offset);
                let (o, d) = match rng.random_range(0..4) {
                    0 => {
                        let o = [0; 3].map(|_| rng.random_range(-0.3f32..1.3) + offset);
                        (o, [0, 1, 2].map(|a| target[a] - o[a]))
                    }
                    1 => {
                        let dir = [0; 3].map(|_| rng.random_range(-1.0f32..1.0));
                        let o = [0, 1, 2].map(|a| target[a] - 1.0e3 * dir[a]);
                        (o, dir)
                    }
                    2 => {
                        let dz = 10f32.powf(rng.random_range(-6.0f32..-3.0))
                            * if rng.random::<bool>() { 1.0 } else { -1.0 };
                        let dir = [
                            rng.random_range(-1.0f32..1.0),
                            rng.random_range(-1.0f32..1.0),
                            dz,
                        ];
                        let o = [0, 1, 2].map(|a| target[a] - 0.7 * dir[a]);
                        (o, dir)
                    }
                    _ => {
                        let mut dir = [0.0f32; 3];
                        let a = rng.random_range(0..3);
                        dir[a] = if rng.random::<bool>() { 1.0 } else { -1.0 };
                        dir[(a + 1) % 3] = if rng.random::<bool>() { 0.0 } else { -0.0 };
                        let mut o = target;
                        o[a] -= 2.0 * dir[a];
                        (o, dir)
                    }
                };
                rays.push((o, d));
            }
            for (o, d) in rays {
                let ray = simd::BoxRay::new(o, d);
                for (t, path) in hits_with_paths(&bvh, o, d) {
                    let tcull = t * traverse::CULL_SCALE;
                    for &(n, lane) in &path {
                        let node = &bvh.nodes[n as usize];
                        let mut tnear = [0.0f32; node::WIDTH];
                        // SAFETY: the scalar test needs no CPU feature.
                        let test = |tmax: f32, tnear: &mut [f32; node::WIDTH]| unsafe {
                            <simd::Scalar as simd::NodeTest>::test(node, &ray, tmax, tnear) >> lane
                                & 1
                        };
                        if test(f32::INFINITY, &mut tnear) == 0 {
                            // Missed whatever the closest hit so far (a ray in the plane of
                            // the box's face with a zero direction component there): the
                            // same in every visiting order.
                            missed += 1;
                            continue;
                        }
                        assert!(
                            test(tcull, &mut tnear) != 0,
                            "ray {o:?} {d:?}: a hit at t = {t:e} lies in node {n} lane {lane}, \
                             entered at {:e}, culled at {tcull:e}",
                            tnear[lane]
                        );
                        if t > 0.0 {
                            worst = worst.max(tnear[lane] as f64 / t as f64 - 1.0);
                        }
                    }
                    checked += 1;
                }
            }
        }
        assert!(checked > 5000, "{checked} hits checked");
        // Headroom, not only a pass: a change to the node or triangle test that ate most of
        // the margin should show here before it shows as a culled leaf.
        assert!(
            worst < f64::from(traverse::CULL_SCALE - 1.0) / 8.0,
            "entry exceeds t by {worst:e}, over an eighth of the cull margin"
        );
        eprintln!(
            "cull margin: {checked} hits, {missed} boxes missed at any distance, \
             largest entry ÷ t − 1 = {worst:e}"
        );
    }
}
