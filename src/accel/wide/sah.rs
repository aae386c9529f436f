//! A top-down binned SAH binary BVH (Wald 2007, "On fast Construction of SAH-based Bounding
//! Volume Hierarchies"; the builder Embree runs at its default, medium, quality and pbrt-v4's
//! `BVHAggregate` with `SplitMethod::SAH`), one triangle per leaf, as the input of the SAH
//! collapse ([`super::build::collapse`]) in obvhs' `Bvh2` form.
//!
//! Per node, the primitives' box centroids are binned into [`BINS`] intervals on each axis
//! and the plane between two bins with the least `A_l·N_l + A_r·N_r` is taken (the SAH of
//! the two children, uniform rays, MacDonald & Booth 1990); a node whose centroids all
//! coincide is split at the middle of its range. Child boxes are the exact unions of their
//! triangles' boxes. The primitive references (box and input index, 32 bytes) are
//! partitioned in place, so the build's temporaries are those references and the binary
//! nodes (about 130 bytes per triangle).
//!
//! Deterministic: every choice is a function of the input (strict comparisons, lowest axis
//! and plane on ties), and subtrees built in parallel ([`rayon::join`] above
//! [`PARALLEL_ABOVE`] references) are written to disjoint node ranges fixed before the
//! fork, so the tree does not depend on the thread count.

use obvhs::aabb::Aabb;
use obvhs::bvh2::{Bvh2, node::Bvh2Node};
use obvhs::triangle::Triangle;

/// Bins per axis (Wald 2007 found 16–32 within a few per cent of the full sweep).
pub const BINS: usize = 32;

/// Nodes of at most this many references take the best of all `n − 1` planes between
/// their centroids sorted on each axis (the full sweep, MacDonald & Booth 1990) instead of
/// the binned estimate, which is coarse where a few triangles share the bins.
pub const SWEEP_BELOW: usize = 64;

/// Subtrees of more references than this build their two children in parallel.
pub const PARALLEL_ABOVE: usize = 1 << 14;

/// A triangle's box and input index.
#[derive(Clone, Copy, Debug)]
struct PrimRef {
    lo: [f32; 3],
    id: u32,
    hi: [f32; 3],
}

impl PrimRef {
    /// Twice the box centroid (the factor is immaterial to binning).
    #[inline(always)]
    fn c(&self, a: usize) -> f32 {
        self.lo[a] + self.hi[a]
    }
}

/// A box as the binning sweeps it: obvhs' [`Aabb`] (the form the finished nodes take, in
/// [`aabb`](Bounds::aabb)) holds two `Vec3A`s, 32 bytes with padding lanes; this is
/// the 24-byte `[f32; 3]` pair of [`PrimRef`], so a bin's box and a reference's box grow
/// with the same scalar `min`/`max` per axis and no conversion in the inner loop.
#[derive(Clone, Copy, Debug)]
struct Bounds {
    lo: [f32; 3],
    hi: [f32; 3],
}

impl Bounds {
    const EMPTY: Bounds = Bounds {
        lo: [f32::INFINITY; 3],
        hi: [f32::NEG_INFINITY; 3],
    };

    #[inline(always)]
    fn grow(&mut self, p: &PrimRef) {
        for a in 0..3 {
            self.lo[a] = self.lo[a].min(p.lo[a]);
            self.hi[a] = self.hi[a].max(p.hi[a]);
        }
    }

    #[inline(always)]
    fn union(&self, o: &Bounds) -> Bounds {
        let mut b = *self;
        for a in 0..3 {
            b.lo[a] = b.lo[a].min(o.lo[a]);
            b.hi[a] = b.hi[a].max(o.hi[a]);
        }
        b
    }

    /// Half the surface area (0 for an empty box).
    #[inline(always)]
    fn half_area(&self) -> f32 {
        let d = [0, 1, 2].map(|a| (self.hi[a] - self.lo[a]).max(0.0));
        d[0] * d[1] + d[1] * d[2] + d[2] * d[0]
    }

