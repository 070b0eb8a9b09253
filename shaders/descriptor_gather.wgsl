#import common
#import descriptor
#import mrpnn_frame
#import network_layout

// The descriptor (algorithm.md section 4) of each query of a chunk, into the chunk's records
// (texels of the records texture, see network_layout's record_texel): the FEATURES features,
// then g, gamma and the albedo's first channel. The render's collisions,
// point mode's queries and gen-data's points all go through it. Host side:
// crates/render/src/passes/descriptor.rs.

struct GatherParams {
    // Unit vector toward the light.
    light: vec3<f32>,
    g: f32,
    albedo: vec3<f32>,
    // Extinction per unit density.
    density_scale: f32,
}

@group(3) @binding(0) var<uniform> params: GatherParams;
@group(3) @binding(1) var<uniform> chunk: ChunkParams;
@group(3) @binding(2) var<storage, read> queries: array<Query>;
// [0]: how many queries there are.
@group(3) @binding(3) var<storage, read> query_count: array<u32>;
@group(3) @binding(4) var records: texture_storage_2d<rgba32float, write>;

// Writes the descriptor of the collision u, view direction omega and frame (omega, y_axis,
// z_axis), for light l, density scale eps and asymmetry g, into record q (if `write`: the
// textureLoads run either way, see `main`), four points at a time.
fn gather_descriptor(u: vec3<f32>, omega: vec3<f32>, y_axis: vec3<f32>, z_axis: vec3<f32>, l: vec3<f32>, eps: f32, g: f32, q: u32, write: bool) {
    let cos_ol = dot(omega, l);
    for (var p4 = 0u; p4 < POINTS / 4u; p4 = p4 + 1u) {
        var density = vec4<f32>(0.0f);
        var trans = vec4<f32>(0.0f);
        var phase = vec4<f32>(0.0f);
        for (var c = 0u; c < 4u; c = c + 1u) {
            let p = 4u * p4 + c;
            let sp = stencil[p];
            var v = u + sp.radius * l;
            if (sp.along_light == 0u) {
                v = u + sp.radius * (omega * sp.point.x + y_axis * sp.point.y + z_axis * sp.point.z);
            }
            let m = i32(sp.mip);
            let mip_res = f32(textureDimensions(mips, m).x);
            let rho = trilinear_zero(mips, m, (v + vec3<f32>(0.5f)) * mip_res);
            density[c] = log(1.0f + eps * rho / 64.0f);
            trans[c] = transmittance_at(v, max(m - 1i, 0i), l);
            var ph = log(1.0f + hg_pi(cos_ol, g));
            if (p != 0u) {
                var dhat = l;
                if (sp.along_light == 0u) {
                    dhat = normalize(v - u);
                }
                let a = atan2_accurate(0.5f * exp2(f32(m)) / 256.0f, sp.radius);
                ph = log(1.0f + lut(dot(omega, dhat), a) * lut(dot(l, dhat), a));
            }
            phase[c] = ph;
        }
        if (write) {
            textureStore(records, record_texel(q, p4), density);
            textureStore(records, record_texel(q, POINTS / 4u + p4), trans);
            textureStore(records, record_texel(q, POINTS / 2u + p4), phase);
        }
    }
}

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let count = query_count[0u];
    let i = chunk.base + id.x;
    // Past the last query, the last one again rather than a return: the gather must run in
    // workgroup-uniform control flow (on lavapipe a textureLoad at a mip level > 0 in a branch
    // that some lanes skip read zeros in the others).
    let q = queries[min(i, count - 1u)];
    let write = i < count;
    gather_descriptor(q.u, q.omega, q.y_axis, cross(q.omega, q.y_axis), params.light, params.density_scale, params.g, id.x, write);
    if (write) {
        let scalars = vec4<f32>(params.g, acos_accurate(dot(q.omega, params.light)), params.albedo.x, 0.0f);
        textureStore(records, record_texel(id.x, FEATURES / 4u), scalars);
    }
}
