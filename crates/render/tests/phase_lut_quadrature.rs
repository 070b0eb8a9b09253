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
