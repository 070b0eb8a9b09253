//! MRPNN in a browser tab. `new WebHandle().start(canvas)` (from `crates/web/index.html`) runs
//! the desktop viewer's app (`mrpnn_viewer::web_app`) on the page's WebGPU device, with the
//! shipped weights built in and the embedded default cloud; `render_check` (from
//! `crates/web/check.html`) renders the default cloud without a canvas and hands the image to
//! the page, which the browser test compares with the same render done natively
//! ([`render_frames`] on both sides). Built by `scripts/web.sh build`.

use mrpnn_imaging::Image;
use mrpnn_render::{GpuContext, RenderError, RenderSettings, Renderer};
use mrpnn_scene::Scene;

/// The shipped weights (assets/weights/), built into the module: a page fetches nothing else.
pub const WEIGHTS: &[u8] = include_bytes!("../../../assets/weights/mrpnn.safetensors");

/// The page check's settings: the embedded default scene at `width` x `height`.
pub fn check_settings(width: u32, height: u32) -> RenderSettings {
    let mut scene = Scene::default_scene();
    scene.camera.width = width;
    scene.camera.height = height;
    RenderSettings::from_scene(&scene)
}

/// `frames` MRPNN frames of the default cloud under `settings` at `seed`, read back without
/// blocking (so that a page can await it).
pub async fn render_frames(
    ctx: &GpuContext,
    settings: &RenderSettings,
    frames: u32,
    seed: u32,
) -> Result<Image, RenderError> {
    let weights = mrpnn_nn::Weights::from_bytes(WEIGHTS)
        .map_err(|e| RenderError::InvalidParameter(format!("the shipped weights: {e}")))?;
    let grid = mrpnn_volume::load_source(&Scene::default_scene().volume.path)
        .map_err(|e| RenderError::InvalidParameter(e.to_string()))?;
    let mut renderer = Renderer::with_volume(ctx, &weights, Default::default(), &grid, settings)?;
    let mut progress = renderer.start_mrpnn(ctx, settings, seed)?;
    renderer.advance_mrpnn(ctx, &mut progress, frames)?;
    progress.image_async(ctx).await
}

#[cfg(target_arch = "wasm32")]
mod page {
    use eframe::wasm_bindgen::{self, prelude::*};

    /// The page's handle on the running viewer.
    #[wasm_bindgen]
    pub struct WebHandle {
        runner: eframe::WebRunner,
    }

    #[wasm_bindgen]
    impl WebHandle {
        /// A viewer not yet started.
        #[wasm_bindgen(constructor)]
        #[allow(clippy::new_without_default)]
        pub fn new() -> WebHandle {
            WebHandle {
                runner: eframe::WebRunner::new(),
            }
        }

        /// Starts the viewer on `canvas`; rejects with the reason where it cannot (no WebGPU,
        /// an adapter without what the renderer needs, bad weights).
        pub async fn start(
            &self,
            canvas: eframe::web_sys::HtmlCanvasElement,
        ) -> Result<(), JsValue> {
            let (options, app) =
                mrpnn_viewer::web_app(super::WEIGHTS).map_err(|e| JsValue::from_str(&e))?;
            self.runner.start(canvas, options, app).await
        }

        /// The message of a panic that stopped the viewer, if one did.
        pub fn panic_message(&self) -> Option<String> {
            self.runner.panic_summary().map(|p| p.message())
        }
    }

    /// `frames` frames of the default cloud at `width` x `height` and `seed` on the page's own
    /// WebGPU device (no canvas): the mean image as linear RGB floats, row by row.
    #[wasm_bindgen]
    pub async fn render_check(
        width: u32,
        height: u32,
        frames: u32,
        seed: u32,
    ) -> Result<Vec<f32>, JsValue> {
        let fail = |e: mrpnn_render::RenderError| JsValue::from_str(&e.to_string());
        let ctx = mrpnn_render::GpuContext::for_page().await.map_err(fail)?;
        let settings = super::check_settings(width, height);
        let image = super::render_frames(&ctx, &settings, frames, seed)
            .await
            .map_err(fail)?;
        Ok(image.pixels.into_iter().flatten().collect())
    }
}
