//! Plain-Rust twins of the shared WGSL helpers (`shaders/shared/common.wgsl`), written to mirror the
//! WGSL operation by operation in f32; each pass's own twin (beside its host code) builds on them, and
//! tests compare GPU output against the twins to a few ulps.

use mrpnn_volume::DenseGrid;

/// pi times the normalized Henyey-Greenstein phase (algorithm.md section 1); `common.wgsl` `hg_pi`.
pub fn hg_pi(c: f32, g: f32) -> f32 {
    let d = (1.0f32 + g * g - 2.0 * g * c).max(1e-12);
    (1.0 - g * g) / (4.0 * d * d.sqrt())
}

pub(crate) fn lerp(a: f32, b: f32, w: f32) -> f32 {
    a + w * (b - a)
}

pub(crate) fn trilinear(q: [f32; 3], fetch: impl Fn(i32, i32, i32) -> f32) -> f32 {
    let f = q.map(|v| v - 0.5);
    let fl = f.map(f32::floor);
    let w = [f[0] - fl[0], f[1] - fl[1], f[2] - fl[2]];
    let i = fl.map(|v| v as i32);
    let c = |dx, dy, dz| fetch(i[0] + dx, i[1] + dy, i[2] + dz);
    let x00 = lerp(c(0, 0, 0), c(1, 0, 0), w[0]);
    let x10 = lerp(c(0, 1, 0), c(1, 1, 0), w[0]);
    let x01 = lerp(c(0, 0, 1), c(1, 0, 1), w[0]);
    let x11 = lerp(c(0, 1, 1), c(1, 1, 1), w[0]);
    lerp(lerp(x00, x10, w[1]), lerp(x01, x11, w[1]), w[2])
}

/// Trilinear sample of a cubic x-fastest level of side `res` at texel coordinates `q`, zero
/// outside; `common.wgsl` `trilinear_zero`.
pub fn trilinear_zero(data: &[f32], res: usize, q: [f32; 3]) -> f32 {
    let r = res as i32;
    trilinear(q, |x, y, z| {
        if x < 0 || y < 0 || z < 0 || x >= r || y >= r || z >= r {
            0.0
        } else {
            data[x as usize + res * (y as usize + res * z as usize)]
        }
    })
}

/// Trilinear sample of a grid at texel coordinates `q`, clamped to the edge;
/// `common.wgsl` `trilinear_clamp`.
pub fn trilinear_clamp(grid: &DenseGrid, q: [f32; 3]) -> f32 {
    let d = grid.dims().map(|v| v as i32);
    trilinear(q, |x, y, z| {
        grid.get(
            x.clamp(0, d[0] - 1) as usize,
            y.clamp(0, d[1] - 1) as usize,
            z.clamp(0, d[2] - 1) as usize,
        )
    })
}

/// Distance from `x` inside the unit cube to its exit along `d`; `common.wgsl`.
pub fn cube_exit_distance(x: [f32; 3], d: [f32; 3]) -> f32 {
    let mut s = 1e30f32;
    for a in 0..3 {
        if d[a] > 0.0 {
            s = s.min((0.5 - x[a]) / d[a]);
        } else if d[a] < 0.0 {
            s = s.min((-0.5 - x[a]) / d[a]);
        }
    }
    s.max(0.0)
}

/// `common.wgsl` `sin_accurate`: the same polynomial for small |x|.
pub fn sin_accurate(x: f32) -> f32 {
    if x.abs() < 0.5 {
        let x2 = x * x;
        return x * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0))));
    }
    x.sin()
}

/// `common.wgsl` `atan_small`.
fn atan_small(t: f32) -> f32 {
    let t2 = t * t;
    let mut p = -1.0f32 / 19.0;
    for k in [17.0f32, -15.0, 13.0, -11.0, 9.0, -7.0, 5.0, -3.0, 1.0] {
        p = 1.0 / k + t2 * p;
    }
    t * p
}

/// `common.wgsl` `atan2_accurate` (y >= 0).
pub fn atan2_accurate(y: f32, x: f32) -> f32 {
    let pi = std::f32::consts::PI;
    let ax = x.abs();
    if y <= 0.0 && ax <= 0.0 {
        return 0.0;
    }
    let swap = y > ax;
    let t = if swap { ax / y } else { y / ax };
    let mut r = if t > 0.414_213_56 {
        0.25 * pi + atan_small((t - 1.0) / (t + 1.0))
    } else {
        atan_small(t)
    };
    if swap {
        r = 0.5 * pi - r;
    }
    if x < 0.0 {
        r = pi - r;
    }
    r
}

pub fn acos_accurate(c: f32) -> f32 {
    atan2_accurate(((1.0 - c) * (1.0 + c)).max(0.0).sqrt(), c)
}

pub fn asin_accurate(x: f32) -> f32 {
    atan2_accurate(x, ((1.0 - x) * (1.0 + x)).max(0.0).sqrt())
}

/// Trilinear sample of a cubic x-fastest level at texel coordinates `q`, clamped to the edge;
/// `common.wgsl` `trilinear_clamp` on the feature textures.
pub fn trilinear_clamp_cube(data: &[f32], res: usize, q: [f32; 3]) -> f32 {
    let hi = res as i32 - 1;
    trilinear(q, |x, y, z| {
        data[x.clamp(0, hi) as usize
            + res * (y.clamp(0, hi) as usize + res * z.clamp(0, hi) as usize)]
    })
}
