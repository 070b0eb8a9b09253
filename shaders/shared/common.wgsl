// Shared helpers (luminance, pi-scaled HG phase, accurate trigonometry, exact trilinear sampling, cube
// exit). Files that use them say `#import shared/common` (crates/render/src/wgsl.rs resolves it).
// All literals are f32 (suffix f) or explicitly typed integers.

const PI: f32 = 3.14159265358979f;

// Rec. 709 luminance of a linear RGB colour (crates/imaging/src/lib.rs, `luminance`).
fn luminance(c: vec3<f32>) -> f32 {
    return dot(c, vec3<f32>(0.2126f, 0.7152f, 0.0722f));
}

// pi times the normalized Henyey-Greenstein phase function (algorithm.md section 1): integrates to pi
// over the sphere. `c` is the cosine between the propagation direction and the light direction.
fn hg_pi(c: f32, g: f32) -> f32 {
    let d = max(1.0f + g * g - 2.0f * g * c, 1e-12f);
    return (1.0f - g * g) / (4.0f * d * sqrt(d));
}

// sin(x) to full f32 relative precision also for small |x|: GPU sin() guarantees only an
// absolute error (2^-11 in Vulkan), which would swamp the haversines of small balls.
fn sin_accurate(x: f32) -> f32 {
    if (abs(x) < 0.5f) {
        let x2 = x * x;
        return x * (1.0f - x2 / 6.0f * (1.0f - x2 / 20.0f * (1.0f - x2 / 42.0f * (1.0f - x2 / 72.0f))));
    }
    return sin(x);
}

// atan for |t| <= tan(pi/8) by its Taylor series (error below 5e-10); lavapipe's atan, asin and
// acos are only good to 2e-5..4e-4 relative, which would shift small balls visibly.
fn atan_small(t: f32) -> f32 {
    let t2 = t * t;
    var p = -1.0f / 19.0f;
    p = 1.0f / 17.0f + t2 * p;
    p = -1.0f / 15.0f + t2 * p;
    p = 1.0f / 13.0f + t2 * p;
    p = -1.0f / 11.0f + t2 * p;
    p = 1.0f / 9.0f + t2 * p;
    p = -1.0f / 7.0f + t2 * p;
    p = 1.0f / 5.0f + t2 * p;
    p = -1.0f / 3.0f + t2 * p;
    p = 1.0f + t2 * p;
    return t * p;
}

// atan2(y, x) for y >= 0, in [0, pi], to full f32 precision.
fn atan2_accurate(y: f32, x: f32) -> f32 {
    let ax = abs(x);
    if (y <= 0.0f && ax <= 0.0f) {
        return 0.0f;
    }
    let swap = y > ax;
    var t = y / ax;
    if (swap) {
        t = ax / y;
    }
    var r = 0.0f;
    if (t > 0.41421356f) {
        r = 0.25f * PI + atan_small((t - 1.0f) / (t + 1.0f));
    } else {
        r = atan_small(t);
    }
    if (swap) {
        r = 0.5f * PI - r;
    }
    if (x < 0.0f) {
        r = PI - r;
    }
    return r;
}

// acos(c) = atan2(sqrt(1 - c^2), c), with 1 - c^2 = (1 - c)(1 + c).
fn acos_accurate(c: f32) -> f32 {
    return atan2_accurate(sqrt(max((1.0f - c) * (1.0f + c), 0.0f)), c);
}

// asin(x) for 0 <= x <= 1.
fn asin_accurate(x: f32) -> f32 {
    return atan2_accurate(x, sqrt(max((1.0f - x) * (1.0f + x), 0.0f)));
}

// One texel of `t` at `level`, 0 outside its extent.
fn load_or_zero(t: texture_3d<f32>, level: i32, i: vec3<i32>, dims: vec3<i32>) -> f32 {
    let outside = any(i < vec3<i32>(0i)) || any(i >= dims);
    let texel = textureLoad(t, clamp(i, vec3<i32>(0i), dims - vec3<i32>(1i)), level).x;
    return select(texel, 0.0f, outside);
}

// Interpolates the 8 corners of a cell (cXYZ) at fractions w, x first, then y, then z (the
// order the CPU twin uses).
fn trilerp(c000: f32, c100: f32, c010: f32, c110: f32, c001: f32, c101: f32, c011: f32, c111: f32, w: vec3<f32>) -> f32 {
    let x00 = c000 + w.x * (c100 - c000);
    let x10 = c010 + w.x * (c110 - c010);
    let x01 = c001 + w.x * (c101 - c001);
    let x11 = c011 + w.x * (c111 - c011);
    let y0 = x00 + w.y * (x10 - x00);
    let y1 = x01 + w.y * (x11 - x01);
    return y0 + w.z * (y1 - y0);
}

