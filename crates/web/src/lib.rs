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

/// A render of [`render_frames`] and where its time went.
pub struct Rendered {
    /// The mean of the frames.
    pub image: Image,
    /// Weights, volume, kernels and features until the GPU finished them, ms.
    pub setup_ms: f64,
    /// The frames until their image was read back, ms.
    pub frames_ms: f64,
}

/// `frames` MRPNN frames of the default cloud under `settings` at `seed`, read back without
/// blocking (so that a page can await it). The setup's GPU work is awaited (a read-back) before
/// the frames start, so that each part's time is its own.
pub async fn render_frames(
    ctx: &GpuContext,
    settings: &RenderSettings,
    frames: u32,
    seed: u32,
) -> Result<Rendered, RenderError> {
    let t0 = web_time::Instant::now();
    let weights = mrpnn_nn::Weights::from_bytes(WEIGHTS)
        .map_err(|e| RenderError::InvalidParameter(format!("the shipped weights: {e}")))?;
    let grid = mrpnn_volume::load_source(&Scene::default_scene().volume.path)
        .map_err(|e| RenderError::InvalidParameter(e.to_string()))?;
    let mut renderer = Renderer::with_volume(ctx, &weights, Default::default(), &grid, settings)?;
    let mut progress = renderer.start_mrpnn(ctx, settings, seed)?;
    progress.image_async(ctx).await?;
    let t1 = web_time::Instant::now();
    renderer.advance_mrpnn(ctx, &mut progress, frames)?;
    let image = progress.image_async(ctx).await?;
    let ms = |a: web_time::Instant, b: web_time::Instant| (b - a).as_secs_f64() * 1e3;
    Ok(Rendered {
        image,
        setup_ms: ms(t0, t1),
        frames_ms: ms(t1, web_time::Instant::now()),
    })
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
            let ctx = mrpnn_render::GpuContext::for_page()
                .await
                .map_err(|e| JsValue::from_str(&e.to_string()))?;
            let (options, app) =
                mrpnn_viewer::web_app(super::WEIGHTS, ctx).map_err(|e| JsValue::from_str(&e))?;
            self.runner.start(canvas, options, app).await
        }

        /// The message of a panic that stopped the viewer, if one did.
        pub fn panic_message(&self) -> Option<String> {
            self.runner.panic_summary().map(|p| p.message())
        }
    }

    /// `frames` frames of the default cloud at `width` x `height` and `seed` on the page's own
    /// WebGPU device (no canvas): the mean image as linear RGB floats, row by row, then the
    /// setup's and the frames' ms, then the adapter's description.
    #[wasm_bindgen]
    pub async fn render_check(
        width: u32,
        height: u32,
        frames: u32,
        seed: u32,
    ) -> Result<js_sys::Array, JsValue> {
        let fail = |e: mrpnn_render::RenderError| JsValue::from_str(&e.to_string());
        let ctx = mrpnn_render::GpuContext::for_page().await.map_err(fail)?;
        let settings = super::check_settings(width, height);
        let r = super::render_frames(&ctx, &settings, frames, seed)
            .await
            .map_err(fail)?;
        let pixels: Vec<f32> = r.image.pixels.into_iter().flatten().collect();
        let out = js_sys::Array::new();
        out.push(&js_sys::Float32Array::from(&pixels[..]));
        out.push(&JsValue::from_f64(r.setup_ms));
        out.push(&JsValue::from_f64(r.frames_ms));
        out.push(&JsValue::from_str(&ctx.describe()));
        Ok(out)
    }
}
