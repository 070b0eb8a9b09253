#import shared/common
#import shared/random

// Directions: an orthonormal basis about a vector and Henyey-Greenstein sampling.

// An orthonormal basis around unit n (Duff et al. 2017).
fn basis(n: vec3<f32>) -> mat3x3<f32> {
    let s = select(-1.0f, 1.0f, n.z >= 0.0f);
    let a = -1.0f / (s + n.z);
    let b = n.x * n.y * a;
    let t = vec3<f32>(1.0f + s * n.x * n.x * a, s * b, -s * n.x);
    let bt = vec3<f32>(b, s + n.y * n.y * a, -n.y);
    return mat3x3<f32>(t, bt, n);
}

// A direction drawn from the normalized Henyey-Greenstein phase about travel direction w.
fn sample_hg(w: vec3<f32>, g: f32) -> vec3<f32> {
    let u1 = rand();
    let u2 = rand();
    var cos_t = 1.0f - 2.0f * u1;
    if (abs(g) > 1e-3f) {
        let q = (1.0f - g * g) / (1.0f - g + 2.0f * g * u1);
        cos_t = clamp((1.0f + g * g - q * q) / (2.0f * g), -1.0f, 1.0f);
    }
    let sin_t = sqrt(max(1.0f - cos_t * cos_t, 0.0f));
    let phi = 2.0f * PI * u2;
    let local = vec3<f32>(sin_t * cos(phi), sin_t * sin(phi), cos_t);
    return normalize(basis(w) * local);
}