// Trilinear interpolation of `t` at `level` at continuous texel coordinates `q` (texel i spans
// [i, i + 1], its centre at i + 0.5), with zero outside the texture. Done by hand from
// textureLoad rather than a sampler so that it is full f32 precision on every GPU and matches
// the CPU twin (crates/render/src/twin.rs, `trilinear_zero`).
fn trilinear_zero(t: texture_3d<f32>, level: i32, q: vec3<f32>) -> f32 {
    return trilinear_zero_sized(t, level, q, vec3<i32>(textureDimensions(t, level)));
}

// trilinear_zero for a level whose size `dims` the caller knows (saves the size query).
fn trilinear_zero_sized(t: texture_3d<f32>, level: i32, q: vec3<f32>, dims: vec3<i32>) -> f32 {
    let f = q - vec3<f32>(0.5f);
    let fl = floor(f);
    let w = f - fl;
    let i = vec3<i32>(fl);
    let c000 = load_or_zero(t, level, i, dims);
    let c100 = load_or_zero(t, level, i + vec3<i32>(1i, 0i, 0i), dims);
    let c010 = load_or_zero(t, level, i + vec3<i32>(0i, 1i, 0i), dims);
    let c110 = load_or_zero(t, level, i + vec3<i32>(1i, 1i, 0i), dims);
    let c001 = load_or_zero(t, level, i + vec3<i32>(0i, 0i, 1i), dims);
    let c101 = load_or_zero(t, level, i + vec3<i32>(1i, 0i, 1i), dims);
    let c011 = load_or_zero(t, level, i + vec3<i32>(0i, 1i, 1i), dims);
    let c111 = load_or_zero(t, level, i + vec3<i32>(1i, 1i, 1i), dims);
    return trilerp(c000, c100, c010, c110, c001, c101, c011, c111, w);
}

// Trilinear interpolation as above but clamping to the edge texels instead of reading zero.
fn trilinear_clamp(t: texture_3d<f32>, level: i32, q: vec3<f32>) -> f32 {
    return trilinear_clamp_sized(t, level, q, vec3<i32>(textureDimensions(t, level)));
}

// trilinear_clamp for a level whose size `dims` the caller knows.
fn trilinear_clamp_sized(t: texture_3d<f32>, level: i32, q: vec3<f32>, dims: vec3<i32>) -> f32 {
    return trilinear_clamp_box(t, level, q, dims, vec3<i32>(0i));
}

// trilinear_clamp over the box of `dims` texels that starts at texel `origin` of the level (q
// relative to that corner), clamped to the box's edge: one of several volumes stacked in a
// texture.
fn trilinear_clamp_box(t: texture_3d<f32>, level: i32, q: vec3<f32>, dims: vec3<i32>, origin: vec3<i32>) -> f32 {
    let f = q - vec3<f32>(0.5f);
    let fl = floor(f);
    let w = f - fl;
    let hi = dims - vec3<i32>(1i);
    let i0 = clamp(vec3<i32>(fl), vec3<i32>(0i), hi) + origin;
    let i1 = clamp(vec3<i32>(fl) + vec3<i32>(1i), vec3<i32>(0i), hi) + origin;
    let c000 = textureLoad(t, vec3<i32>(i0.x, i0.y, i0.z), level).x;
    let c100 = textureLoad(t, vec3<i32>(i1.x, i0.y, i0.z), level).x;
    let c010 = textureLoad(t, vec3<i32>(i0.x, i1.y, i0.z), level).x;
    let c110 = textureLoad(t, vec3<i32>(i1.x, i1.y, i0.z), level).x;
    let c001 = textureLoad(t, vec3<i32>(i0.x, i0.y, i1.z), level).x;
    let c101 = textureLoad(t, vec3<i32>(i1.x, i0.y, i1.z), level).x;
    let c011 = textureLoad(t, vec3<i32>(i0.x, i1.y, i1.z), level).x;
    let c111 = textureLoad(t, vec3<i32>(i1.x, i1.y, i1.z), level).x;
    return trilerp(c000, c100, c010, c110, c001, c101, c011, c111, w);
}

// Distance from `x` (inside the unit cube [-0.5, 0.5]^3) to where the ray x + s*d leaves it.
fn cube_exit_distance(x: vec3<f32>, d: vec3<f32>) -> f32 {
    var s = 1e30f;
    for (var a = 0u; a < 3u; a = a + 1u) {
        if (d[a] > 0.0f) {
            s = min(s, (0.5f - x[a]) / d[a]);
        } else if (d[a] < 0.0f) {
            s = min(s, (-0.5f - x[a]) / d[a]);
        }
    }
    return max(s, 0.0f);
}
