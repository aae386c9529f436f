//! Building the wide BVH: a binned SAH binary BVH with one triangle per leaf ([`sah`],
//! Wald 2007; for a scene built in one piece followed by obvhs' reinsertion optimisation,
//! Meister & Bittner 2018) collapsed into 8-wide nodes by SAH dynamic programming.
//!
//! The collapse is Ylitie, Karras & Laine 2017 ("Efficient Incoherent Ray Traversal on
//! GPUs Using Compressed Wide BVHs", §3): bottom-up, for every binary node and every
//! `i = 1..=8`, the least SAH cost of its subtree as `i` lanes of a wide node, choosing at
//! each node between a leaf (all its triangles in one run) and a wide node, and how to
//! share lanes between the two children; then top-down the choices are read back. It
//! replaces Embree's greedy collapse (open the largest child box until eight lanes), which
//! took obvhs' leaves as they were and left nodes about half full. Leaves are then chosen
//! by this module's own costs ([`COLLAPSE_COST`], measured on ptlab's kernel) instead of
//! obvhs' SAH leaf collapser. A leaf word holds the leaf's first
//! [`super::triangle::Tri4`] packet and its triangle count (its triangles fill
//! `⌈count / 4⌉` consecutive packets). Inputs over [`CHUNK_TRIS`] are split into parts
//! first, which bounds the build's memory ([`build`]).

use super::node::{LEAF_BIT, MAX_FIRST, MAX_LEAF, Node8, WIDTH, leaf, leaf_range};
use super::sah;
use obvhs::bvh2::{Bvh2, reinsertion::ReinsertionOptimizer};
use obvhs::triangle::Triangle;

/// Most triangles the collapse puts in one leaf: two four-lane packets
/// ([`super::triangle::Tri4`]), what the traversal's prefetch covers. Measured: a cap of 4
/// gave the same trees on cbox and bunny_envmap (the costs below rarely pick more).
pub const MAX_LEAF_TRIS: u32 = 8;

/// Costs of the SAH collapse, relative to one four-lane triangle packet test, per ray
/// reaching a box (the SAH's uniform-ray model: a box is reached in proportion to its
/// surface area).
#[derive(Clone, Copy, Debug)]
pub struct CollapseCost {
    /// Visiting a wide node: its eight-box test, ordering and pushing the hit lanes.
    pub node: f32,
    /// Entering a leaf, before its packets.
    pub leaf: f32,
    /// Testing one four-lane triangle packet.
    pub packet: f32,
}

/// The costs the build uses, chosen by measurement rather than guessed: traversal
/// instructions (callgrind, `closest_avx2` + `occluded_avx2` inclusive, 64×64, 4 spp,
/// independent sampler, depth 8) for node costs 0.25 / 0.5 / 1 / 2 / 3 packets: cbox
/// 38.9 / 38.9 / 42.9 / — / — M, bunny_envmap 18.26 / 18.26 / 18.26 M, against 47.3 M
/// and 19.2 M with the greedy collapse of obvhs' cost-3 leaves (render Ir/sample with
/// cachegrind, cbox: 7477 / 7526 / 7769 / 8716 / 8774 against 7987); a leaf-entry cost
/// of 0.5 made both scenes slightly worse. A node visit costing half a packet test
/// matches the kernel: the eight-box test is a handful of AVX2 instructions on one
/// node's six planes, the packet test a full Möller–Trumbore over four triangles.
pub const COLLAPSE_COST: CollapseCost = CollapseCost {
    node: 0.5,
    leaf: 0.0,
    packet: 1.0,
};

/// The collapsed tree: nodes (root at 0), the leaves their leaf words number (each a run
/// `first .. first + count` of `order`), and `order`: for position `i`, the input index
/// of the triangle there.
pub struct Collapsed {
    pub nodes: Vec<Node8>,
    /// Per leaf, in packet order: its run `(first, count)` of `order`. Leaf `k` starts
    /// at packet `Σ_{j<k} ⌈count_j / 4⌉`, the index its leaf word holds.
    pub leaves: Vec<(u32, u32)>,
    /// Four-lane packets the leaves fill.
    pub packets: u32,
    pub order: Vec<u32>,
    /// Levels of nodes on the longest root-to-leaf path (1 for a root holding leaves only).
    pub depth: u32,
}

