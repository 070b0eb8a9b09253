//! The phase LUT of algorithm.md section 2 by its Legendre series, on the CPU in f64: what a g
//! slider waits for, in tens of milliseconds where the quadrature pass (`phase_lut.rs`) takes
//! seconds on lavapipe.
//!
//! A texel is the mean of `hg_pi(e_x . p / |p|, g)` over p uniform in a ball (centre the unit
//! vector at cosine c to e_x, radius tan a). With `hg_pi(mu, g) = 1/4 sum_l (2l + 1) g^l
//! P_l(mu)` and the ball's directions symmetric about its centre, the addition theorem gives
//! each Legendre polynomial's mean over the ball as `P_l(c) lambda_l(a)`, where
//! `lambda_l(a)` is the mean of `P_l(cos psi)` over the ball (psi the angle of p to the centre)
//! and does not depend on c or g. So the LUT is `1/4 sum_l (2l + 1) g^l P_l(c_i) lambda_l(a_j)`:
//! a table of `lambda_l`, computed once per process up to the orders asked for so far (a power
//! of two: 256 for g 0.857, about 0.1 s), and per g one matrix product. The series is cut where
//! its tail is below [`RELATIVE_TAIL`] of the LUT's smallest value; a g that needs more orders
//! than [`MAX_ORDER`] (|g| above about 0.98) is the quadrature pass's.

use crate::sizes;
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// Legendre orders the table holds.
pub const MAX_ORDER: usize = 1024;

/// The series is cut where the tail's bound is below this fraction of the LUT's smallest
/// value (that of the back-scattering texels, `hg_pi(-1, |g|)`).
pub const RELATIVE_TAIL: f64 = 1e-7;

/// `lambda_l(a_j)` (row j, order l) and `P_l(c_i)` (row i, order l), orders `0..orders`.
struct Tables {
    orders: usize,
    lambda: Vec<f64>,
    legendre: Vec<f64>,
}

/// The largest tables made so far.
static TABLES: Mutex<Option<Arc<Tables>>> = Mutex::new(None);

/// Gauss-Legendre rules by node count (their Newton iterations cost n^2 each; the radii share
/// counts rounded up to [`NODE_STEP`]).
static RULES: Mutex<Option<HashMap<usize, Rule>>> = Mutex::new(None);

/// Nodes and weights on [0, 1].
type Rule = Arc<Vec<[f64; 2]>>;

const NODE_STEP: usize = 16;

/// Gauss-Legendre nodes and weights on [0, 1] (weights sum to 1).
pub fn gauss_legendre_f64(n: usize) -> Vec<[f64; 2]> {
    (0..n)
        .map(|i| {
            // Newton iteration on P_n from the Chebyshev-like initial guess.
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0f64, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-15 {
                    break;
                }
            }
            let w = 2.0 / ((1.0 - x * x) * dp * dp);
            [0.5 * (x + 1.0), 0.5 * w]
        })
        .collect()
}

/// The Gauss-Legendre rule of at least `n` nodes (a multiple of [`NODE_STEP`]), shared.
fn rule(n: usize) -> Rule {
    let n = n.div_ceil(NODE_STEP) * NODE_STEP;
    let cached = RULES
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .get_or_insert_with(HashMap::new)
        .get(&n)
        .cloned();
    cached.unwrap_or_else(|| {
        let r = Arc::new(gauss_legendre_f64(n));
        let mut rules = RULES.lock().unwrap_or_else(|e| e.into_inner());
        rules.get_or_insert_with(HashMap::new).insert(n, r.clone());
        r
    })
}

/// Adds `weight * P_l(mu)` for l in `0..out.len()` (at least 2) to `out`.
fn add_legendre(out: &mut [f64], mu: f64, weight: f64) {
    let (mut p0, mut p1) = (1.0, mu);
    out[0] += weight;
    out[1] += weight * mu;
    for l in 1..out.len() - 1 {
        let p2 = ((2 * l + 1) as f64 * mu * p1 - l as f64 * p0) / (l + 1) as f64;
        out[l + 1] += weight * p2;
        p0 = p1;
        p1 = p2;
    }
}