    fn aabb(&self) -> Aabb {
        Aabb {
            min: self.lo.into(),
            max: self.hi.into(),
        }
    }
}

/// The binary BVH over `tris` (non-empty): node 0 the root, an inner node's children at
/// `first_index` and `first_index + 1`, every leaf one triangle.
pub fn build(tris: &[Triangle]) -> Bvh2 {
    assert!(!tris.is_empty(), "a BVH over no triangles");
    let mut refs: Vec<PrimRef> = tris
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let lo = t.v0.min(t.v1).min(t.v2);
            let hi = t.v0.max(t.v1).max(t.v2);
            PrimRef {
                lo: lo.into(),
                id: i as u32,
                hi: hi.into(),
            }
        })
        .collect();
    let mut bounds = Bounds::EMPTY;
    refs.iter().for_each(|p| bounds.grow(p));
    // A binary tree over n single-triangle leaves has 2n − 1 nodes; each subtree of n
    // references owns exactly that many slots, so parallel subtrees write disjoint ranges.
    let mut nodes = vec![Bvh2Node::default(); 2 * refs.len() - 1];
    let (root, rest) = nodes.split_first_mut().expect("at least one node");
    subtree(&mut refs, 0, bounds, root, rest, 1);
    let primitive_indices = refs.iter().map(|p| p.id).collect();
    Bvh2 {
        nodes,
        primitive_indices,
        ..Bvh2::default()
    }
}

/// Builds the subtree over `refs` (which start at reference `offset` of the whole
/// build) into `node` and its descendants into `rest` (`2·len − 2` slots, the first of
/// which is node number `base` of the whole tree).
fn subtree(
    refs: &mut [PrimRef],
    offset: usize,
    bounds: Bounds,
    node: &mut Bvh2Node,
    rest: &mut [Bvh2Node],
    base: usize,
) {
    debug_assert_eq!(rest.len(), 2 * refs.len() - 2);
    if refs.len() == 1 {
        *node = Bvh2Node::new(bounds.aabb(), 1, offset as u32);
        return;
    }
    let (mid, lb, rb) = split(refs);
    *node = Bvh2Node::new(bounds.aabb(), 0, base as u32);
    // Layout of `rest`: the two children, then the left subtree's 2·mid − 2 descendants,
    // then the right one's.
    let (kids, desc) = rest.split_at_mut(2);
    let (lk, rk) = kids.split_at_mut(1);
    let (ld, rd) = desc.split_at_mut(2 * mid - 2);
    let (lr, rr) = refs.split_at_mut(mid);
    let (lbase, rbase) = (base + 2, base + 2 + 2 * mid - 2);
    let (l, r) = (&mut lk[0], &mut rk[0]);
    if lr.len() + rr.len() > PARALLEL_ABOVE {
        rayon::join(
            || subtree(lr, offset, lb, l, ld, lbase),
            || subtree(rr, offset + mid, rb, r, rd, rbase),
        );
    } else {
        subtree(lr, offset, lb, l, ld, lbase);
        subtree(rr, offset + mid, rb, r, rd, rbase);
    }
}

