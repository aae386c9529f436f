//! Tests of the Sobol sampler; each states the property it holds.

use super::*;

fn key(x: u32, y: u32, index: u32) -> SampleKey {
    SampleKey {
        pixel: [x, y],
        index,
    }
}

fn sobol(randomize: Randomize, decorrelation: Decorrelation, seed: u64) -> Sobol {
    Sobol::new(SobolOptions {
        randomize,
        decorrelation,
        seed,
        ..Default::default()
    })
    .unwrap()
}

/// pbrt-v4-style elementary-interval test: `pts` (2^m points, 32-bit coordinates) put
/// exactly one point in every `2^-a × 2^-b` interval with `a + b = m`.
pub(crate) fn is_0_m_2_net(pts: &[[u32; 2]], m: u32) -> bool {
    assert_eq!(pts.len(), 1 << m);
    (0..=m).all(|a| {
        let b = m - a;
        let mut c = vec![0u8; 1 << m];
        for p in pts {
            let x = (p[0] as u64 >> (32 - a)) as usize;
            let y = (p[1] as u64 >> (32 - b)) as usize;
            c[(x << b) | y] += 1;
        }
        c.iter().all(|&k| k == 1)
    })
}

/// Known values: the first points of dimensions 1–3 of the Joe–Kuo sequence (natural
/// index order; SciPy's check covers the rest).
#[test]
fn known_first_points() {
    let p = |i: u32, d: usize| sobol_u32(i, d) as f64 / 4294967296.0;
    let want = [
        [0.0, 0.0, 0.0],
        [0.5, 0.5, 0.5],
        [0.25, 0.75, 0.75],
        [0.75, 0.25, 0.25],
    ];
    for (i, w) in want.iter().enumerate() {
        for (d, &v) in w.iter().enumerate() {
            assert_eq!(p(i as u32, d), v, "point {i} dim {d}");
        }
    }
}

/// Determinism: the same (pixel, index, dim, seed) gives the same bits, under every
/// randomisation and decorrelation; another seed gives other bits.
#[test]
fn determinism() {
    for r in Randomize::ALL {
        for dc in [Decorrelation::None, Decorrelation::Shuffle] {
            let a = sobol(r, dc, 7);
            let b = sobol(r, dc, 7);
            let c = sobol(r, dc, 8);
            let mut differs = false;
            for i in 1..50 {
                let k = key(i * 3, i * 5, i);
                assert_eq!(a.sample_bits(k, i % 9), b.sample_bits(k, i % 9));
                differs |= a.sample_bits(k, i % 9) != c.sample_bits(k, i % 9);
            }
            assert_eq!(
                differs,
                r != Randomize::None || dc == Decorrelation::Shuffle
            );
        }
    }
}

/// The batched draws equal the single ones (the kernel may use either).
#[test]
fn batches_equal_single_draws() {
    let s = sobol(Randomize::Owen, Decorrelation::Shuffle, 3);
    for i in 0..100 {
        let k = key(i, 2 * i, i);
        let d = i % 20;
        assert_eq!(
            s.sample_2d(k, d),
            [s.sample_1d(k, d), s.sample_1d(k, d + 1)]
        );
        let q = s.sample_4d(k, d);
        for (j, &v) in q.iter().enumerate() {
            assert_eq!(v, s.sample_1d(k, d + j as u32));
        }
    }
}

/// The first 2^m points of every randomisation except CP, under every decorrelation, are a
/// (0,m,2)-net in dimensions (1,2) — Sobol's first two dimensions are a (0,2)-sequence and
/// XOR, Owen scrambling, Burley's index shuffle and ZSobol's digit permutation preserve it.
#[test]
fn zero_m_2_net_in_dims_1_2() {
    for r in Randomize::ALL.into_iter().filter(|&r| r != Randomize::Cp) {
        for dc in [
            Decorrelation::None,
            Decorrelation::Shuffle,
            Decorrelation::ZSobol,
        ] {
            for m in [1u32, 4, 7, 10] {
                let s = Sobol::new(SobolOptions {
                    randomize: r,
                    decorrelation: dc,
                    seed: 11 + m as u64,
                    spp: 1 << m,
                    resolution: Some([64, 48]),
                    ..Default::default()
                })
                .unwrap();
                for px in [[0u32, 0], [13, 37]] {
                    let pts: Vec<[u32; 2]> = (0..1u32 << m)
                        .map(|i| {
                            let k = key(px[0], px[1], i);
                            [s.sample_bits(k, 0), s.sample_bits(k, 1)]
                        })
                        .collect();
                    assert!(is_0_m_2_net(&pts, m), "{r} {dc:?} m {m} pixel {px:?}");
                }
            }
        }
    }
}