/// Largest triangle count built as one binary BVH. Larger inputs are cut into eight parts
/// first (see [`build`]), so the binary build's temporaries — 2n of obvhs' 48-byte
/// `Bvh2Node`s and n 32-byte references, about 130 bytes per triangle, the peak of the
/// whole render on a large mesh — scale with a part, not with the scene (large-mesh in one
/// piece: peak RSS 302 MiB per million triangles, over issue #15's 250; in eight parts 171).
pub const CHUNK_TRIS: usize = 1 << 18;

/// Builds over non-empty `tris`; `Err` names the limit a scene exceeds.
///
/// Up to [`CHUNK_TRIS`] triangles: the binary BVH of `whole_bvh2` collapsed into 8-wide
/// nodes.
/// Beyond: the triangles are split into eight parts by three levels of object-median
/// splits along the longest axis of the centroids' bounds (the top of a median-split
/// BVH, pbrt-v4's `SplitMethod::Middle`/`EqualCounts` family; the parts are disjoint
/// sets of triangles, so the tree stays exact), each part is built recursively, and a
/// root node holds the eight part roots. This bounds the peak memory of the build by a
/// part's binary BVH (issue #15: ≤ 250 MiB per million triangles for the whole render)
/// at the cost of one median-split level at the top of the tree. The split key is the
/// centroid coordinate with the input index as tie-break, a total order, so the parts —
/// and the tree — are a function of the input alone.
pub fn build(tris: &[Triangle]) -> Result<Collapsed, String> {
    build_chunked(tris, CHUNK_TRIS)
}

/// [`build`] with parts of at most `chunk` triangles (tests use small ones).
pub fn build_chunked(tris: &[Triangle], chunk: usize) -> Result<Collapsed, String> {
    if tris.len() > MAX_FIRST as usize + 1 {
        return Err(format!(
            "{} triangles: the wide BVH addresses at most {}",
            tris.len(),
            MAX_FIRST as u64 + 1
        ));
    }
    if tris.len() <= chunk {
        return Ok(collapse(&whole_bvh2(tris), &COLLAPSE_COST));
    }
    let mut ids: Vec<u32> = (0..tris.len() as u32).collect();
    let mut out = Collapsed {
        nodes: Vec::new(),
        leaves: Vec::new(),
        packets: 0,
        order: Vec::with_capacity(tris.len()),
        depth: 0,
    };
    build_split(tris, &mut ids, chunk, &mut out);
    Ok(out)
}

/// The binary BVH of a scene built in one piece (at most [`CHUNK_TRIS`] triangles): the
/// binned SAH build ([`sah::build`]), then obvhs' reinsertion optimisation over every node
/// (Meister & Bittner 2018's reinsertion pass, batch ratio 1: what obvhs'
/// `very_slow_build` runs after its PLOC). Measured against that PLOC `very_slow_build`
/// (without its spatial pre-splits, which put a triangle in several leaves where [`collapse`]
/// gives each one position), `wide` raw single-ray rate on the render's own rays (AVX2,
/// `examples/wide_simd.rs`'s set-up with both trees in one process, 20–30 alternating
/// passes; `docs/accel.md`, stop 31): cbox 1.00 (the same collapsed SAH cost,
/// 2.81 M), bunny_envmap 1.057 (cost 144.82 → 144.09); binned SAH alone: 0.92 / 1.04.
fn whole_bvh2(tris: &[Triangle]) -> Bvh2 {
    let mut b = sah::build(tris);
    ReinsertionOptimizer::default().run(&mut b, 1.0, None);
    b
}

