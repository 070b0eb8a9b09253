//! How the render reaches the screen. Natively egui draws with wgpu on the renderer's device and
//! shows the viewport texture itself. In a page egui draws with WebGL (headless Chromium's
//! SwiftShader cannot present a WebGPU canvas: its GPU process fails to make the swap chain's
//! shared image), so the viewport texture is copied back after each refresh that drew it and
//! shown as an egui texture once the copy arrives.

use eframe::egui;
use eframe::egui_wgpu::wgpu;
use mrpnn_imaging::ToneMap;
use mrpnn_render::GpuContext;
use mrpnn_render::display::tonemap::View;
use std::sync::{Arc, Mutex};

/// The render's texture as egui sees it.
pub(crate) enum Shown {
    /// The viewport texture, registered with egui's wgpu renderer.
    Native(egui::TextureId),
    /// A copy of it, read back.
    ReadBack(ReadBack),
}

impl Shown {
    /// The texture egui draws.
    pub(crate) fn id(&self) -> egui::TextureId {
        match self {
            Shown::Native(id) => *id,
            Shown::ReadBack(r) => r.handle.id(),
        }
    }
}

/// A copy of the viewport texture on its way to the host.
struct Pending {
    buffer: wgpu::Buffer,
    size: (u32, u32),
    row_bytes: u32,
    done: Arc<Mutex<Option<bool>>>,
}

/// What a drawing of the viewport texture showed: its frames, size and display settings. A
/// copy is made only when it changed, so that an idle page reads nothing back.
pub(crate) type Drawn = (u32, (u32, u32), u32, ToneMap, View);

/// The egui texture showing the last copy, the copy under way, and what the last copy showed.
pub(crate) struct ReadBack {
    handle: egui::TextureHandle,
    pending: Option<Pending>,
    copied: Option<Drawn>,
}

impl ReadBack {
    /// A black texture until the first copy arrives.
    pub(crate) fn new(egui_ctx: &egui::Context) -> ReadBack {
        let image = egui::ColorImage::new([1, 1], vec![egui::Color32::BLACK]);
        ReadBack {
            handle: egui_ctx.load_texture("render", image, egui::TextureOptions::LINEAR),
            pending: None,
            copied: None,
        }
    }

    /// Whether a copy is under way (the page must keep refreshing to see it arrive).
    pub(crate) fn waiting(&self) -> bool {
        self.pending.is_some()
    }

    /// Shows the copy under way if it has arrived; else, with none under way and the texture
    /// showing something new (`drawn`), starts one of `texture` (RGBA8).
    pub(crate) fn update(&mut self, ctx: &GpuContext, texture: &wgpu::Texture, drawn: Drawn) {
        if let Some(p) = &self.pending {
            let ready = *p.done.lock().unwrap_or_else(|e| e.into_inner());
            match ready {
                None => return,
                Some(true) => {
                    let mapped = p.buffer.slice(..).get_mapped_range();
                    if let Ok(bytes) = mapped {
                        let (w, h) = p.size;
                        let rows: Vec<u8> = bytes
                            .chunks_exact(p.row_bytes as usize)
                            .take(h as usize)
                            .flat_map(|r| r[..4 * w as usize].iter().copied())
                            .collect();
                        let image = egui::ColorImage::from_rgba_unmultiplied(
                            [w as usize, h as usize],
                            &rows,
                        );
                        self.handle.set(image, egui::TextureOptions::LINEAR);
                    }
                    p.buffer.unmap();
                }
                Some(false) => {}
            }
            self.pending = None;
        }
        if self.copied == Some(drawn) {
            return;
        }
        self.copied = Some(drawn);
        let size = drawn.1;
        let row_bytes = (4 * size.0).div_ceil(256) * 256;
        let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("viewport read-back"),
            size: row_bytes as u64 * size.1 as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        enc.copy_texture_to_buffer(
            texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row_bytes),
                    rows_per_image: Some(size.1),
                },
            },
            wgpu::Extent3d {
                width: size.0,
                height: size.1,
                depth_or_array_layers: 1,
            },
        );
        ctx.queue.submit([enc.finish()]);
        let done = Arc::new(Mutex::new(None));
        let flag = done.clone();
        buffer.slice(..).map_async(wgpu::MapMode::Read, move |r| {
            *flag.lock().unwrap_or_else(|e| e.into_inner()) = Some(r.is_ok());
        });
        self.pending = Some(Pending {
            buffer,
            size,
            row_bytes,
            done,
        });
    }
}
