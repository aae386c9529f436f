//! Single-ray traversal of the 8-wide BVH: a stack of `(child, entry distance)` with the
//! nearest hit child taken next and the others pushed far-to-near (ordered traversal,
//! Wald et al. 2008 §4), popped entries skipped when they start beyond the closest hit so
//! far; occlusion rays stop at the first hit and skip the sort (any hit ends them).
//!
//! The stack is a caller-provided uninitialised slice (no allocation, no zeroing per
//! ray): DFS keeps at most `WIDTH − 1` entries per level on it, so `7 · depth + 1` entries
//! always suffice. Ties in entry distance keep lane order, so the visiting order — and
//! with it which of two coincident hits is reported — is a function of the ray alone.

use super::node::{LEAF_BIT, Node8, WIDTH, leaf_range};
use super::simd::{BoxRay, NodeTest};
use super::triangle::Tri4;
use std::mem::MaybeUninit;

/// Asks for the cache lines of the hit children in `mask` (nodes: 224 bytes, packets:
/// 144 bytes, three lines at 16-byte alignment) before the sort, so the memory latency of the children visited next
/// overlaps the work on this node; on large meshes traversal waits on memory, not
/// arithmetic. A no-op off x86-64. A tree that fits in a core's L2 has nothing to wait
/// for, and there the prefetch loop is only work: traversal takes it as the `PREFETCH`
/// parameter (see [`WideBvh`](super::WideBvh)'s `prefetch`).
#[inline(always)]
fn prefetch_children(nodes: &[Node8], tris: &[Tri4], node: &Node8, mut mask: u32) {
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
    let ray = BoxRay::new(o, d);
    let mut tmax = tmax;
    let mut best = u32::MAX;
    let mut best_uv = [0.0f32; 2];
    let mut sp = 0usize;
    let mut cur = 0u32;
    let mut tnear = [0.0f32; WIDTH];
    loop {
        if cur & LEAF_BIT == 0 {
            // SAFETY: child words of one build index its nodes.
            let node = unsafe { nodes.get_unchecked(cur as usize) };
            // SAFETY: forwarded.
            let mut mask = unsafe { T::test(node, &ray, tmax, &mut tnear) };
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
                    // Lane order is packet order: as the two four-lane passes below.
                    while m != 0 {
                        let lane = m.trailing_zeros();
                        m &= m - 1;
                        if l.t[lane as usize] < tmax {
                            tmax = l.t[lane as usize];
                            best = 4 * first + lane;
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
                    // In lane order with a strict `<`: the first of equal distances wins, as
                    // in a triangle-by-triangle loop.
                    while m != 0 {
                        let lane = m.trailing_zeros();
                        m &= m - 1;
                        if l.t[lane as usize] < tmax {
                            tmax = l.t[lane as usize];
                            best = 4 * packet + lane;
                            best_uv = [l.u[lane as usize], l.v[lane as usize]];
                        }
                    }
                }
            }
        }
        // Pop the next entry that can still hold a closer hit.
        loop {
            if sp == 0 {
                return (best != u32::MAX).then_some((tmax, best, best_uv));
            }
            sp -= 1;
            // SAFETY: entries below `sp` were written.
            let e = unsafe { stack.get_unchecked(sp).assume_init() };
            if e.t <= tmax {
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
    let ray = BoxRay::new(o, d);
    let mut sp = 0usize;
    let mut cur = 0u32;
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