/// The binary BVH of one part of a scene over [`CHUNK_TRIS`] triangles: the binned SAH
/// build alone, which keeps a million triangles under issue #15's 1.5 s of build on 2
/// threads. Against obvhs' PLOC `medium_build`, which the parts took before: large-mesh's
/// collapsed SAH cost (summed over the parts) 1103 → 990, raw rate 1.14–1.17×, peak RSS
/// 209 → 171 MiB per million triangles (the SAH build's temporaries are 32-byte references
/// and 2n binary nodes; PLOC's were twice that).
fn part_bvh2(tris: &[Triangle]) -> Bvh2 {
    sah::build(tris)
}

/// Appends the wide tree over the triangles `ids` (input indices) to `out`; returns its
/// root node's index and its depth in node levels.
fn build_split(
    tris: &[Triangle],
    ids: &mut [u32],
    chunk: usize,
    out: &mut Collapsed,
) -> (u32, u32) {
    if ids.len() <= chunk {
        let part: Vec<Triangle> = ids.iter().map(|&i| tris[i as usize]).collect();
        let c = collapse(&part_bvh2(&part), &COLLAPSE_COST);
        drop(part);
        let (node_off, leaf_off, order_off) =
            (out.nodes.len() as u32, out.packets, out.order.len() as u32);
        out.nodes.extend(c.nodes.iter().map(|n| {
            let mut n = *n;
            for w in &mut n.child {
                *w = if *w & LEAF_BIT != 0 {
                    let (l, count) = leaf_range(*w);
                    if count == 0 {
                        *w
                    } else {
                        leaf(l + leaf_off, count)
                    }
                } else {
                    *w + node_off
                };
            }
            n
        }));
        out.leaves
            .extend(c.leaves.iter().map(|&(f, n)| (f + order_off, n)));
        out.packets += c.packets;
        out.order.extend(c.order.iter().map(|&i| ids[i as usize]));
        out.depth = out.depth.max(c.depth);
        return (node_off, c.depth);
    }
    let root = out.nodes.len() as u32;
    out.nodes.push(Node8::EMPTY);
    let mut parts: Vec<&mut [u32]> = vec![ids];
    for _ in 0..3 {
        parts = parts
            .into_iter()
            .flat_map(|p| {
                let (a, b) = median_split(tris, p);
                [a, b]
            })
            .collect();
    }
    let mut depth = 0;
    for (lane, p) in parts.into_iter().enumerate() {
        let (child, d) = build_split(tris, p, chunk, out);
        depth = depth.max(d + 1);
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        let c = &out.nodes[child as usize];
        for a in 0..3 {
            for k in 0..WIDTH {
                lo[a] = lo[a].min(c.bounds[2 * a][k]);
                hi[a] = hi[a].max(c.bounds[2 * a + 1][k]);
            }
        }
        let r = &mut out.nodes[root as usize];
        r.set_box(lane, lo, hi);
        r.child[lane] = child;
    }
    out.depth = out.depth.max(depth);
    (root, depth)
}

/// Splits `ids` at its median along the longest axis of its centroids' bounds (key:
/// the vertex sum on that axis, then the input index).
fn median_split<'a>(tris: &[Triangle], ids: &'a mut [u32]) -> (&'a mut [u32], &'a mut [u32]) {
    let key = |i: u32, a: usize| {
        let t = &tris[i as usize];
        t.v0[a] + t.v1[a] + t.v2[a]
    };
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for &i in ids.iter() {
        for a in 0..3 {
            let k = key(i, a);
            lo[a] = lo[a].min(k);
            hi[a] = hi[a].max(k);
        }
    }
    let axis = (0..3)
        .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])).then(b.cmp(&a)))
        .unwrap_or(0);
    let mid = ids.len() / 2;
    ids.select_nth_unstable_by(mid, |&x, &y| {
        key(x, axis).total_cmp(&key(y, axis)).then(x.cmp(&y))
    });
    ids.split_at_mut(mid)
}

/// A binary node to turn into a wide node: its index, the parent wide node and lane to
/// link it from (none for the root), and the depth of the wide node.
type Work = (u32, Option<(u32, usize)>, u32);

