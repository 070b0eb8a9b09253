//! One module per GPU pass: its bind group layouts and uniforms (the contract with its WGSL
//! file), its host code, and, for the deterministic passes, its plain-Rust twin.

/// `FromStr` and `Display` for a kernel option's enum from its variants' names (as the CLI
/// spells them): `option_names!(Lookups, "lookups", Exact => "exact", Filtered => "filtered")`.
macro_rules! option_names {
    ($ty:ident, $what:literal, $($variant:ident => $name:literal),+ $(,)?) => {
        impl std::str::FromStr for $ty {
            type Err = String;
            fn from_str(s: &str) -> Result<$ty, String> {
                match s {
                    $($name => Ok($ty::$variant),)+
                    _ => Err(format!(
                        "unknown {} {s:?}: one of {}",
                        $what,
                        [$($name),+].join(", ")
                    )),
                }
            }
        }

        impl std::fmt::Display for $ty {
            fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(match self {
                    $($ty::$variant => $name,)+
                })
            }
        }
    };
}

pub mod density_mips;
pub mod descriptor;
pub mod fma_peak;
pub mod label_walks;
pub mod mrpnn;
pub mod network;
pub mod path_trace;
pub mod phase_lut;
pub mod queue;
pub mod sky_light;
pub mod tonemap;
pub mod transmittance_fields;

use crate::bind::GroupLayout;

/// Floats per point-mode record and per network-mode input: the descriptor's features, then
/// (g, gamma, albedo) in and S_ms out, padded to a whole vec4.
pub const RECORD_STRIDE: usize = (mrpnn_nn::FEATURES + 3).div_ceil(4) * 4;

/// Every bind group layout of every shader module (the bindings test walks them all).
pub const GROUP_LAYOUTS: &[GroupLayout] = &[
    crate::volume::MEDIUM_GROUP,
    crate::environment::ENVIRONMENT_GROUP,
    density_mips::RESAMPLE_GROUP,
    density_mips::REDUCE_GROUP,
    transmittance_fields::TRANSMITTANCE_GROUP,
    phase_lut::PHASE_LUT_GROUP,
    descriptor::DESCRIPTOR_GROUP,
    descriptor::GATHER_GROUP,
    network::NETWORK_GROUP,
    network::NETWORK_TEXTURES_GROUP,
    network::NETWORK_HALF_GROUP,
    network::NETWORK_TEXTURES_HALF_GROUP,
    network::NETWORK_PASS_GROUP,
    mrpnn::TRACK_GROUP,
    mrpnn::RESOLVE_GROUP,
    queue::ARGS_GROUP,
    path_trace::PATH_TRACE_GROUP,
    label_walks::LABEL_WALKS_GROUP,
    label_walks::FIRST_COLLISIONS_GROUP,
    tonemap::TONEMAP_GROUP,
    fma_peak::FMA_GROUP,
];

#[cfg(test)]
mod tests {
    use crate::gpu_struct::check;

    /// Every struct that crosses to the GPU has the size and member offsets naga gives its
    /// WGSL twin.
    #[test]
    fn every_gpu_struct_matches_its_wgsl_twin() {
        let results = [
            check::<crate::volume::MediumParams>(),
            check::<crate::camera::ViewUniform>(),
            check::<crate::camera::LightingUniform>(),
            check::<super::density_mips::ResampleParams>(),
            check::<super::transmittance_fields::FieldParams>(),
            check::<crate::environment::EnvParams>(),
            check::<super::sky_light::LightSlot>(),
            check::<super::sky_light::LightSlots>(),
            check::<super::phase_lut::PhaseLutParams>(),
            check::<super::descriptor::StencilPoint>(),
            check::<super::queue::PointQuery>(),
            check::<super::queue::ChunkParams>(),
            check::<super::queue::ArgsParams>(),
            check::<super::descriptor::GatherParams>(),
            check::<super::network::NetworkParams>(),
            check::<super::mrpnn::FrameParams>(),
            check::<super::path_trace::PathTraceParams>(),
            check::<super::label_walks::LabelParams>(),
            check::<super::label_walks::WalkQuery>(),
            check::<super::label_walks::CollisionParams>(),
            check::<super::label_walks::CollisionRay>(),
            check::<super::tonemap::TonemapParams>(),
            check::<super::fma_peak::FmaParams>(),
        ];
        let errors: Vec<String> = results.into_iter().filter_map(Result::err).collect();
        assert!(errors.is_empty(), "{}", errors.join("\n"));
    }

    /// The check fails when the twins differ: here a Rust struct whose first two fields are
    /// swapped against `View` in camera.wgsl.
    #[test]
    fn a_reordered_field_is_caught() {
        #[repr(C)]
        #[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
        struct Swapped {
            width: u32,
            origin: [f32; 3],
            forward: [f32; 3],
            height: u32,
            right: [f32; 3],
            jitter: u32,
            up: [f32; 3],
            seed: u32,
        }
        crate::gpu_struct!(
            Swapped,
            "camera",
            "View",
            [width, origin, forward, height, right, jitter, up, seed]
        );
        let e = check::<Swapped>().unwrap_err();
        assert!(
            e.contains("field 0: Rust width at byte 0 (4 bytes), WGSL origin at byte 0 (12 bytes)"),
            "{e}"
        );
    }
}
