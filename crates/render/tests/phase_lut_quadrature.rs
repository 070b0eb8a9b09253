//! The phase LUT's quadrature (CPU twin, so no GPU needed) against brute-force Monte Carlo of
//! its definition, in f64.

use mrpnn_render::features::phase_lut::{PhaseLutParams, phase_lut_nodes, phase_lut_texel};
use mrpnn_render::sizes;

fn hg_pi(c: f64, g: f64) -> f64 {
    (1.0 - g * g) / (4.0 * (1.0 + g * g - 2.0 * g * c).powf(1.5))
}

/// Mean and standard error of hg_pi(cos(e_x, p)) for p uniform in the ball of texel (i, j).
fn monte_carlo(i: u32, j: u32, g: f64, samples: u32, seed: u64) -> (f64, f64) {
    let n = sizes::PHASE_LUT_RESOLUTION as f64;
    let c = (i as f64 + 0.5) / n * 2.0 - 1.0;
    let a = (j as f64 + 0.5) / n * sizes::PHASE_LUT_MAX_HALF_ANGLE as f64;
    let r = a.tan();
    let centre = [c, (1.0 - c * c).sqrt(), 0.0];
    let mut rng = mrpnn_testkit::Lcg(seed);
    let mut uniform = || rng.uniform_f64();
    let (mut sum, mut sum2) = (0.0, 0.0);
    for _ in 0..samples {
        // Uniform in the ball by rejection from its bounding cube.
        let q = loop {
            let q = [
                2.0 * uniform() - 1.0,
                2.0 * uniform() - 1.0,
                2.0 * uniform() - 1.0,
            ];
            if q[0] * q[0] + q[1] * q[1] + q[2] * q[2] <= 1.0 {
                break q;
            }
        };
        let p = [
            centre[0] + r * q[0],
            centre[1] + r * q[1],
            centre[2] + r * q[2],
        ];
        let len = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        let v = hg_pi(p[0] / len, g);
        sum += v;
        sum2 += v * v;
    }
    let mean = sum / samples as f64;
    let var = (sum2 / samples as f64 - mean * mean).max(0.0);
    (mean, (var / samples as f64).sqrt())
}

/// Texel (i, j) by brute force in f64: the mean of hg_pi over the ball's directions d,
/// weighted by the ball's volume along each, `(s1^3 - s0^3) / 3`, on a fine grid in the angle
/// theta to e_x (nodes gathered at the phase peak) and the azimuth about e_x.
fn brute_force(i: u32, j: u32, g: f64) -> f64 {
    let n = sizes::PHASE_LUT_RESOLUTION as f64;
    let c = (i as f32 + 0.5) / n as f32 * 2.0 - 1.0;
    let a = (j as f32 + 0.5) / n as f32 * sizes::PHASE_LUT_MAX_HALF_ANGLE;
    let (c, r) = (c as f64, (a as f64).tan());
    let s = (1.0 - c * c).max(0.0).sqrt();
    let pi = std::f64::consts::PI;
    let nodes = mrpnn_render::features::phase_series::gauss_legendre_f64(1500);
    // theta = w tan(t atan(pi / w)): nodes dense where hg_pi peaks.
    let w = (1.0 - g.abs()).max(1e-3);
    let top = (pi / w).atan();
    let (mut num, mut den) = (0.0, 0.0);
    for [x, wx] in &nodes {
        let t = x * top;
        let theta = w * t.tan();
        let dtheta = wx * top * w * (1.0 + t.tan().powi(2));
        let hg = (1.0 - g * g) / (4.0 * (1.0 + g * g - 2.0 * g * theta.cos()).powf(1.5));
        let mut ring = 0.0;
        for [y, wy] in &nodes {
            let phi = pi * y;
            let cos_psi = c * theta.cos() + s * theta.sin() * phi.cos();
            let disc = r * r - (1.0 - cos_psi * cos_psi);
            if disc <= 0.0 {
                continue;
            }
            let s1 = cos_psi + disc.sqrt();
            let s0 = (cos_psi - disc.sqrt()).max(0.0);
            if s1 > 0.0 {
                ring += wy * pi * (s1.powi(3) - s0.powi(3)) / 3.0;
            }
        }
        num += hg * ring * theta.sin() * dtheta;
        den += ring * theta.sin() * dtheta;
    }
    num / den
}

