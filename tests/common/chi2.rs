//! χ² goodness-of-fit test of a direction sampler against its claimed density, in the
//! style of Mitsuba 3's `chi2.py` (`ChiSquareTest` with `SphericalDomain`):
//!
//! * the domain is a spherical cap `cos θ ∈ [z_min, 1]` around `frame.n` (the whole sphere
//!   for `z_min = −1`), binned uniformly in `(cos θ, φ)` — equal solid angle per bin;
//! * the expected count of a bin is `N · ∫ pdf dω` over the bin, integrated numerically
//!   (composite Gauss–Legendre, `dω = d cos θ dφ`); `N` counts every sample drawn,
//!   including those the sampler rejects, so a sampler that loses mass must lose it in its
//!   pdf too;
//! * samples in a bin with expected count 0 (after re-integrating that bin 100× finer, so
//!   that a sliver of support missed by the nodes is not mistaken for none), or outside the
//!   domain, fail the test outright;
//! * bins with expected count < 5 are pooled (in increasing order of expected count) until
//!   the pool reaches 5, as `chi2.py` does;
//! * the statistic is compared against the exact χ² distribution (regularised incomplete
//!   gamma) at significance 0.01 with Šidák's correction `1 − (1 − 0.01)^(1/n_tests)`.

use ptlab::math::{Frame, Vec3};

pub struct Domain {
    pub frame: Frame,
    pub z_min: f64,
}

impl Domain {
    pub fn sphere() -> Domain {
        Domain {
            frame: Frame::from_normal(Vec3::Z),
            z_min: -1.0,
        }
    }
    pub fn cap(axis: Vec3, z_min: f64) -> Domain {
        Domain {
            frame: Frame::from_normal(axis.normalize()),
            z_min,
        }
    }
}

pub struct Chi2Test {
    pub name: String,
    pub domain: Domain,
    pub res_z: usize,
    pub res_phi: usize,
    pub samples: usize,
    /// Number of χ² tests in the whole test binary (Šidák correction).
    pub n_tests: usize,
}

/// 5-point Gauss–Legendre on [−1, 1].
const GL_X: [f64; 5] = [
    -0.906_179_845_938_664,
    -0.538_469_310_105_683,
    0.0,
    0.538_469_310_105_683,
    0.906_179_845_938_664,
];
const GL_W: [f64; 5] = [
    0.236_926_885_056_189,
    0.478_628_670_499_366,
    0.568_888_888_888_889,
    0.478_628_670_499_366,
    0.236_926_885_056_189,
];

impl Chi2Test {
    pub fn new(name: impl Into<String>, domain: Domain, n_tests: usize) -> Chi2Test {
        Chi2Test {
            name: name.into(),
            domain,
            res_z: 20,
            res_phi: 40,
            samples: 1_000_000,
            n_tests,
        }
    }

    fn bin_of(&self, d: Vec3) -> Option<usize> {
        let l = self.domain.frame.to_local(d.normalize());
        let z = l.z as f64;
        if z < self.domain.z_min {
            return None;
        }
        let fz = (z - self.domain.z_min) / (1.0 - self.domain.z_min);
        let iz = ((fz * self.res_z as f64) as usize).min(self.res_z - 1);
        let phi = (l.y as f64).atan2(l.x as f64) + std::f64::consts::PI;
        let fphi = phi / (2.0 * std::f64::consts::PI);
        let ip = ((fphi * self.res_phi as f64) as usize).min(self.res_phi - 1);
        Some(iz * self.res_phi + ip)
    }

