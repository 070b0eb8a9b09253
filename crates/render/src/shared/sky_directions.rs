//! Sky light through the network (algorithm.md section 6): a fixed set of K directions drawn
//! from the sky's distribution (stratified), each a directional light with its own
//! transmittance fields, in slots 1..=K of the light slots (`shaders/shared/lights.wgsl`). Every pixel of every
//! frame picks one of them uniformly, so the estimator of a frame is unbiased for the K-point
//! estimate of the sky integral and carries noise, never a frame-wide bias (the paper's
//! Algorithm 1, one direction per frame for the whole image, flickers).
//!
//! With direction l_k drawn with pdf p(l_k) and sky radiance L(l_k), slot k's intensity is
//! I_k = L(l_k) / (pi p(l_k)): the sun-equivalent intensity for which the sun's terms
//! (hg_pi * I * T, and S_ms * I from the network) equal the one-sample estimate of the sky's.
//! The K-point estimate's error is that of K stratified samples of the sky integral per
//! collision (it falls as K grows; `mrpnn bench-sky` measures it against the path tracer).

use super::lights::{LightSlot, LightSlots, MAX_LIGHT_SLOTS};
use crate::RenderSettings;
use mrpnn_sky::Environment;

/// The sky slots for `k` directions (at most 15) of `environment`, stratified and shifted by
/// `shift` (two numbers in [0, 1)); none for a black sky.
pub fn sky_slots(environment: &Environment, k: u32, shift: [f32; 2]) -> LightSlots {
    let mut out = LightSlots::default();
    let k = k.min(MAX_LIGHT_SLOTS as u32 - 1);
    for (i, (d, pdf)) in environment
        .stratified_directions(k, shift)
        .into_iter()
        .enumerate()
    {
        let l = environment.radiance(d);
        out.slots[i + 1] = LightSlot {
            direction: d,
            intensity: l.map(|c| c / (std::f32::consts::PI * pdf)),
            ..Default::default()
        };
        out.sky_count = i as u32 + 1;
    }
    out
}

/// The Cranley-Patterson shift of the sky's stratified directions for a seed: seed 0 is a fixed
/// shift (renders are reproducible); the seeds walk the R2 sequence from it.
pub fn sky_shift(seed: u32) -> [f32; 2] {
    let (a1, a2) = (0.754_877_7f64, 0.569_840_3f64);
    let s = seed as f64;
    [
        (0.25 + a1 * s).fract() as f32,
        (0.625 + a2 * s).fract() as f32,
    ]
}

/// Sky directions the network predicts for under `settings` (0 for a dark sky).
pub fn sky_directions(settings: &RenderSettings) -> u32 {
    if settings.sky.is_dark() {
        0
    } else {
        settings.sky_directions.min(MAX_LIGHT_SLOTS as u32 - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mrpnn_sky::{EnvMap, luminance};

    /// Averaged over the slots, I_k * pi integrates the sky: for a constant sky the K-point
    /// estimate of the irradiance-like integral int L dl = 4 pi L is exact up to the map's
    /// row discretisation, whatever K.
    #[test]
    fn slot_intensities_estimate_the_sky_integral() {
        let env = Environment::new(EnvMap::constant([0.5, 0.7, 1.0]).unwrap(), 0.0);
        for k in [1u32, 4, 15] {
            let s = sky_slots(&env, k, [0.3, 0.7]);
            assert_eq!(s.sky_count, k);
            let mean: f32 = (1..=k as usize)
                .map(|i| luminance(s.slots[i].intensity) * std::f32::consts::PI)
                .sum::<f32>()
                / k as f32;
            let want = 4.0 * std::f32::consts::PI * luminance([0.5, 0.7, 1.0]);
            assert!((mean / want - 1.0).abs() < 0.05, "k {k}: {mean} vs {want}");
        }
        let black = Environment::new(EnvMap::constant([0.0; 3]).unwrap(), 0.0);
        assert_eq!(sky_slots(&black, 8, [0.0, 0.0]).sky_count, 0);
    }
}
