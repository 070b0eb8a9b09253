#import shared/common
#import shared/lights
#import mrpnn/descriptor
#import mrpnn/descriptor_exact
#import mrpnn/frame
#import generated/constants

// The descriptor (algorithm.md section 4) of each query of a chunk, into the chunk's records
// (texels of the records texture, see generated/constants' record_texel): the FEATURES features,
// then g, gamma and the albedo's first channel. The render's collisions,
// point mode's queries and gen-data's points all go through it. Host side:
// crates/render/src/mrpnn/descriptor.rs (`GatherBindings`).

struct GatherParams {
    // Unit vector toward the light.
    light: vec3<f32>,
    g: f32,
    albedo: vec3<f32>,
    // Extinction per unit density.
    density_scale: f32,
}

@group(0) @binding(0) var<uniform> params: GatherParams;
@group(0) @binding(1) var<uniform> chunk: ChunkParams;
@group(0) @binding(2) var<storage, read> queries: array<Query>;
// [QUEUE_LENGTH]: how many queries there are.
@group(0) @binding(3) var<storage, read> query_count: array<u32>;
@group(0) @binding(4) var records: texture_storage_2d<rgba32float, write>;

// The transmittance field `level` at unit-cube point v for unit light direction l; outside the cube, at the point where the
// ray toward the light enters it, or 1 if it never does.
// `inv` = 1 / l, `texels` the level's size.
fn transmittance_at(v: vec3<f32>, level: u32, texels: u32, slot: u32, l: vec3<f32>, inv: vec3<f32>) -> f32 {
    let a = (vec3<f32>(-0.5f) - v) * inv;
    let b = (vec3<f32>(0.5f) - v) * inv;
    let lo = min(a, b);
    let hi = max(a, b);
    let t_in = max(max(lo.x, lo.y), lo.z);
    let t_out = min(min(hi.x, hi.y), hi.z);
    let outside = any(abs(v) > vec3<f32>(0.5f));
    // Branch-free (see `main` below on uniform control flow): always one texture read.
    let p = select(v, v + max(t_in, 0.0f) * l, outside);
    let tr = transmittance_lookup(level, texels, slot, p + vec3<f32>(0.5f));
    return select(tr, 1.0f, outside && t_out < max(t_in, 0.0f));
}

// Writes the descriptor of the collision u, view direction omega and frame (omega, y_axis,
// z_axis), for light l, density scale eps and asymmetry g, into record q (if `write`: the
// textureLoads run either way, see `main`), four points at a time.
fn gather_descriptor(u: vec3<f32>, omega: vec3<f32>, y_axis: vec3<f32>, z_axis: vec3<f32>, slot: u32, l: vec3<f32>, eps: f32, g: f32, q: u32, write: bool) {
    let cos_ol = dot(omega, l);
    let inv_l = vec3<f32>(1.0f) / l;
    // The light in the view frame: l . dhat for a direction given in that frame.
    let l_frame = vec3<f32>(cos_ol, dot(y_axis, l), dot(z_axis, l));
    let centre_phase = log(1.0f + hg_pi(cos_ol, g));
    for (var p4 = 0u; p4 < POINTS / 4u; p4 = p4 + 1u) {
        var density = vec4<f32>(0.0f);
        var trans = vec4<f32>(0.0f);
        var phase = vec4<f32>(0.0f);
        for (var c = 0u; c < 4u; c = c + 1u) {
            let p = 4u * p4 + c;
            let sp = stencil[p];
            let o = sp.offset;
            let along_light = sp.along_light != 0u;
            let v = u + select(omega * o.x + y_axis * o.y + z_axis * o.z, o.x * l, along_light);
            let rho = density_lookup(sp.mip, sp.mip_texels, v + vec3<f32>(0.5f));
            density[c] = log(1.0f + eps * rho / DENSITY_NORMALISER);
            trans[c] = transmittance_at(v, sp.transmittance_level, sp.transmittance_texels, slot, l, inv_l);
            // dhat = normalize(v - u) is `direction` in the view frame (l on the light ray).
            // Off the light ray the camera's LUT value is the point's constant; `along_light`
            // is the same in every lane, so the branch keeps uniform control flow.
            let a = sp.half_angle;
            var camera = camera_phase[p / 4u][p % 4u];
            var to_light = dot(sp.direction, l_frame);
            if (along_light) {
                camera = lut(cos_ol, a);
                to_light = 1.0f;
            }
            phase[c] = select(log(1.0f + camera * lut(to_light, a)), centre_phase, p == 0u);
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
    let count = query_count[QUEUE_LENGTH];
    let i = chunk.base + id.x;
    // Past the last query, the last one again rather than a return: the gather must run in
    // workgroup-uniform control flow (on lavapipe a textureLoad at a mip level > 0 in a branch
    // that some lanes skip read zeros in the others).
    let q = queries[min(i, count - 1u)];
    let write = i < count;
    // Slot 0 is the light of `params` as given; sky slots read their direction from the table.
    let l = select(light_slots.slots[q.light_slot].direction, params.light, q.light_slot == 0u);
    gather_descriptor(q.u, q.omega, q.y_axis, cross(q.omega, q.y_axis), q.light_slot, l, params.density_scale, params.g, id.x, write);
    if (write) {
        let scalars = RecordScalars(params.g, acos_accurate(dot(q.omega, l)), params.albedo.x);
        textureStore(records, record_texel(id.x, RECORD_SCALARS), scalars_texel(scalars));
    }
}
