// Random numbers for Monte Carlo passes: a PCG hash per stream (Jarzynski & Olano 2020),
// seeded per pixel (or query), sample and seed.

var<private> rng_state: u32;

fn pcg_hash(v: u32) -> u32 {
    let state = v * 747796405u + 2891336453u;
    let word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

fn rng_seed(pixel: u32, sample: u32, seed: u32) {
    rng_state = pcg_hash(pixel ^ pcg_hash(sample ^ pcg_hash(seed)));
}

// Uniform in [0, 1).
fn rand() -> f32 {
    rng_state = rng_state * 747796405u + 2891336453u;
    let word = ((rng_state >> ((rng_state >> 28u) + 4u)) ^ rng_state) * 277803737u;
    return f32(((word >> 22u) ^ word) >> 8u) * (1.0f / 16777216.0f);
}

