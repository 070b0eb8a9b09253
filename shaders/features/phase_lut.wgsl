#import shared/common

// Phase LUT (algorithm.md section 2): texel (i, j) holds the mean of hg_pi(cos(angle(e_x, p)), g) over
// points p uniform in the ball of radius tan(a) centred at (c, sqrt(1 - c^2), 0), with
// c = (i + 0.5) / 512 * 2 - 1 and half-angle a = (j + 0.5) / 512 * 60 degrees.
//
// Deterministic quadrature, not sampling. Writing p = s * dir, the ball's volume along dir is
// W(psi) = (s1^3 - s0^3) / 3, psi the angle between dir and the ball's centre. In spherical
// coordinates about e_x (phi the angle to e_x, beta the azimuth) the mean is
//   int hg_pi(phi) Hbar(phi) sin(phi) dphi / int Hbar(phi) sin(phi) dphi,  Hbar = 2 int_0^pi W dbeta,
// over the phi range the ball covers, both integrals on the same nodes (so g = 0 gives exactly
// 1/4). The beta integral runs over the arc inside the ball's cone with beta = beta_max(1 - v^2),
// which removes the square-root edge. Where the phase peak (phi = 0; g < 0 is mirrored to
// g > 0 by c -> -c) lies near the range, phi = w tan(s) with the peak's width w puts the nodes
// on it. Angles between directions are computed with haversines so that small balls (half-angles
// down to 0.06 degrees) keep full f32 precision. Gauss-Legendre nodes on [0, 1] come from
// `nodes`. Host side and CPU twin:
// crates/render/src/features/phase_lut.rs (`PhaseLutBindings`, `phase_lut_texel`).

struct PhaseLutParams {
    g: f32,
    // Texels per side (512).
    resolution: u32,
    // Number of phi nodes, then beta nodes, stored one after the other in `nodes`.
    angle_nodes: u32,
    beta_nodes: u32,
    // Largest half-angle, radians (60 degrees).
    max_half_angle: f32,
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
}

@group(0) @binding(0) var lut: texture_storage_2d<r32float, write>;
@group(0) @binding(1) var<uniform> params: PhaseLutParams;
// (node in [0, 1], weight), Gauss-Legendre.
@group(0) @binding(2) var<storage, read> nodes: array<vec2<f32>>;

// hg_pi as a function of the angle phi to the peak: 1 + g^2 - 2 g cos(phi) written as
// (1 - g)^2 + 4 g sin^2(phi / 2), exact near phi = 0.
fn hg_pi_angle(phi: f32, g: f32) -> f32 {
    let sh = sin_accurate(0.5f * phi);
    let d = max((1.0f - g) * (1.0f - g) + 4.0f * g * sh * sh, 1e-12f);
    return (1.0f - g * g) / (4.0f * d * sqrt(d));
}

// W for the direction whose angle psi to the ball's centre has haversine h = sin^2(psi / 2).
fn ball_depth(h: f32, radius: f32) -> f32 {
    let sin_psi = 2.0f * sqrt(max(h * (1.0f - h), 0.0f));
    let cos_psi = 1.0f - 2.0f * h;
    let disc = (radius - sin_psi) * (radius + sin_psi);
    if (disc <= 0.0f) {
        return 0.0f;
    }
    let sq = sqrt(disc);
    let s1 = cos_psi + sq;
    if (s1 <= 0.0f) {
        return 0.0f;
    }
    let s0 = cos_psi - sq;
    if (s0 > 0.0f) {
        // s1^3 - s0^3 without cancellation.
        return 2.0f * sq * (s1 * s1 + s1 * s0 + s0 * s0) / 3.0f;
    }
    return s1 * s1 * s1 / 3.0f;
}

// Hbar(phi): twice the integral of W over the azimuth beta in [0, pi].
fn ring_integral(phi: f32, theta: f32, sin_theta: f32, radius: f32, hav_psi_max: f32) -> f32 {
    let sd = sin_accurate(0.5f * (phi - theta));
    let hav_d = sd * sd;
    let ss = sin_accurate(phi) * sin_theta;
    var beta_max = PI;
    if (radius < 1.0f) {
        if (hav_d >= hav_psi_max) {
            return 0.0f;
        }
        if (ss > 0.0f) {
            let eta = (hav_psi_max - hav_d) / ss;
            if (eta < 1.0f) {
                beta_max = 2.0f * asin_accurate(sqrt(eta));
            }
        }
    }
    var sum = 0.0f;
    for (var k = 0u; k < params.beta_nodes; k = k + 1u) {
        let n = nodes[params.angle_nodes + k];
        let beta = beta_max * (1.0f - n.x * n.x);
        let sb = sin_accurate(0.5f * beta);
        sum = sum + n.y * (2.0f * beta_max * n.x) * ball_depth(hav_d + ss * sb * sb, radius);
    }
    return 2.0f * sum;
}

fn phase_lut_texel(i: u32, j: u32) -> f32 {
    let res = f32(params.resolution);
    var g = params.g;
    var c = (f32(i) + 0.5f) / res * 2.0f - 1.0f;
    if (g < 0.0f) {
        g = -g;
        c = -c;
    }
    let a = (f32(j) + 0.5f) / res * params.max_half_angle;
    let radius = tan(a);
    let theta = acos_accurate(c);
    let sin_theta = sqrt(max(1.0f - c * c, 0.0f));
    var psi_max = PI;
    var hav_psi_max = 1.0f;
    if (radius < 1.0f) {
        psi_max = asin_accurate(radius);
        hav_psi_max = radius * radius / (2.0f * (1.0f + sqrt(1.0f - radius * radius)));
    }
    let phi_lo = max(theta - psi_max, 0.0f);
    let phi_hi = min(theta + psi_max, PI);
    let w = (1.0f - g) / sqrt(max(g, 1e-6f));
    let peaked = g >= 0.01f && phi_lo < 2.0f * w;
    var s_lo = phi_lo;
    var s_hi = phi_hi;
    if (peaked) {
        s_lo = atan2_accurate(phi_lo, w);
        s_hi = atan2_accurate(phi_hi, w);
    }
    var den = 0.0f;
    var num = 0.0f;
    for (var k = 0u; k < params.angle_nodes; k = k + 1u) {
        let n = nodes[k];
        let s = s_lo + (s_hi - s_lo) * n.x;
        var phi = s;
        var jac = 1.0f;
        if (peaked) {
            let t = tan(s);
            phi = w * t;
            jac = w * (1.0f + t * t);
        }
        let h = n.y * jac * sin_accurate(phi) * ring_integral(phi, theta, sin_theta, radius, hav_psi_max);
        den = den + h;
        num = num + hg_pi_angle(phi, g) * h;
    }
    if (den <= 0.0f) {
        return hg_pi(c, g);
    }
    return num / den;
}

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= params.resolution || id.y >= params.resolution) {
        return;
    }
    textureStore(lut, id.xy, vec4<f32>(phase_lut_texel(id.x, id.y), 0.0f, 0.0f, 0.0f));
}
