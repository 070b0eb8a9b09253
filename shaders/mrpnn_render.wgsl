#import medium
#import directions
#import camera
#import descriptor
#import network

// The MRPNN render kernel (algorithm.md section 6), with the descriptor and the whole network
// fused in: per pixel and frame, a camera ray, delta tracking to one collision u, the stencil
// gathered into private memory (descriptor.wgsl), the SE-MLP (network.wgsl; the albedo stage
// once per distinct albedo channel), the direct light with one stochastic transmittance
// estimate, and a running mean. Escaped rays return the sky and skip the network.
// Host side: crates/render/src/passes/mrpnn.rs (`NeuralKernel`).

struct Params {
    view: View,
    lighting: Lighting,
    // Frames accumulated before this one.
    frame: u32,
    // 0: force the network output to 0 (single scattering only), 1: evaluate it.
    network_enabled: u32,
    // The band of rows this dispatch renders (a frame may take several dispatches).
    row_offset: u32,
    row_count: u32,
}

@group(3) @binding(0) var<uniform> params: Params;
@group(3) @binding(1) var<storage, read_write> accum: array<vec4<f32>>;
// Network evaluations made (a counter the host reads on demand).
@group(3) @binding(2) var<storage, read_write> evaluations: atomic<u32>;

// A random orthonormal pair about omega (a random roll of the view frame).
fn random_frame(omega: vec3<f32>) -> mat2x3<f32> {
    let b = basis(omega);
    let phi = 2.0f * PI * rand();
    let c = cos(phi);
    let s = sin(phi);
    let y = c * b[0u] + s * b[1u];
    return mat2x3<f32>(y, cross(omega, y));
}

// Whether any invocation of this workgroup evaluates the network this frame.
var<workgroup> workgroup_needs_network: atomic<u32>;

// The descriptor is gathered in workgroup-uniform control flow: on lavapipe (Mesa 22.3
// llvmpipe) a textureLoad at a mip level > 0 inside a branch that some SIMD lanes skip (sky
// pixels, pixels past the image edge) read zeros in the others, which made dim pixels next to
// the sky up to 1000x too bright. A workgroup with no collision skips the descriptor and the
// network together.
@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let view = params.view;
    let light = params.lighting;
    let py = id.y + params.row_offset;
    let inside = id.x < view.width && id.y < params.row_count && py < view.height;
    let pixel = id.x + view.width * py;
    rng_seed(pixel, params.frame, view.seed);
    let omega = camera_ray(view, min(id.x, view.width - 1u), min(py, view.height - 1u));
    var hit = Track(-1.0f, 1.0f, 0u, false);
    if (inside) {
        hit = track(view.origin, omega, 1e30f, 0u);
    }
    // Without sun light reaching the medium (no sun, or albedo 0) a collision contributes
    // nothing (sky in-scattering is not modelled): skip the network and the shadow ray.
    let lit = any(light.sun_intensity * light.albedo > vec3<f32>(0.0f));
    let collided = hit.t >= 0.0f;
    let evaluate = collided && lit && params.network_enabled == 1u;
    if (evaluate) {
        atomicOr(&workgroup_needs_network, 1u);
    }
    workgroupBarrier();
    let u = view.origin + max(hit.t, 0.0f) * omega;
    let l = light.sun_dir;
    let cos_ol = dot(omega, l);
    var s_ms = vec3<f32>(0.0f);
    // Drawn whether or not it is used, so that renders with and without the network share
    // every later random number (their difference is exactly the network's term).
    let frame = random_frame(omega);
    if (atomicLoad(&workgroup_needs_network) == 1u) {
        gather_descriptor(u, omega, frame[0u], frame[1u], l, medium.density_scale, light.g);
        if (evaluate) {
            s_ms = network(light.g, acos_accurate(cos_ol), light.albedo);
            atomicAdd(&evaluations, 1u);
        }
    }
    if (!inside) {
        return;
    }
    var sample = light.sky;
    if (collided && !lit) {
        sample = vec3<f32>(0.0f);
    } else if (collided) {
        let t_hat = track(u, l, 1e30f, 2u).transmittance;
        sample = (s_ms + t_hat * hg_pi(cos_ol, light.g)) * light.sun_intensity * light.albedo;
    }
    let previous = accum[pixel].xyz;
    accum[pixel] = vec4<f32>(previous + (sample - previous) / f32(params.frame + 1u), 0.0f);
}