/// `lambda_l` of the ball of radius `r` about a unit vector, orders `0..orders`: the volume
/// mean of `P_l(cos psi)`. The volume along a direction at psi is `(s1^3 - s0^3) / 3` for the
/// distances s0, s1 where the ray enters and leaves the ball (s0 = 0 when it holds the origin).
/// The node counts grow with the orders (P_l oscillates l times over [0, pi]).
fn lambda(r: f64, orders: usize) -> Vec<f64> {
    let mut sums = vec![0.0; orders];
    if r < 1.0 {
        // sin psi = r sin t: t in [0, pi/2] takes away the square-root edge at psi_max.
        let n = (orders as f64 * r.asin()) as usize + 48;
        for &[x, w] in rule(n).iter() {
            let t = 0.5 * std::f64::consts::PI * x;
            let sin_psi = r * t.sin();
            let cos_psi = (1.0 - sin_psi * sin_psi).sqrt();
            let sq = r * t.cos();
            let (s1, s0) = (cos_psi + sq, cos_psi - sq);
            let volume = (s1 * s1 * s1 - s0 * s0 * s0) / 3.0;
            let dpsi_dt = r * t.cos() / cos_psi;
            add_legendre(&mut sums, cos_psi, w * volume * sin_psi * dpsi_dt);
        }
    } else {
        // Every direction meets the ball: mu = cos psi in [-1, 1], smooth.
        let n = orders / 2 + 64;
        for &[x, w] in rule(n).iter() {
            let mu = 2.0 * x - 1.0;
            let s1 = mu + (r * r - 1.0 + mu * mu).sqrt();
            add_legendre(&mut sums, mu, w * s1 * s1 * s1 / 3.0);
        }
    }
    let total = sums[0];
    sums.iter().map(|s| s / total).collect()
}

/// Tables holding at least `orders` orders (at most `MAX_ORDER + 1`): the last ones if they
/// do, else new ones of the next power of two (at least 64).
fn tables(orders: usize) -> Arc<Tables> {
    let mut cache = TABLES.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(t) = cache.as_ref()
        && t.orders >= orders
    {
        return t.clone();
    }
    let t = Arc::new(build_tables(
        orders.max(64).next_power_of_two().min(MAX_ORDER + 1),
    ));
    *cache = Some(t.clone());
    t
}

fn build_tables(orders: usize) -> Tables {
    let n = sizes::PHASE_LUT_RESOLUTION as usize;
    // Half-angle row j as the quadrature pass places it (in f32).
    let radii: Vec<f64> = (0..n)
        .map(|j| {
            let a = (j as f32 + 0.5) / n as f32 * sizes::PHASE_LUT_MAX_HALF_ANGLE;
            (a as f64).tan()
        })
        .collect();
    let mut lambda_rows = vec![0.0; n * orders];
    let half = n.div_ceil(2);
    crate::platform::for_each_chunk(&mut lambda_rows, half * orders, |i, rows| {
        for (row, r) in rows.chunks_mut(orders).zip(&radii[i * half..]) {
            row.copy_from_slice(&lambda(*r, orders));
        }
    });
    let mut legendre = vec![0.0; n * orders];
    for (i, row) in legendre.chunks_mut(orders).enumerate() {
        let c = (i as f32 + 0.5) / n as f32 * 2.0 - 1.0;
        add_legendre(row, c as f64, 1.0);
    }
    Tables {
        orders,
        lambda: lambda_rows,
        legendre,
    }
}

