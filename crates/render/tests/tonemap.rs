//! The display pass against its CPU twin (`Image::to_srgb8`).

use mrpnn_imaging::{Image, ToneMap};
use mrpnn_render::GpuContext;
use mrpnn_render::display::tonemap::{Tonemapper, View};
use wgpu::util::DeviceExt;

#[test]
fn tonemap_pass_matches_the_cpu_twin() {
    let Some(ctx) =
        mrpnn_testkit::gpu_or_skip("tonemap_pass_matches_the_cpu_twin", GpuContext::new())
    else {
        return;
    };
    let (w, h) = (24u32, 8u32);
    let mut img = Image::new(w, h);
    for (i, p) in img.pixels.iter_mut().enumerate() {
        let v = (i as f32 * 0.37).sin().abs() * 10f32.powf(i as f32 / 64.0 - 1.5);
        *p = [v, v * 0.5, v * 2.0];
    }
    img.pixels[5] = [f32::NAN, 1.0, f32::INFINITY];
    let data: Vec<[f32; 4]> = img.pixels.iter().map(|p| [p[0], p[1], p[2], 0.0]).collect();
    let buf = ctx
        .device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: None,
            contents: bytemuck::cast_slice(&data),
            usage: wgpu::BufferUsages::STORAGE,
        });
    let tex = ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: None,
        size: wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8Unorm,
        usage: wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let view = tex.create_view(&Default::default());
    let tm = Tonemapper::new(&ctx).unwrap();
    let read = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: 256 * h as u64,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    for (tone_map, exposure) in [
        (ToneMap::AcesFitted, 0.0f32),
        (ToneMap::Clamp, 1.5),
        (ToneMap::AcesFitted, -2.0),
    ] {
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        tm.encode(
            &ctx,
            &mut enc,
            &buf,
            &buf,
            View::Image,
            (w, h),
            exposure,
            tone_map,
            &view,
        );
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &tex,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &read,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(256),
                    rows_per_image: Some(h),
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        ctx.queue.submit([enc.finish()]);
        read.slice(..).map_async(wgpu::MapMode::Read, |_| {});
        ctx.wait().unwrap();
        let gpu: Vec<u8> = {
            let m = read.slice(..).get_mapped_range().unwrap();
            m.chunks_exact(256)
                .flat_map(|row| row[..w as usize * 4].to_vec())
                .collect()
        };
        read.unmap();
        let cpu = img.to_srgb8(tone_map, exposure);
        let mut worst = 0i32;
        for i in 0..(w * h) as usize {
            for c in 0..3 {
                let d = (gpu[4 * i + c] as i32 - cpu[3 * i + c] as i32).abs();
                worst = worst.max(d);
            }
        }
        eprintln!("{tone_map:?} exposure {exposure}: max |GPU - CPU| = {worst} of 255");
        // Rounding: the GPU's unorm conversion may round where the CPU truncates x + 0.5.
        assert!(worst <= 1, "{tone_map:?}: {worst}");
    }
}