#[test]
fn phase_lut_agrees_with_monte_carlo() {
    let nodes = phase_lut_nodes();
    // (cosine texel, half-angle texel, g): tiny and large balls, on and off the peak,
    // forward, backward and near-isotropic phase.
    let cases = [
        (511, 0, 0.857),
        (500, 3, 0.857),
        (460, 40, 0.857),
        (256, 256, 0.857),
        (100, 500, 0.857),
        (505, 100, 0.99),
        (511, 8, 0.99),
        (300, 20, -0.6),
        (5, 60, -0.95),
        (200, 300, 0.3),
        (400, 150, 0.005),
    ];
    for (i, j, g) in cases {
        let p = PhaseLutParams::new(g as f32);
        let lut = phase_lut_texel(&p, &nodes, i, j) as f64;
        let (mc, se) = monte_carlo(i, j, g, 400_000, 17 + i as u64 * 1000 + j as u64);
        // 4.5 standard errors (a false alarm about once in 150,000 cases) plus the f32 rounding
        // of a sum of about 800 terms.
        let tol = 4.5 * se + 2e-4 * mc.abs();
        eprintln!("texel ({i}, {j}) g {g}: quadrature {lut:.6}, Monte Carlo {mc:.6} +- {se:.1e}");
        assert!(
            (lut - mc).abs() <= tol,
            "texel ({i}, {j}) g {g}: {lut} vs {mc} +- {se}"
        );
    }
}

/// The Legendre series (what a g change runs on the CPU) against the definition: Monte Carlo on
/// the small balls of `phase_lut_agrees_with_monte_carlo`, a brute-force f64 integral on big
/// ones (where the phase peak is rare in the ball and Monte Carlo's error estimate is
/// unreliable), among them balls that hold the origin (half-angles above 45 degrees) at high
/// g; and against the quadrature (the GPU pass's twin) over a grid of texels. The quadrature errs by up to about 1e-3 where its nodes serve
/// (texel (511, 272) at g 0.857: 20M Monte Carlo samples put it 3.4 standard errors off,
/// -9.5e-4 relative, and the series 0.3 off) and by up to 5% on back-lit balls that hold the
/// origin at g 0.95 (texel (0, 391): quadrature 0.0037943, series 0.0039924, Monte Carlo
/// 0.0039912 +- 2e-6), so the grid's bound is 2e-3 and covers g up to 0.857.
#[test]
fn the_series_lut_is_the_definition() {
    use mrpnn_render::features::phase_series;
    let n = sizes::PHASE_LUT_RESOLUTION;
    let started = std::time::Instant::now();
    // Small balls: Monte Carlo, as the quadrature's test (4.5 standard errors).
    for (i, j, g) in [
        (511u32, 0u32, 0.857f64),
        (500, 3, 0.857),
        (460, 40, 0.857),
        (256, 256, 0.857),
        (300, 20, -0.6),
        (5, 60, -0.95),
        (200, 300, 0.3),
        (400, 150, 0.005),
    ] {
        let s = phase_series::phase_lut(g as f32).unwrap()[(i + n * j) as usize] as f64;
        let (mc, se) = monte_carlo(i, j, g, 400_000, 91 + i as u64 * 1000 + j as u64);
        eprintln!("texel ({i}, {j}) g {g}: series {s:.6}, Monte Carlo {mc:.6} +- {se:.1e}");
        assert!(
            (s - mc).abs() <= 4.5 * se + 1e-6 * mc,
            "texel ({i}, {j}) g {g}: {s} vs {mc}"
        );
    }
    // Big balls, where a rare phase peak makes Monte Carlo's error estimate unreliable: the
    // brute-force integral, to 1e-4.
    for (i, j, g) in [
        (511u32, 272u32, 0.857f64),
        (100, 500, 0.857),
        (0, 391, 0.95),
        (100, 391, 0.95),
        (0, 420, 0.95),
    ] {
        let s = phase_series::phase_lut(g as f32).unwrap()[(i + n * j) as usize] as f64;
        let b = brute_force(i, j, g);
        eprintln!("texel ({i}, {j}) g {g}: series {s:.7}, brute force {b:.7}");
        assert!(
            (s - b).abs() <= 1e-4 * b.abs(),
            "texel ({i}, {j}) g {g}: {s} vs {b}"
        );
    }
    let nodes = phase_lut_nodes();
    for g in [0.0f32, 0.3, -0.6, 0.857] {
        let series = phase_series::phase_lut(g).expect("within the table's orders");
        let p = PhaseLutParams::new(g);
        let mut worst = (0f64, 0, 0);
        for j in (0..n).step_by(17).chain([0, 1, n - 1]) {
            for i in (0..n).step_by(23).chain([0, n - 1, n - 2]) {
                let q = phase_lut_texel(&p, &nodes, i, j) as f64;
                let s = series[(i + n * j) as usize] as f64;
                let rel = (s - q).abs() / q.abs().max(1e-6);
                if rel > worst.0 {
                    worst = (rel, i, j);
                }
            }
        }
        eprintln!(
            "g {g}: series against quadrature, worst relative {:.2e} at texel ({}, {})",
            worst.0, worst.1, worst.2
        );
        assert!(worst.0 < 2e-3, "g {g}: {worst:?}");
    }
    eprintln!(
        "the series LUTs (and the table) in {:.2} s",
        started.elapsed().as_secs_f64()
    );
}
