//! Single-ray traversal of the 8-wide BVH: a stack of `(child, entry distance)` with the
//! nearest hit child taken next and the others pushed far-to-near (ordered traversal,
//! Wald et al. 2008 §4), popped entries skipped when they start beyond the closest hit so
//! far; occlusion rays stop at the first hit and skip the sort (any hit ends them).
//!
//! The stack is a caller-provided uninitialised slice (no allocation, no zeroing per
//! ray): DFS keeps at most `WIDTH − 1` entries per level on it, so `7 · depth + 1` entries
//! always suffice.
//!
//! **Canonical tie-break.** The closest hit is the lexicographic minimum of
//! `(t, leaf-order index)` over the triangles hit with `0 ≤ t < tmax`: a hit is taken if
//! `t < t_best`, or `t == t_best` with a lower index. Box culling is inclusive and a
//! little beyond (`t_near ≤ t_best ·` [`CULL_SCALE`] in the node test and on pop), so a
//! leaf holding an equal-`t` triangle is still entered. The result is then a function of the ray and the tree alone, not of the
//! visiting order, which is what lets the packet traversal ([`super::packet`]), visiting
//! in its own order, report the same triangle bit for bit.

use super::node::{LEAF_BIT, Node8, WIDTH, leaf_range};
use super::simd::NodeTest;
use super::triangle::Tri4;
use std::mem::MaybeUninit;