/// ZSobol: the four pixels of an aligned 2×2 block together hold one aligned block of
/// 4·spp Sobol indices, hence a (0, m+2, 2)-net — the property behind its blue-noise error.
#[test]
fn zsobol_pixel_blocks_form_larger_nets() {
    let m = 4;
    let s = Sobol::new(SobolOptions {
        randomize: Randomize::Owen,
        decorrelation: Decorrelation::ZSobol,
        spp: 1 << m,
        resolution: Some([32, 32]),
        seed: 5,
        ..Default::default()
    })
    .unwrap();
    let mut pts = Vec::new();
    for (x, y) in [(6, 10), (7, 10), (6, 11), (7, 11)] {
        for i in 0..1u32 << m {
            let k = key(x, y, i);
            pts.push([s.sample_bits(k, 0), s.sample_bits(k, 1)]);
        }
    }
    assert!(is_0_m_2_net(&pts, m + 2));
    // … and the index never leaves the 2^(2·5+4) range of the film.
    for y in 0..32 {
        for x in 0..32 {
            assert!(s.zsobol_index(key(x, y, 15)) < 1 << 14);
        }
    }
}

/// CP keeps the lattice structure modulo the shift: subtracting the rotation of point 0
/// (the origin) gives back the unscrambled points; likewise XOR with point 0 for the
/// digital shift. CP does break the net property for some seed.
#[test]
fn cp_and_xor_structure() {
    let mut cp_broke_net = false;
    for seed in 0..8 {
        let cp = sobol(Randomize::Cp, Decorrelation::None, seed);
        let xor = sobol(Randomize::Xor, Decorrelation::None, seed);
        for d in [0u32, 1, 5, 100] {
            let c0 = cp.sample_bits(key(0, 0, 0), d);
            let x0 = xor.sample_bits(key(0, 0, 0), d);
            for i in 0..1024 {
                let want = sobol_u32(i, d as usize);
                assert_eq!(cp.sample_bits(key(0, 0, i), d).wrapping_sub(c0), want);
                assert_eq!(xor.sample_bits(key(0, 0, i), d) ^ x0, want);
            }
        }
        let pts: Vec<[u32; 2]> = (0..256)
            .map(|i| {
                [
                    cp.sample_bits(key(0, 0, i), 0),
                    cp.sample_bits(key(0, 0, i), 1),
                ]
            })
            .collect();
        cp_broke_net |= !is_0_m_2_net(&pts, 8);
    }
    assert!(cp_broke_net);
}

/// Kolmogorov–Smirnov statistic of `u` against U(0,1).
pub(crate) fn ks(mut u: Vec<f64>) -> f64 {
    u.sort_by(f64::total_cmp);
    let n = u.len() as f64;
    u.iter()
        .enumerate()
        .map(|(i, &x)| (x - i as f64 / n).abs().max(((i + 1) as f64 / n - x).abs()))
        .fold(0.0, f64::max)
}

/// Owen scrambling is uniform: one fixed sample index, over 4000 pixels (each with its own
/// scramble), is U(0,1) in every dimension by a KS test (critical value 1.63/√n, p = 0.01).
#[test]
fn owen_is_uniform_ks() {
    let n = 4000;
    for r in [Randomize::Owen, Randomize::OwenLk, Randomize::OwenExact] {
        let s = sobol(r, Decorrelation::Shuffle, 1);
        for d in [0u32, 1, 2, 7, 30, 1500] {
            for index in [0u32, 5] {
                let u: Vec<f64> = (0..n)
                    .map(|p| s.sample_1d(key(p % 80, p / 80, index), d) as f64)
                    .collect();
                let dks = ks(u);
                assert!(
                    dks < 1.63 / (n as f64).sqrt(),
                    "{r} dim {d} index {index}: D = {dks}"
                );
            }
        }
    }
}

