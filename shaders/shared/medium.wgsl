#import shared/common
#import shared/random
#import generated/constants

// The medium of the Monte Carlo passes (Role::Medium, group 1): the full-resolution density,
// kept sparse as bricks in an atlas (BRICK_SIDE^3 voxels each, stored with a one-voxel apron so
// that a trilinear read never leaves its brick; a brick whose stored voxels are all zero is not
// stored), a majorant grid of coarse maxima for empty-space skipping, and free-path sampling
// (delta tracking) and transmittance estimation (ratio tracking) through it. Host side:
// crates/render/src/shared/medium.rs (`MediumBindings`, `MediumParams`, `Bricks`).

struct MediumParams {
    // The world point of the grid's corner (voxel-corner coordinates 0, 0, 0).
    grid_origin: vec3<f32>,
    // Extinction per unit density (density_scale), per unit length.
    density_scale: f32,
    // Rows of the map from a world displacement to voxel-corner coordinates (any affine
    // placement: rotated, sheared or scaled grids are tracked in their own index space).
    to_grid_x: vec3<f32>,
    // Grid voxels per majorant cell along each axis.
    block: f32,
    to_grid_y: vec3<f32>,
    // Cap on majorant-cell steps plus tentative collisions per tracked ray.
    max_track_steps: u32,
    to_grid_z: vec3<f32>,
    _pad0: u32,
    // Grid voxels per axis, as f32.
    grid_dims: vec3<f32>,
    _pad1: u32,
    // Majorant cells per axis.
    majorant_dims: vec3<u32>,
    _pad2: u32,
    // Bricks per axis over the grid (the brick index's size).
    brick_cells: vec3<u32>,
    _pad3: u32,
    // Brick slots per axis of the atlas.
    atlas_bricks: vec3<u32>,
    _pad4: u32,
    // 1 / the atlas's texels per axis.
    inv_atlas_texels: vec3<f32>,
    _pad5: u32,
}

// The stored bricks, BRICK_STORED^3 texels each.
@group(1) @binding(0) var atlas: texture_3d<f32>;
@group(1) @binding(1) var density_sampler: sampler;
@group(1) @binding(2) var majorant_tex: texture_3d<f32>;
@group(1) @binding(3) var<uniform> medium: MediumParams;
// Per brick of the grid: 0 if not stored, else 1 + its slot in the atlas.
@group(1) @binding(4) var brick_index: texture_3d<u32>;

// The offset from grid point q (voxel-corner coordinates, [0, grid_dims]) to the atlas point
// (texel corners) whose trilinear read equals the dense grid's clamp-to-edge read at q, for
// every q in the brick `cell` (and a voxel beyond it); a negative x where that brick is not
// stored (its density is zero wherever a read in it reaches).
fn brick_offset(cell: vec3<u32>) -> vec3<f32> {
    let stored = textureLoad(brick_index, cell, 0i).x;
    if (stored == 0u) {
        return vec3<f32>(-1e30f);
    }
    let s = stored - 1u;
    let n = medium.atlas_bricks;
    let slot = vec3<u32>(s % n.x, (s / n.x) % n.y, s / (n.x * n.y));
    // The brick's first stored voxel is the grid's cell * BRICK_SIDE - 1.
    return vec3<f32>(slot * BRICK_STORED) - vec3<f32>(cell * BRICK_SIDE) + vec3<f32>(1.0f);
}

// The brick holding grid point q.
fn brick_of(q: vec3<f32>) -> vec3<u32> {
    return min(vec3<u32>(max(q, vec3<f32>(0.0f)) / f32(BRICK_SIDE)), medium.brick_cells - vec3<u32>(1u));
}

// The atlas point read for grid point q (see `brick_offset`; negative x: zero density).
fn atlas_point(q: vec3<f32>) -> vec3<f32> {
    return brick_offset(brick_of(q)) + q;
}

// The atlas's trilinear read at atlas point a.
fn atlas_read(a: vec3<f32>) -> f32 {
    return textureSampleLevel(atlas, density_sampler, a * medium.inv_atlas_texels, 0.0f).x;
}

// The grid's voxel-corner coordinates of world displacement v.
fn grid_vector(v: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(dot(medium.to_grid_x, v), dot(medium.to_grid_y, v), dot(medium.to_grid_z, v));
}

// The grid's voxel-corner coordinates of world point p ([0, grid_dims] inside the grid).
fn grid_point(p: vec3<f32>) -> vec3<f32> {
    return grid_vector(p - medium.grid_origin);
}

// Whether grid point q lies in the grid's box.
fn in_grid(q: vec3<f32>) -> bool {
    return all(q >= vec3<f32>(0.0f)) && all(q <= medium.grid_dims);
}

// Entry and exit parameters of the grid-space ray q0 + t dq through the grid's box (t0 > t1:
// miss); t is the world ray's own parameter.
fn grid_interval(q0: vec3<f32>, dq: vec3<f32>) -> vec2<f32> {
    let inv = vec3<f32>(1.0f) / dq;
    let a = -q0 * inv;
    let b = (medium.grid_dims - q0) * inv;
    let lo = min(a, b);
    let hi = max(a, b);
    return vec2<f32>(max(max(lo.x, lo.y), lo.z), min(min(hi.x, hi.y), hi.z));
}