/// Asks for the cache lines of the hit children in `mask` (nodes: 224 bytes, packets:
/// 144 bytes, three lines at 16-byte alignment) before the sort, so the memory latency of the children visited next
/// overlaps the work on this node; on large meshes traversal waits on memory, not
/// arithmetic. A no-op off x86-64. A tree that fits in a core's L2 has nothing to wait
/// for, and there the prefetch loop is only work: traversal takes it as the `PREFETCH`
/// parameter (see [`WideBvh`](super::WideBvh)'s `prefetch`).
#[inline(always)]
pub(super) fn prefetch_children(nodes: &[Node8], tris: &[Tri4], node: &Node8, mut mask: u32) {
    #[cfg(target_arch = "x86_64")]
    while mask != 0 {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let c = node.child[mask.trailing_zeros() as usize];
        mask &= mask - 1;
        let (p, lines) = if c & LEAF_BIT == 0 {
            (nodes.as_ptr().wrapping_add(c as usize) as *const i8, 4)
        } else {
            let (first, count) = leaf_range(c);
            (
                tris.as_ptr().wrapping_add(first as usize) as *const i8,
                if count > 4 { 5 } else { 3 },
            )
        };
        for l in 0..lines {
            // SAFETY: prefetch never faults, even on a bad address.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(64 * l)) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (nodes, tris, node, mask);
}

/// How far beyond the closest hit so far closest-hit traversal still enters boxes
/// (`t_near ≤ t_best · CULL_SCALE`, in the node test and on pop): the box's entry distance
/// and the triangle's hit distance are rounded by different operations, so a triangle
/// hit at (or a few ulps from) `t_best` can lie in a box whose computed entry is a few
/// ulps beyond it (a flat box in the triangle's plane, say). Culled, it would be found or
/// not depending on the visiting order, and the canonical tie-break would not be
/// order-independent; 2⁻¹⁶ relative (about 128 ulps) covers the rounding of both, and
/// costs only the boxes entered within that sliver.
///
/// Measured, not proven: Möller–Trumbore's `t` has no relative error bound (grazing rays,
/// far origins), so no margin can be derived as [`FAR_SCALE`](super::simd::FAR_SCALE) is.
/// `cull_margin_keeps_every_hit_leaf` checks every hit's boxes on stress rays (far origins,
/// grazing and axis-parallel rays, coordinates near 10⁴): the largest entry distance is
/// `t · (1 + 2.1·10⁻⁷)`, 75× inside the margin, and the test fails if it reaches an eighth.
pub const CULL_SCALE: f32 = 1.0 + 1.0 / 65536.0;

/// A pushed child and the distance at which the ray enters its box.
#[derive(Clone, Copy, Debug)]
pub struct Entry {
    pub child: u32,
    pub t: f32,
}

/// Stack entries needed for a tree of `depth` node levels.
pub fn stack_len(depth: u32) -> usize {
    (WIDTH - 1) * depth as usize + 1
}

/// Closest hit with `t < tmax`: `(t, 4 · packet + lane, barycentrics)` — the barycentrics
/// are the leaf test's own ([`Tri4::hits`]), kept for the surface reconstruction.
///
/// # Safety
/// `T`'s instructions must be supported; `stack.len() ≥ stack_len(depth of nodes)`;
/// `nodes` and `tris` must come from one build.
#[inline(always)]
pub(super) unsafe fn closest<T: NodeTest, const PREFETCH: bool>(
    nodes: &[Node8],
    tris: &[Tri4],
    o: [f32; 3],
    d: [f32; 3],
    tmax: f32,
    stack: &mut [MaybeUninit<Entry>],
) -> Option<(f32, u32, [f32; 2])> {
    // SAFETY: forwarded.
    let b = unsafe { closest_from::<T, PREFETCH>(nodes, tris, 0, o, d, Best::none(tmax), stack) };
    b.found.then_some((b.t, b.id, b.uv))
}

/// The closest hit so far of a closest-hit query: `t` (the ray's `tmax` while none is
/// found), the leaf-order index and barycentrics, and whether there is one.
#[derive(Clone, Copy, Debug)]
pub(super) struct Best {
    pub t: f32,
    pub id: u32,
    pub found: bool,
    pub uv: [f32; 2],
}

impl Best {
    /// Nothing found yet on a ray with `tmax`. The canonical tie-break (module docs): `id`
    /// starts at 0 so that no hit at exactly the ray's own `tmax` passes `id < best`.
    #[inline(always)]
    pub fn none(tmax: f32) -> Best {
        Best {
            t: tmax,
            id: 0,
            found: false,
            uv: [0.0; 2],
        }
    }
}

/// [`closest`] over the subtree `root` only, continuing from `best`: the lexicographic
/// minimum of `best` and the subtree's hits (what the packet traversal hands a ray to when
/// its packet has thinned out).
///
/// # Safety
/// As [`closest`]; `root` is a child word of the build (a node index or a leaf).
#[inline(always)]
pub(super) unsafe fn closest_from<T: NodeTest, const PREFETCH: bool>(
    nodes: &[Node8],
    tris: &[Tri4],
    root: u32,
    o: [f32; 3],
    d: [f32; 3],
    best: Best,
    stack: &mut [MaybeUninit<Entry>],
) -> Best {
    // SAFETY: forwarded (`T`'s instructions are supported).
    let ray = unsafe { T::prepare(o, d) };
    let Best {
        t: mut tmax,
        id: mut best,
        mut found,
        uv: mut best_uv,
    } = best;
    let mut tcull = tmax * CULL_SCALE;
    let mut sp = 0usize;
    let mut cur = root;
    let mut tnear = [0.0f32; WIDTH];
    loop {
        if cur & LEAF_BIT == 0 {
            // SAFETY: child words of one build index its nodes.
            let node = unsafe { nodes.get_unchecked(cur as usize) };
            // SAFETY: forwarded.
            let mut mask = unsafe { T::test(node, &ray, tcull, &mut tnear) };
            if mask != 0 {
                if PREFETCH {
                    prefetch_children(nodes, tris, node, mask);
                }
                let first = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                if mask == 0 {
                    cur = node.child[first];
                    continue;
                }
                // Two or more: insertion-sort the hit lanes by entry distance (stable).
                let mut ents = [Entry { child: 0, t: 0.0 }; WIDTH];
                ents[0] = Entry {
                    child: node.child[first],
                    t: tnear[first],
                };
                let mut n = 1;
                while mask != 0 {
                    let i = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    let e = Entry {
                        child: node.child[i],
                        t: tnear[i],
                    };
                    let mut j = n;
                    while j > 0 && ents[j - 1].t > e.t {
                        ents[j] = ents[j - 1];
                        j -= 1;
                    }
                    ents[j] = e;
                    n += 1;
                }
                for e in ents[1..n].iter().rev() {
                    // SAFETY: at most WIDTH − 1 pushes per level (see `stack_len`).
                    unsafe { stack.get_unchecked_mut(sp).write(*e) };
                    sp += 1;
                }
                cur = ents[0].child;
                continue;
            }
        } else {
            let (first, count) = leaf_range(cur);
            if T::LEAF8 && count > 4 {
                #[cfg(target_arch = "x86_64")]
                {
                    // SAFETY: leaf words of one build number their packets; `LEAF8` only
                    // where AVX2 is (the caller's contract for `T`).
                    let l = unsafe {
                        let p = tris.get_unchecked(first as usize);
                        p.hits8(tris.get_unchecked(first as usize + 1), o, d, tmax, count)
                    };
                    let mut m = l.mask;
                    while m != 0 {
                        let lane = m.trailing_zeros();
                        m &= m - 1;
                        let (t, id) = (l.t[lane as usize], 4 * first + lane);
                        if t < tmax || (t == tmax && id < best) {
                            (tmax, best, found) = (t, id, true);
                            best_uv = [l.u[lane as usize], l.v[lane as usize]];
                        }
                    }
                }
            } else {
                for k in 0..count.div_ceil(4) {
                    let packet = first + k;
                    // SAFETY: leaf words of one build number its packets.
                    let p = unsafe { tris.get_unchecked(packet as usize) };
                    let l = p.hits(o, d, tmax, (count - 4 * k).min(4));
                    let mut m = l.mask;
                    while m != 0 {
                        let lane = m.trailing_zeros();
                        m &= m - 1;
                        let (t, id) = (l.t[lane as usize], 4 * packet + lane);
                        if t < tmax || (t == tmax && id < best) {
                            (tmax, best, found) = (t, id, true);
                            best_uv = [l.u[lane as usize], l.v[lane as usize]];
                        }
                    }
                }
            }
        }
        tcull = tmax * CULL_SCALE;
        // Pop the next entry that can still hold a closer (or an equal, lower-index) hit.
        loop {
            if sp == 0 {
                return Best {
                    t: tmax,
                    id: best,
                    found,
                    uv: best_uv,
                };
            }
            sp -= 1;
            // SAFETY: entries below `sp` were written.
            let e = unsafe { stack.get_unchecked(sp).assume_init() };
            if e.t <= tcull {
                cur = e.child;
                break;
            }
        }
    }
}

/// Whether any triangle is hit with `t < tmax`.
///
/// # Safety
/// As [`closest`].
#[inline(always)]
pub(super) unsafe fn occluded<T: NodeTest, const PREFETCH: bool>(
    nodes: &[Node8],
    tris: &[Tri4],
    o: [f32; 3],
    d: [f32; 3],
    tmax: f32,
    stack: &mut [MaybeUninit<u32>],
) -> bool {
    // SAFETY: forwarded.
    unsafe { occluded_from::<T, PREFETCH>(nodes, tris, 0, o, d, tmax, stack) }
}

/// [`occluded`] over the subtree `root` only.
///
/// # Safety
/// As [`closest_from`].
#[inline(always)]
pub(super) unsafe fn occluded_from<T: NodeTest, const PREFETCH: bool>(
    nodes: &[Node8],
    tris: &[Tri4],
    root: u32,
    o: [f32; 3],
    d: [f32; 3],
    tmax: f32,
    stack: &mut [MaybeUninit<u32>],
) -> bool {
    // SAFETY: forwarded (`T`'s instructions are supported).
    let ray = unsafe { T::prepare(o, d) };
    let mut sp = 0usize;
    let mut cur = root;
    let mut tnear = [0.0f32; WIDTH];
    loop {
        if cur & LEAF_BIT == 0 {
            // SAFETY: as in `closest`.
            let node = unsafe { nodes.get_unchecked(cur as usize) };
            // SAFETY: forwarded.
            let mut mask = unsafe { T::test(node, &ray, tmax, &mut tnear) };
            if mask != 0 {
                if PREFETCH {
                    prefetch_children(nodes, tris, node, mask);
                }
                cur = node.child[mask.trailing_zeros() as usize];
                mask &= mask - 1;
                while mask != 0 {
                    // SAFETY: as in `closest`.
                    unsafe {
                        stack
                            .get_unchecked_mut(sp)
                            .write(node.child[mask.trailing_zeros() as usize])
                    };
                    sp += 1;
                    mask &= mask - 1;
                }
                continue;
            }
        } else {
            let (first, count) = leaf_range(cur);
            if T::LEAF8 && count > 4 {
                #[cfg(target_arch = "x86_64")]
                {
                    // SAFETY: as in `closest`.
                    let l = unsafe {
                        let p = tris.get_unchecked(first as usize);
                        p.hits8(tris.get_unchecked(first as usize + 1), o, d, tmax, count)
                    };
                    let mut m = l.mask;
                    while m != 0 {
                        let lane = m.trailing_zeros() as usize;
                        m &= m - 1;
                        if l.t[lane] < tmax {
                            return true;
                        }
                    }
                }
            } else {
                for k in 0..count.div_ceil(4) {
                    // SAFETY: as in `closest`.
                    let p = unsafe { tris.get_unchecked((first + k) as usize) };
                    let (mut m, ts) = p.intersect(o, d, tmax, (count - 4 * k).min(4));
                    while m != 0 {
                        let lane = m.trailing_zeros() as usize;
                        m &= m - 1;
                        if ts[lane] < tmax {
                            return true;
                        }
                    }
                }
            }
        }
        if sp == 0 {
            return false;
        }
        sp -= 1;
        // SAFETY: entries below `sp` were written.
        cur = unsafe { stack.get_unchecked(sp).assume_init() };
    }
}