/// Per binary node, the dynamic programme's table (Ylitie et al. 2017 §3): `cost[i]` is
/// the least SAH cost of the subtree as `i + 1` roots of a wide node; `leaf` whether one
/// root is best as a leaf; `split[j − 2]` the left child's share of `j` roots (`j = 2..=8`)
/// when distributing them; `eff[i − 2]` how many of `i` roots the best choice uses.
#[derive(Clone, Copy)]
struct Dp {
    cost: [f32; WIDTH],
    count: u32,
    leaf: bool,
    split: [u8; WIDTH - 1],
    eff: [u8; WIDTH - 1],
}

/// Fills the table bottom-up (iterative post-order: no recursion on deep trees).
fn solve(b: &Bvh2, c: &CollapseCost) -> Vec<Dp> {
    let mut dp = vec![
        Dp {
            cost: [0.0; WIDTH],
            count: 0,
            leaf: false,
            split: [1; WIDTH - 1],
            eff: [1; WIDTH - 1],
        };
        b.nodes.len()
    ];
    let leaf_cost = |area: f32, count: u32| area * (c.leaf + c.packet * count.div_ceil(4) as f32);
    let mut stack: Vec<(u32, bool)> = vec![(0, false)];
    while let Some((ni, done)) = stack.pop() {
        let n = &b.nodes[ni as usize];
        let area = n.aabb().half_area();
        if n.is_leaf() {
            let d = &mut dp[ni as usize];
            d.count = n.prim_count;
            d.leaf = true;
            d.cost = [leaf_cost(area, n.prim_count); WIDTH];
            continue;
        }
        let (l, r) = (n.first_index as usize, n.first_index as usize + 1);
        if !done {
            stack.push((ni, true));
            stack.push((r as u32, false));
            stack.push((l as u32, false));
            continue;
        }
        let (dl, dr) = (dp[l], dp[r]);
        let mut dist = [f32::INFINITY; WIDTH + 1];
        let mut split = [1u8; WIDTH - 1];
        for j in 2..=WIDTH {
            for k in 1..j {
                let s = dl.cost[k - 1] + dr.cost[j - k - 1];
                if s < dist[j] {
                    dist[j] = s;
                    split[j - 2] = k as u8;
                }
            }
        }
        let count = dl.count + dr.count;
        let internal = area * c.node + dist[WIDTH];
        let as_leaf = if count <= MAX_LEAF_TRIS {
            leaf_cost(area, count)
        } else {
            f32::INFINITY
        };
        let d = &mut dp[ni as usize];
        d.count = count;
        d.split = split;
        d.leaf = as_leaf <= internal;
        d.cost[0] = as_leaf.min(internal);
        for (i, &di) in dist.iter().enumerate().skip(2) {
            if di < d.cost[i - 2] {
                d.cost[i - 1] = di;
                d.eff[i - 2] = i as u8;
            } else {
                d.cost[i - 1] = d.cost[i - 2];
                d.eff[i - 2] = if i == 2 { 1 } else { d.eff[i - 3] };
            }
        }
    }
    dp
}

/// The binary nodes that become the lanes of a wide node made of `n` with `i` roots.
fn roots(b: &Bvh2, dp: &[Dp], n: u32, i: usize, out: &mut [u32; WIDTH], len: &mut usize) {
    let d = &dp[n as usize];
    let e = if i == 1 || b.nodes[n as usize].is_leaf() {
        1
    } else {
        d.eff[i - 2] as usize
    };
    if e == 1 {
        out[*len] = n;
        *len += 1;
        return;
    }
    let k = d.split[e - 2] as usize;
    let f = b.nodes[n as usize].first_index;
    roots(b, dp, f, k, out, len);
    roots(b, dp, f + 1, e - k, out, len);
}