/// Partitions `refs` (at least two) by the best binned SAH plane: returns the left
/// count (`1 ..= len − 1`) and the two sides' boxes.
fn split(refs: &mut [PrimRef]) -> (usize, Bounds, Bounds) {
    let n = refs.len();
    if n <= SWEEP_BELOW {
        return sweep(refs);
    }
    let (mut clo, mut chi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for p in refs.iter() {
        for a in 0..3 {
            clo[a] = clo[a].min(p.c(a));
            chi[a] = chi[a].max(p.c(a));
        }
    }
    // Bin index of a centroid on each axis; an axis without extent is not binned.
    let scale: [f32; 3] = [0, 1, 2].map(|a| {
        let e = chi[a] - clo[a];
        if e > 0.0 {
            BINS as f32 * (1.0 - 1e-6) / e
        } else {
            0.0
        }
    });
    let bin = |p: &PrimRef, a: usize| -> usize {
        (((p.c(a) - clo[a]) * scale[a]) as usize).min(BINS - 1)
    };
    let mut counts = [[0u32; BINS]; 3];
    let mut boxes = [[Bounds::EMPTY; BINS]; 3];
    for p in refs.iter() {
        for a in 0..3 {
            let b = bin(p, a);
            counts[a][b] += 1;
            boxes[a][b].grow(p);
        }
    }
    // Best plane: after bin `k` on axis `a` (left = bins 0..=k), with the two sides' boxes
    // (the unions of their bins' boxes, so exactly those of their references).
    let mut best: Option<(f32, usize, usize, Bounds, Bounds)> = None;
    for a in 0..3 {
        if scale[a] == 0.0 {
            continue;
        }
        let mut right = [(0.0f32, Bounds::EMPTY); BINS];
        let mut right_box = Bounds::EMPTY;
        let mut right_n = 0u32;
        for k in (1..BINS).rev() {
            right_box = right_box.union(&boxes[a][k]);
            right_n += counts[a][k];
            right[k] = (right_box.half_area() * right_n as f32, right_box);
        }
        let mut left_box = Bounds::EMPTY;
        let mut left_n = 0u32;
        for k in 0..BINS - 1 {
            left_box = left_box.union(&boxes[a][k]);
            left_n += counts[a][k];
            if left_n == 0 || left_n as usize == n {
                continue;
            }
            let cost = left_box.half_area() * left_n as f32 + right[k + 1].0;
            if best.is_none_or(|(c, ..)| cost < c) {
                best = Some((cost, a, k, left_box, right[k + 1].1));
            }
        }
    }
    match best {
        Some((_, a, k, lb, rb)) => {
            // Partition: references in bins 0..=k first (Hoare-style, in place).
            let (mut i, mut j) = (0usize, n);
            while i < j {
                if bin(&refs[i], a) <= k {
                    i += 1;
                } else {
                    j -= 1;
                    refs.swap(i, j);
                }
            }
            debug_assert!(i > 0 && i < n);
            (i, lb, rb)
        }
        // Every centroid in one point: any split is as good; halve the range.
        None => halves(refs, n / 2),
    }
}

/// The sides' boxes of `refs` split at `mid`.
fn halves(refs: &[PrimRef], mid: usize) -> (usize, Bounds, Bounds) {
    let (mut lb, mut rb) = (Bounds::EMPTY, Bounds::EMPTY);
    refs[..mid].iter().for_each(|p| lb.grow(p));
    refs[mid..].iter().for_each(|p| rb.grow(p));
    (mid, lb, rb)
}

/// [`split`] by the full sweep: per axis, the references sorted by centroid (input index
/// on ties, a total order) and every plane between neighbours costed.
fn sweep(refs: &mut [PrimRef]) -> (usize, Bounds, Bounds) {
    let n = refs.len();
    let key =
        |a: usize| move |x: &PrimRef, y: &PrimRef| x.c(a).total_cmp(&y.c(a)).then(x.id.cmp(&y.id));
    let mut best: Option<(f32, usize, usize)> = None;
    let mut right_cost = [0.0f32; SWEEP_BELOW];
    for a in 0..3 {
        refs.sort_unstable_by(key(a));
        let mut rb = Bounds::EMPTY;
        for k in (1..n).rev() {
            rb.grow(&refs[k]);
            right_cost[k] = rb.half_area() * (n - k) as f32;
        }
        let mut lb = Bounds::EMPTY;
        for k in 1..n {
            lb.grow(&refs[k - 1]);
            let cost = lb.half_area() * k as f32 + right_cost[k];
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, a, k));
            }
        }
    }
    let (_, a, mid) = best.expect("two or more references have a plane");
    if a != 2 {
        refs.sort_unstable_by(key(a));
    }
    halves(refs, mid)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3A;
    use rand::{RngExt, SeedableRng, rngs::SmallRng};

    fn random_tris(n: usize, seed: u64) -> Vec<Triangle> {
        let mut rng = SmallRng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                let c = Vec3A::new(
                    rng.random_range(-10.0..10.0),
                    rng.random_range(-10.0..10.0),
                    rng.random_range(-10.0..10.0),
                );
                let mut v = || {
                    c + Vec3A::new(
                        rng.random_range(-0.5..0.5),
                        rng.random_range(-0.5..0.5),
                        rng.random_range(-0.5..0.5),
                    )
                };
                Triangle {
                    v0: v(),
                    v1: v(),
                    v2: v(),
                }
            })
            .collect()
    }

    /// The tree is a valid binary BVH: every triangle in exactly one leaf, every leaf one
    /// triangle, every node's box the exact union of its children's (leaves: of their
    /// triangle's), children stored as adjacent pairs.
    #[test]
    fn tree_is_a_valid_bvh_over_every_triangle() {
        for (n, seed) in [(1, 1), (2, 2), (7, 3), (1000, 4), (40_000, 5)] {
            let tris = random_tris(n, seed);
            let b = build(&tris);
            assert_eq!(b.nodes.len(), 2 * n - 1);
            let mut seen = vec![false; n];
            let mut stack = vec![0usize];
            while let Some(i) = stack.pop() {
                let node = &b.nodes[i];
                if node.is_leaf() {
                    assert_eq!(node.prim_count, 1);
                    let id = b.primitive_indices[node.first_index as usize] as usize;
                    assert!(!seen[id], "triangle {id} in two leaves");
                    seen[id] = true;
                    let t = &tris[id];
                    assert_eq!(node.aabb().min, t.v0.min(t.v1).min(t.v2));
                    assert_eq!(node.aabb().max, t.v0.max(t.v1).max(t.v2));
                } else {
                    let (l, r) = (node.first_index as usize, node.first_index as usize + 1);
                    let u = b.nodes[l].aabb().union(b.nodes[r].aabb());
                    assert_eq!((u.min, u.max), (node.aabb().min, node.aabb().max));
                    stack.extend([l, r]);
                }
            }
            assert!(seen.iter().all(|&s| s), "a triangle in no leaf");
        }
    }

    /// Triangles all at one point (no centroid extent on any axis) still build.
    #[test]
    fn coincident_triangles_build() {
        let t = Triangle {
            v0: Vec3A::ZERO,
            v1: Vec3A::X,
            v2: Vec3A::Y,
        };
        let b = build(&vec![t; 100]);
        assert_eq!(b.nodes.len(), 199);
    }

    /// The tree does not depend on the thread count (parallel subtrees write fixed ranges).
    #[test]
    fn tree_is_independent_of_threads() {
        let tris = random_tris(3 * PARALLEL_ABOVE, 9);
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let three = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        let a = one.install(|| build(&tris));
        let b = three.install(|| build(&tris));
        assert_eq!(a.primitive_indices, b.primitive_indices);
        for (x, y) in a.nodes.iter().zip(&b.nodes) {
            assert_eq!(
                (x.aabb(), x.prim_count, x.first_index),
                (y.aabb(), y.prim_count, y.first_index)
            );
        }
    }

    /// Well-separated clusters are split between clusters first (the SAH plane, not the
    /// middle of the range): the root's children each hold one cluster.
    #[test]
    fn sah_separates_clusters() {
        let mut tris = random_tris(500, 11);
        for t in tris.iter_mut().skip(100) {
            t.v0 += Vec3A::splat(100.0);
            t.v1 += Vec3A::splat(100.0);
            t.v2 += Vec3A::splat(100.0);
        }
        let b = build(&tris);
        let root = &b.nodes[0];
        let l = b.nodes[root.first_index as usize].aabb();
        let r = b.nodes[root.first_index as usize + 1].aabb();
        let (near, far) = if l.min.x < r.min.x { (l, r) } else { (r, l) };
        assert!(near.max.x < 50.0 && far.min.x > 50.0, "{near:?} {far:?}");
    }
}
