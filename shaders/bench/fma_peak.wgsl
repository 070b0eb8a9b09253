// Peak multiply-add rate of the adapter: every invocation runs `iterations` rounds of four
// independent vec4 fused multiply-adds (16 scalar FMAs per round, no memory traffic) and stores
// one value so the work cannot be optimised away.

struct FmaParams {
    iterations: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> params: FmaParams;
@group(0) @binding(1) var<storage, read_write> sink: array<f32>;

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let s = f32(gid.x) * 1e-7f;
    var a = vec4<f32>(s, s + 0.1f, s + 0.2f, s + 0.3f);
    var b = a + vec4<f32>(0.5f);
    var c = a + vec4<f32>(0.25f);
    var d = a + vec4<f32>(0.75f);
    let m = vec4<f32>(0.999f);
    let k = vec4<f32>(0.001f);
    for (var i = 0u; i < params.iterations; i = i + 1u) {
        a = fma(a, m, k);
        b = fma(b, m, k);
        c = fma(c, m, k);
        d = fma(d, m, k);
    }
    let v = a + b + c + d;
    sink[gid.x] = v.x + v.y + v.z + v.w;
}