/// Collapses a binary tree (root at 0) into 8-wide nodes by SAH dynamic programming (see
/// the module doc), iteratively (no recursion over the tree's depth, so a degenerate deep
/// tree cannot overflow the thread stack). Leaves hold at most [`MAX_LEAF_TRIS`]
/// triangles, or one binary leaf when obvhs made a larger one. Deterministic: the table
/// is filled in a fixed order with strict comparisons (ties keep the earlier choice).
pub fn collapse(b: &Bvh2, c: &CollapseCost) -> Collapsed {
    let dp = solve(b, c);
    let mut nodes: Vec<Node8> = Vec::with_capacity(b.nodes.len() / 4 + 1);
    let mut work: Vec<Work> = vec![(0, None, 1)];
    let mut leaves: Vec<(u32, u32)> = Vec::new();
    let mut order: Vec<u32> = Vec::with_capacity(b.primitive_indices.len());
    let mut packets = 0u32;
    let mut depth = 0;
    let mut gather: Vec<u32> = Vec::new();
    while let Some((bi, parent, level)) = work.pop() {
        let wi = nodes.len() as u32;
        nodes.push(Node8::EMPTY);
        if let Some((p, lane)) = parent {
            nodes[p as usize].child[lane] = wi;
        }
        depth = depth.max(level);
        let mut kids = [0u32; WIDTH];
        let mut n = 0;
        if dp[bi as usize].leaf {
            kids[0] = bi;
            n = 1;
        } else {
            let d = &dp[bi as usize];
            let k = d.split[WIDTH - 2] as usize;
            let f = b.nodes[bi as usize].first_index;
            roots(b, &dp, f, k, &mut kids, &mut n);
            roots(b, &dp, f + 1, WIDTH - k, &mut kids, &mut n);
        }
        for (lane, &ci) in kids[..n].iter().enumerate() {
            let node = &b.nodes[ci as usize];
            let bb = node.aabb();
            nodes[wi as usize].set_box(lane, bb.min.into(), bb.max.into());
            let d = &dp[ci as usize];
            if d.leaf {
                assert!(
                    d.count <= MAX_LEAF,
                    "leaf of {} triangles (at most {MAX_LEAF})",
                    d.count
                );
                let first = order.len() as u32;
                gather.clear();
                gather.push(ci);
                while let Some(g) = gather.pop() {
                    let gn = &b.nodes[g as usize];
                    if gn.is_leaf() {
                        let s = gn.first_index as usize;
                        order
                            .extend_from_slice(&b.primitive_indices[s..s + gn.prim_count as usize]);
                    } else {
                        gather.push(gn.first_index + 1);
                        gather.push(gn.first_index);
                    }
                }
                nodes[wi as usize].child[lane] = leaf(packets, d.count);
                leaves.push((first, d.count));
                packets += d.count.div_ceil(4);
            } else {
                work.push((ci, Some((wi, lane)), level + 1));
            }
        }
    }
    Collapsed {
        nodes,
        leaves,
        packets,
        order,
        depth,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng, rngs::SmallRng};

    fn soup(n: usize) -> Vec<Triangle> {
        let mut rng = SmallRng::seed_from_u64(23);
        (0..n)
            .map(|_| {
                let c = [0; 3].map(|_| rng.random_range(0.0f32..1.0));
                let mut v = || {
                    glam::Vec3A::from([0, 1, 2].map(|a| c[a] + rng.random_range(-0.02f32..0.02)))
                };
                Triangle {
                    v0: v(),
                    v1: v(),
                    v2: v(),
                }
            })
            .collect()
    }

    /// Walks the tree from the root: every lane box contains what it points at (a child
    /// node's lane boxes, a leaf's triangles), every triangle is in exactly one leaf, the
    /// leaf words number the packets in order, and `depth` is the longest path.
    fn check(tris: &[Triangle], c: &Collapsed) {
        let mut seen = vec![0u32; tris.len()];
        let mut leaf_at = std::collections::HashMap::new();
        let mut p = 0;
        for &(first, count) in &c.leaves {
            leaf_at.insert(p, (first, count));
            p += count.div_ceil(4);
        }
        assert_eq!(p, c.packets);
        let inside = |n: &Node8, lane: usize, q: [f32; 3]| {
            (0..3).all(|a| n.bounds[2 * a][lane] <= q[a] && q[a] <= n.bounds[2 * a + 1][lane])
        };
        let mut stack = vec![(0u32, 1u32)];
        let mut depth = 0;
        while let Some((ni, level)) = stack.pop() {
            depth = depth.max(level);
            let n = &c.nodes[ni as usize];
            for lane in 0..WIDTH {
                let w = n.child[lane];
                if w & LEAF_BIT == 0 {
                    let k = &c.nodes[w as usize];
                    for kl in (0..WIDTH).filter(|&kl| k.bounds[0][kl] <= k.bounds[1][kl]) {
                        for corner in [0, 1] {
                            let q = [0, 1, 2].map(|a| k.bounds[2 * a + corner][kl]);
                            assert!(inside(n, lane, q), "node {ni} lane {lane}");
                        }
                    }
                    stack.push((w, level + 1));
                } else if leaf_range(w).1 > 0 {
                    let (packet, count) = leaf_range(w);
                    let (first, n_tris) = leaf_at[&packet];
                    assert_eq!(count, n_tris);
                    for &i in &c.order[first as usize..(first + count) as usize] {
                        seen[i as usize] += 1;
                        let t = &tris[i as usize];
                        for v in [t.v0, t.v1, t.v2] {
                            assert!(inside(n, lane, v.into()), "triangle {i} outside its leaf");
                        }
                    }
                }
            }
        }
        assert!(
            seen.iter().all(|&k| k == 1),
            "a triangle missing or repeated"
        );
        assert_eq!(depth, c.depth);
    }

    /// The split build (parts of 40 triangles over 3 000: two levels of eight-way
    /// median splits above the parts' own trees) and the direct one are both well-formed
    /// trees over every triangle once; the split one adds its levels on top.
    #[test]
    fn split_build_is_a_well_formed_tree_over_every_triangle() {
        let tris = soup(3000);
        let direct = build_chunked(&tris, tris.len()).unwrap();
        check(&tris, &direct);
        let split = build_chunked(&tris, 40).unwrap();
        check(&tris, &split);
        assert!(split.depth >= 3, "{} levels", split.depth);
        assert!(
            split.nodes[0].child.iter().all(|&w| w & LEAF_BIT == 0),
            "the root holds the eight parts"
        );
    }

    /// The tree the collapse emits costs what the dynamic programme says is the least
    /// cost of the binary root as one wide node (the read-back follows the table's
    /// choices), no leaf exceeds [`MAX_LEAF_TRIS`], and nodes average over five of their
    /// eight lanes (the greedy collapse this replaced used about four).
    #[test]
    fn collapse_emits_the_tree_the_table_prices() {
        let tris = soup(3000);
        let b = whole_bvh2(&tris);
        let c = COLLAPSE_COST;
        let dp = solve(&b, &c);
        let w = collapse(&b, &c);
        check(&tris, &w);
        let area = |n: &Node8, lane: usize| {
            let e = [0, 1, 2].map(|a| n.bounds[2 * a + 1][lane] - n.bounds[2 * a][lane]);
            e[0] * e[1] + e[1] * e[2] + e[2] * e[0]
        };
        let mut cost = b.nodes[0].aabb().half_area() as f64 * c.node as f64;
        let mut lanes = 0;
        for n in &w.nodes {
            for lane in (0..WIDTH).filter(|&k| n.bounds[0][k] <= n.bounds[1][k]) {
                lanes += 1;
                let a = area(n, lane) as f64;
                let word = n.child[lane];
                cost += if word & LEAF_BIT == 0 {
                    a * c.node as f64
                } else {
                    let count = leaf_range(word).1;
                    assert!((1..=MAX_LEAF_TRIS).contains(&count), "leaf of {count}");
                    a * (c.leaf + c.packet * count.div_ceil(4) as f32) as f64
                };
            }
        }
        let want = dp[0].cost[0] as f64;
        assert!(
            (cost - want).abs() <= 1e-4 * want,
            "emitted tree costs {cost}, table {want}"
        );
        assert!(
            lanes as f64 / w.nodes.len() as f64 > 5.0,
            "{lanes} lanes over {} nodes",
            w.nodes.len()
        );
    }
}