struct Track {
    // Distance to the collision (delta tracking), or -1 if the ray left the medium.
    t: f32,
    // Transmittance estimate (ratio tracking).
    transmittance: f32,
    // Density lookups made.
    lookups: u32,
    // Whether the step cap stopped the walk.
    capped: bool,
}

// Walks the majorant grid along o + t d for t in [0, t_max]. mode 0: delta tracking, stopping
// at the first real collision. mode 1: ratio tracking, multiplying the transmittance by
// (1 - sigma / sigma_majorant) at each tentative collision, with Russian roulette below 0.1
// (unbiased). mode 2: MRPNN's direct-light estimate (algorithm.md section 6, step 3): ratio tracking,
// switching to delta tracking once T < 0.5, stopping (T = 0) below 0.001.
fn track(o: vec3<f32>, d: vec3<f32>, t_max: f32, mode: u32) -> Track {
    var result = Track(-1.0f, 1.0f, 0u, false);
    // Grid voxel space: q(t) = q0 + t * dq; majorant cells are `block` voxels wide.
    let q0 = grid_point(o);
    let dq = grid_vector(d);
    let span = grid_interval(q0, dq);
    var t = max(span.x, 0.0f);
    let t_end = min(span.y, t_max);
    if (t >= t_end) {
        return result;
    }
    let maj_hi = vec3<i32>(medium.majorant_dims) - vec3<i32>(1i);
    var cell = clamp(vec3<i32>(floor((q0 + t * dq) / medium.block)), vec3<i32>(0i), maj_hi);
    var step = vec3<i32>(1i);
    var t_next = vec3<f32>(1e30f);
    var t_delta = vec3<f32>(1e30f);
    for (var a = 0u; a < 3u; a = a + 1u) {
        if (dq[a] < 0.0f) {
            step[a] = -1i;
        }
        if (dq[a] != 0.0f) {
            let boundary = f32(cell[a] + select(0i, 1i, dq[a] > 0.0f)) * medium.block;
            t_next[a] = (boundary - q0[a]) / dq[a];
            t_delta[a] = medium.block / abs(dq[a]);
        }
    }
    // Majorant cells divide the bricks, so each lies in one brick: its atlas offset is found
    // once per cell (a cell with a majorant above zero has its brick stored).
    // Consecutive cells often share a brick: its offset is looked up again only on a change.
    var brick = vec3<u32>(4294967295u);
    var offset = vec3<f32>(0.0f);
    var steps = 0u;
    loop {
        let t_cell_end = min(min(min(t_next.x, t_next.y), t_next.z), t_end);
        let sigma_maj = medium.density_scale * textureLoad(majorant_tex, cell, 0i).x;
        if (sigma_maj > 0.0f) {
            let b = vec3<u32>(cell) * u32(medium.block) / BRICK_SIDE;
            if (any(b != brick)) {
                brick = b;
                offset = brick_offset(b);
            }
            loop {
                t = t - log(1.0f - rand()) / sigma_maj;
                steps = steps + 1u;
                if (t >= t_cell_end || steps >= medium.max_track_steps) {
                    break;
                }
                result.lookups = result.lookups + 1u;
                let sigma = medium.density_scale * atlas_read(offset + q0 + t * dq);
                if (mode == 0u) {
                    if (rand() * sigma_maj < sigma) {
                        result.t = t;
                        return result;
                    }
                } else if (mode == 2u && result.transmittance < 0.5f) {
                    // Delta tracking from here on: the estimate stays T or drops to 0.
                    if (rand() * sigma_maj < sigma) {
                        result.transmittance = 0.0f;
                        return result;
                    }
                } else if (mode == 2u) {
                    result.transmittance = result.transmittance * max(1.0f - sigma / sigma_maj, 0.0f);
                    if (result.transmittance < 0.001f) {
                        result.transmittance = 0.0f;
                        return result;
                    }
                } else {
                    result.transmittance = result.transmittance * max(1.0f - sigma / sigma_maj, 0.0f);
                    if (result.transmittance < 0.1f) {
                        if (rand() >= 0.5f) {
                            result.transmittance = 0.0f;
                            return result;
                        }
                        result.transmittance = result.transmittance * 2.0f;
                    }
                }
            }
        }
        steps = steps + 1u;
        if (steps >= medium.max_track_steps) {
            result.capped = true;
            return result;
        }
        t = t_cell_end;
        if (t >= t_end) {
            return result;
        }
        var axis = 0u;
        if (t_next.y < t_next[axis]) {
            axis = 1u;
        }
        if (t_next.z < t_next[axis]) {
            axis = 2u;
        }
        cell[axis] = cell[axis] + step[axis];
        if (cell[axis] < 0i || cell[axis] > maj_hi[axis]) {
            return result;
        }
        t_next[axis] = t_next[axis] + t_delta[axis];
    }
    return result;
}
