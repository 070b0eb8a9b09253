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

/// How far (degrees) a sun the sky follows may move from where it was when the sky's
/// directions were drawn before they are drawn again: within it the slots keep their
/// directions (and their transmittance fields) and are reweighted by [`SkyDraw::slots`].
pub const REDRAW_DEGREES: f32 = 20.0;

/// K directions drawn from one sky's distribution (stratified), each with the pdf it was drawn
/// with. When a sky that follows the sun (the daylight sky) moves with it, the directions are
/// kept and each slot's intensity becomes L_new(l_k) / (pi p_drawn(l_k)): importance sampling
/// by the distribution at the drawing, still unbiased for the new sky (p_drawn > 0 wherever the
/// sky is lit), a little noisier the farther the sun has gone, so that a sun move rebuilds the
/// sun's fields alone. Past [`REDRAW_DEGREES`] the directions are drawn again.
#[derive(Clone, Debug)]
pub struct SkyDraw {
    /// What they were drawn for: the sky less its sun, K and the seed (a hash).
    key: u64,
    /// The unit direction toward the sun the sky followed then (none for a sky that does not
    /// follow the sun).
    sun: Option<[f32; 3]>,
    /// Each direction (unit) and its pdf then, per steradian.
    directions: Vec<([f32; 3], f32)>,
}

impl SkyDraw {
    /// Draws `k` directions (at most 15) of `environment`, stratified and shifted by `shift`
    /// (two numbers in [0, 1)); none for a black sky or `k` 0. `key` names the sky less its
    /// sun, K and the seed; `sun` is the sun the sky follows, if it does.
    pub fn new(
        environment: &Environment,
        k: u32,
        shift: [f32; 2],
        key: u64,
        sun: Option<[f32; 3]>,
    ) -> SkyDraw {
        let k = k.min(MAX_LIGHT_SLOTS as u32 - 1);
        let directions = match k {
            0 => Vec::new(),
            _ => environment.stratified_directions(k, shift),
        };
        SkyDraw {
            key,
            sun,
            directions,
        }
    }

    /// Whether these directions serve the sky `key` under `sun` (see [`REDRAW_DEGREES`]).
    pub fn serves(&self, key: u64, sun: Option<[f32; 3]>) -> bool {
        let near = |a: [f32; 3], b: [f32; 3]| {
            let cos = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]).clamp(-1.0, 1.0);
            cos.acos().to_degrees() <= REDRAW_DEGREES
        };
        self.key == key
            && match (self.sun, sun) {
                (None, None) => true,
                (Some(a), Some(b)) => near(a, b),
                _ => false,
            }
    }

    /// The sky slots for `environment` (the sky as it is now): slot k's direction l_k and
    /// intensity L(l_k) / (pi p(l_k)), p the pdf it was drawn with.
    pub fn slots(&self, environment: &Environment) -> LightSlots {
        let mut out = LightSlots::default();
        for (i, &(d, pdf)) in self.directions.iter().enumerate() {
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
            let s = SkyDraw::new(&env, k, [0.3, 0.7], 0, None).slots(&env);
            assert_eq!(s.sky_count, k);
            let mean: f32 = (1..=k as usize)
                .map(|i| luminance(s.slots[i].intensity) * std::f32::consts::PI)
                .sum::<f32>()
                / k as f32;
            let want = 4.0 * std::f32::consts::PI * luminance([0.5, 0.7, 1.0]);
            assert!((mean / want - 1.0).abs() < 0.05, "k {k}: {mean} vs {want}");
        }
        let black = Environment::new(EnvMap::constant([0.0; 3]).unwrap(), 0.0);
        let none = SkyDraw::new(&black, 8, [0.0, 0.0], 0, None);
        assert_eq!(none.slots(&black).sky_count, 0);
    }
    fn daylight(sun_degrees_from_zenith: f32) -> (Environment, [f32; 3]) {
        let a = sun_degrees_from_zenith.to_radians();
        let sun = [a.sin(), a.cos(), 0.0];
        let sky = mrpnn_sky::Sky {
            source: mrpnn_sky::SkySource::Daylight { turbidity: 3.0 },
            intensity: 1.0,
            rotation_degrees: 0.0,
        };
        (sky.environment(sun).unwrap(), sun)
    }

    /// The mean over `shifts` R2 shifts of the K-point estimate of int L(l) max(l . n, 0) dl
    /// (luminance; the irradiance of a surface facing n).
    fn mean_irradiance(env: &Environment, drawn: &Environment, n: [f32; 3], shifts: u32) -> f64 {
        let k = 8;
        let mut sum = 0.0f64;
        for seed in 0..shifts {
            let s = SkyDraw::new(drawn, k, sky_shift(seed), 0, None).slots(env);
            sum += (1..=k as usize)
                .map(|i| {
                    let (d, l) = (s.slots[i].direction, s.slots[i].intensity);
                    let cos = (d[0] * n[0] + d[1] * n[1] + d[2] * n[2]).max(0.0);
                    (luminance(l) * cos * std::f32::consts::PI) as f64
                })
                .sum::<f64>()
                / k as f64;
        }
        sum / shifts as f64
    }

    /// Directions drawn for the daylight sky under one sun and reweighted for a sun moved
    /// REDRAW_DEGREES away still estimate the new sky: the irradiance of surfaces facing
    /// toward and away from the sun and up, averaged over many shifts, as the directions drawn
    /// for the new sky itself give it (2048 shifts of 8 stratified directions put the means'
    /// own noise under a third of the 2% asked), while the old sky's differs by more.
    #[test]
    fn kept_directions_reweighted_estimate_the_moved_sky() {
        let (old, _) = daylight(30.0);
        let (new, _) = daylight(30.0 + REDRAW_DEGREES);
        let mut moved = 0.0f64;
        for n in [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
            let own = mean_irradiance(&new, &new, n, 2048);
            let kept = mean_irradiance(&new, &old, n, 2048);
            assert!(
                (kept / own - 1.0).abs() < 0.02,
                "n {n:?}: kept {kept} vs own {own}"
            );
            let stale = mean_irradiance(&old, &old, n, 2048);
            moved = moved.max((stale / own - 1.0).abs());
        }
        // The test can tell the two skies apart.
        assert!(moved > 0.06, "the old sky is within {moved} of the new one");
    }

    /// The directions serve their sky while its sun stays within REDRAW_DEGREES, and never
    /// another sky (key) or a sky that stopped following the sun.
    #[test]
    fn directions_are_drawn_again_past_the_limit_or_for_another_sky() {
        let (env, sun) = daylight(30.0);
        let draw = SkyDraw::new(&env, 8, [0.25, 0.5], 7, Some(sun));
        let (_, near) = daylight(30.0 + REDRAW_DEGREES - 1.0);
        let (_, far) = daylight(30.0 + REDRAW_DEGREES + 1.0);
        assert!(draw.serves(7, Some(sun)));
        assert!(draw.serves(7, Some(near)));
        assert!(!draw.serves(7, Some(far)));
        assert!(!draw.serves(8, Some(sun)));
        assert!(!draw.serves(7, None));
    }
}