    fn dir(&self, z: f64, phi: f64) -> Vec3 {
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = phi - std::f64::consts::PI;
        let l = Vec3::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32);
        self.domain.frame.to_world(l).normalize()
    }

    /// `N · ∫ pdf` over bin `(iz, ip)` with `sub × sub` panels of 5 × 5 Gauss–Legendre nodes.
    fn integrate_bin(&self, iz: usize, ip: usize, sub: usize, pdf: &impl Fn(Vec3) -> f64) -> f64 {
        let dz = (1.0 - self.domain.z_min) / self.res_z as f64;
        let dphi = 2.0 * std::f64::consts::PI / self.res_phi as f64;
        let (hz, hp) = (dz / sub as f64 / 2.0, dphi / sub as f64 / 2.0);
        let mut acc = 0.0;
        for sz in 0..sub {
            for sp in 0..sub {
                let z0 = self.domain.z_min + dz * (iz as f64 + sz as f64 / sub as f64);
                let p0 = dphi * (ip as f64 + sp as f64 / sub as f64);
                for (a, wa) in GL_X.iter().zip(GL_W) {
                    for (b, wb) in GL_X.iter().zip(GL_W) {
                        let v = pdf(self.dir(z0 + hz * (1.0 + a), p0 + hp * (1.0 + b)));
                        acc += wa * wb * hz * hp * if v.is_finite() { v } else { 0.0 };
                    }
                }
            }
        }
        acc * self.samples as f64
    }

    /// Runs the test; `sample` maps a uniform 2D variate to a direction (or rejects it),
    /// `pdf` is the claimed solid-angle density. Returns a description on failure.
    pub fn run(
        &self,
        mut sample: impl FnMut([f32; 2]) -> Option<Vec3>,
        pdf: impl Fn(Vec3) -> f64,
        rng: &mut rand::rngs::SmallRng,
    ) -> Result<f64, String> {
        use rand::RngExt;
        let n_bins = self.res_z * self.res_phi;
        let mut obs = vec![0f64; n_bins];
        let mut outside = 0usize;
        for _ in 0..self.samples {
            if let Some(d) = sample([rng.random::<f32>(), rng.random::<f32>()]) {
                match self.bin_of(d) {
                    Some(b) => obs[b] += 1.0,
                    None => outside += 1,
                }
            }
        }
        if outside > 0 {
            return Err(format!(
                "{}: {outside} samples fell outside the test domain",
                self.name
            ));
        }
        // Expected counts by composite Gauss–Legendre (6 × 6 panels of 5 × 5 nodes per
        // bin); a bin that received samples but integrates to zero (a sliver of the support
        // that the nodes missed) is re-integrated with 64 × 64 panels before it is judged.
        let mut exp = vec![0f64; n_bins];
        for iz in 0..self.res_z {
            for ip in 0..self.res_phi {
                let b = iz * self.res_phi + ip;
                exp[b] = self.integrate_bin(iz, ip, 6, &pdf);
                if exp[b] == 0.0 && obs[b] > 0.0 {
                    exp[b] = self.integrate_bin(iz, ip, 64, &pdf);
                }
            }
        }
        let integral = exp.iter().sum::<f64>() / self.samples as f64;
        if integral > 1.0 + 1e-3 {
            return Err(format!(
                "{}: the pdf integrates to {integral} > 1",
                self.name
            ));
        }
        // Pooling as chi2.py.
        let mut order: Vec<usize> = (0..n_bins).collect();
        order.sort_by(|&a, &b| exp[a].total_cmp(&exp[b]));
        let (mut chsq, mut dof) = (0.0f64, 0i64);
        let (mut pool_obs, mut pool_exp) = (0.0f64, 0.0f64);
        for &i in &order {
            if exp[i] == 0.0 {
                if obs[i] > 0.0 {
                    return Err(format!(
                        "{}: {} samples in bin {i} whose expected count is 0",
                        self.name, obs[i]
                    ));
                }
            } else if exp[i] < 5.0 || (pool_exp > 0.0 && pool_exp < 5.0) {
                pool_obs += obs[i];
                pool_exp += exp[i];
            } else {
                chsq += (obs[i] - exp[i]).powi(2) / exp[i];
                dof += 1;
            }
        }
        if pool_exp > 0.0 {
            chsq += (pool_obs - pool_exp).powi(2) / pool_exp;
            dof += 1;
        }
        dof -= 1;
        if dof < 1 {
            return Err(format!(
                "{}: too few bins with expected count ≥ 5",
                self.name
            ));
        }
        let p = chi2_sf(chsq, dof as f64);
        let alpha = 1.0 - (1.0 - 0.01f64).powf(1.0 / self.n_tests as f64);
        if p < alpha {
            return Err(format!(
                "{}: χ² = {chsq:.1} with {dof} dof, p = {p:.3e} < {alpha:.3e} (pdf integral {integral:.5})",
                self.name
            ));
        }
        Ok(p)
    }
}

/// Survival function of the χ² distribution: `Q(dof/2, x/2)`.
pub fn chi2_sf(x: f64, dof: f64) -> f64 {
    gamma_q(0.5 * dof, 0.5 * x)
}

fn ln_gamma(x: f64) -> f64 {
    // Lanczos (g = 7, n = 9).
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularised upper incomplete gamma `Q(a, x)` (series below `a + 1`, Lentz continued
/// fraction above; Numerical Recipes §6.2).
pub fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let gln = ln_gamma(a);
    if x < a + 1.0 {
        let (mut ap, mut sum) = (a, 1.0 / a);
        let mut del = sum;
        for _ in 0..10_000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        1.0 - sum * (-x + a * x.ln() - gln).exp()
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (-x + a * x.ln() - gln).exp() * h
    }
}