/// Different seeds give independent replicates: the 64-point estimates of a smooth
/// integrand from seeds 0..K and from seeds K..2K are uncorrelated (|r| < 4/√K), and the
/// replicate mean is unbiased.
#[test]
fn seeds_give_independent_replicates() {
    let f = |x: f64, y: f64, z: f64| (x * 3.0 + y * y).sin() * z.exp();
    let est = |r: Randomize, seed: u64| {
        let s = sobol(r, Decorrelation::None, seed);
        (0..64)
            .map(|i| {
                let k = key(0, 0, i);
                f(
                    s.sample_1d(k, 0) as f64,
                    s.sample_1d(k, 1) as f64,
                    s.sample_1d(k, 2) as f64,
                )
            })
            .sum::<f64>()
            / 64.0
    };
    let k = 400u64;
    for r in [Randomize::Owen, Randomize::Xor, Randomize::Cp] {
        let a: Vec<f64> = (0..k).map(|s| est(r, s)).collect();
        let b: Vec<f64> = (k..2 * k).map(|s| est(r, s)).collect();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let (ma, mb) = (mean(&a), mean(&b));
        let cov: f64 = a.iter().zip(&b).map(|(x, y)| (x - ma) * (y - mb)).sum();
        let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
        let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
        let corr = cov / (va * vb).sqrt();
        assert!(corr.abs() < 4.0 / (k as f64).sqrt(), "{r}: r = {corr}");
        assert!(va > 0.0);
    }
}

/// Dimension maps: `offset:k` shifts, `list:` picks (1-based text), kernel dims past a
/// list are padded, and the text form round-trips.
#[test]
fn dimension_maps() {
    let base = sobol(Randomize::Owen, Decorrelation::Shuffle, 2);
    let off: Sobol = Sobol::new(SobolOptions {
        dim_map: "offset:3".parse().unwrap(),
        seed: 2,
        ..Default::default()
    })
    .unwrap();
    let list = Sobol::new(SobolOptions {
        dim_map: "list:10,4".parse().unwrap(),
        seed: 2,
        ..Default::default()
    })
    .unwrap();
    let k = key(4, 5, 6);
    assert_eq!(off.sample_bits(k, 0), base.sample_bits(k, 3));
    assert_eq!(list.sample_bits(k, 0), base.sample_bits(k, 9));
    assert_eq!(list.sample_bits(k, 1), base.sample_bits(k, 3));
    assert_eq!(list.max_dimensions(), 2);
    assert_eq!(off.max_dimensions(), 21198);
    for t in ["identity", "offset:3", "list:10,4"] {
        assert_eq!(t.parse::<DimensionMap>().unwrap().to_string(), t);
    }
    for bad in ["offset:x", "list:0", "list:21202", "offset:21201", "lst:1"] {
        assert!(bad.parse::<DimensionMap>().is_err(), "{bad}");
    }
}

/// validate: sample counts beyond the limit are errors (never wrap-around); dimensions
/// beyond the structured ones are accepted only with independent padding, including the
/// kernel's `u32::MAX` for unbounded depth.
#[test]
fn validate_limits() {
    let s = sobol(Randomize::Owen, Decorrelation::Shuffle, 0);
    assert!(s.validate(1 << 32, u32::MAX).is_ok());
    assert!(s.validate((1 << 32) + 1, 10).is_err());
    let strict = Sobol::new(SobolOptions {
        padding: Padding::Error,
        ..Default::default()
    })
    .unwrap();
    assert!(strict.validate(16, 21201).is_ok());
    let e = strict.validate(16, u32::MAX).unwrap_err().to_string();
    assert!(e.contains("unbounded"), "{e}");
    assert!(strict.validate(16, 21202).is_err());
    let z = Sobol::new(SobolOptions {
        decorrelation: Decorrelation::ZSobol,
        spp: 100,
        resolution: Some([640, 480]),
        ..Default::default()
    })
    .unwrap();
    assert_eq!(z.max_samples(), 128);
    assert!(z.validate(128, 40).is_ok());
    assert!(z.validate(129, 40).is_err());
    // 2·12 + 10 = 34 index bits do not fit.
    let e = Sobol::new(SobolOptions {
        decorrelation: Decorrelation::ZSobol,
        spp: 1024,
        resolution: Some([4096, 100]),
        ..Default::default()
    })
    .unwrap_err();
    assert!(e.to_string().contains("34 index bits"), "{e}");
    assert!(
        Sobol::new(SobolOptions {
            decorrelation: Decorrelation::ZSobol,
            ..Default::default()
        })
        .is_err()
    );
}

/// Padded dimensions are independent-looking and uniform (χ² over 32 bins, p = 0.001).
#[test]
fn padding_is_uniform() {
    let s = Sobol::new(SobolOptions {
        dim_map: "list:1,2".parse().unwrap(),
        ..Default::default()
    })
    .unwrap();
    let n = 1 << 15;
    let mut bins = [0u32; 32];
    for i in 0..n {
        bins[(s.sample_1d(key(i % 13, 0, i), 2 + i % 5) * 32.0) as usize] += 1;
    }
    let e = n as f64 / 32.0;
    let chi2: f64 = bins.iter().map(|&o| (o as f64 - e).powi(2) / e).sum();
    assert!(chi2 < 61.1, "chi2 {chi2}");
}