/// Orders the series needs at asymmetry `g` (see [`RELATIVE_TAIL`]); `None` beyond
/// [`MAX_ORDER`].
pub fn orders_needed(g: f32) -> Option<usize> {
    let x = (g as f64).abs();
    if x == 0.0 {
        return Some(1);
    }
    let smallest = (1.0 - x * x) / (4.0 * (1.0 + x).powi(3));
    // 1/4 sum_{l > L} (2l + 1) x^l = x^(L+1) ((2L + 3) - (2L + 1) x) / (4 (1 - x)^2).
    let mut power = x;
    for l in 0..=MAX_ORDER {
        let tail =
            power * ((2 * l + 3) as f64 - (2 * l + 1) as f64 * x) / (4.0 * (1.0 - x).powi(2));
        if tail <= RELATIVE_TAIL * smallest {
            return Some(l + 1);
        }
        power *= x;
    }
    None
}

/// The LUT at `g` (texel `i + 512 * j`, as the quadrature pass writes it), or `None` where
/// the series would need more than [`MAX_ORDER`] orders.
pub fn phase_lut(g: f32) -> Option<Vec<f32>> {
    let orders = orders_needed(g)?;
    Some(lut_from(&tables(orders), g, orders))
}

/// The LUT at `g` from the first `orders` orders of `t`.
fn lut_from(t: &Tables, g: f32, orders: usize) -> Vec<f32> {
    let stride = t.orders;
    let n = sizes::PHASE_LUT_RESOLUTION as usize;
    let mut coefficient = vec![0.0f64; orders];
    let mut power = 1.0;
    for (l, c) in coefficient.iter_mut().enumerate() {
        *c = 0.25 * (2 * l + 1) as f64 * power;
        power *= g as f64;
    }
    let mut out = vec![0f32; n * n];
    let half = n.div_ceil(2);
    crate::platform::for_each_chunk(&mut out, half * n, |i, rows| {
        let j0 = i * half;
        for (dj, row) in rows.chunks_mut(n).enumerate() {
            let lambda = &t.lambda[(j0 + dj) * stride..][..orders];
            let weighted: Vec<f64> = lambda
                .iter()
                .zip(&coefficient)
                .map(|(a, b)| a * b)
                .collect();
            for (i, texel) in row.iter_mut().enumerate() {
                let p = &t.legendre[i * stride..][..orders];
                *texel = p.iter().zip(&weighted).map(|(a, b)| a * b).sum::<f64>() as f32;
            }
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// lambda_0 is 1; a tiny ball keeps every order near 1 (its directions all near the
    /// centre); a ball that holds the origin averages the higher orders away.
    #[test]
    fn lambda_behaves_at_its_ends() {
        let small = lambda(1e-4, MAX_ORDER + 1);
        assert!((small[0] - 1.0).abs() < 1e-12);
        assert!(small[100] > 0.99, "{}", small[100]);
        let big = lambda(1.7, MAX_ORDER + 1);
        assert!(big[1] > 0.0 && big[1] < 1.0, "{}", big[1]);
        assert!(big[200].abs() < 1e-6, "{}", big[200]);
    }

    /// Tables of fewer orders (the first g's) integrate with fewer nodes: the LUT they give
    /// must be the full tables' to the series' own tolerance.
    #[test]
    fn smaller_tables_give_the_full_tables_lut() {
        let g = 0.857;
        let orders = orders_needed(g).unwrap();
        let (small, full) = (
            build_tables(orders.next_power_of_two()),
            build_tables(MAX_ORDER + 1),
        );
        assert!(small.orders < full.orders);
        let (a, b) = (lut_from(&small, g, orders), lut_from(&full, g, orders));
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| ((x - y) / y).abs())
            .fold(0.0f32, f32::max);
        eprintln!(
            "{orders} orders from tables of {} against {}: worst relative {worst:e}",
            small.orders, full.orders
        );
        assert!(worst < 1e-5, "{worst}");
    }

    #[test]
    fn orders_grow_with_g_and_stop_where_the_table_does() {
        assert_eq!(orders_needed(0.0), Some(1));
        let (a, b) = (orders_needed(0.5).unwrap(), orders_needed(0.9).unwrap());
        assert!(a < b && b < MAX_ORDER, "{a} {b}");
        assert_eq!(orders_needed(-0.9), orders_needed(0.9));
        assert!(orders_needed(0.999).is_none());
    }
}
