//! The contract between a shader's bindings and the host, written once per bind group: a
//! [`bind_group!`] struct whose fields are the group's resources, named as the WGSL variables
//! are and in binding order (`@binding(i)` is the i-th field). The struct gives the group's
//! [`GroupLayout`] and, filled in by name, its bind group ([`GpuContext::group`]); every kernel
//! checks its module's bindings against the layouts it is given, names and types, when it is
//! compiled ([`check_bindings`]), so a binding renamed, added or swapped on one side fails there
//! and in the crate's contract test.
//!
//! A bind group index means the same in every kernel ([`Role`]): the kernel's own resources at
//! 0, then the medium, the features and the lights, which several kernels share.

use crate::{GpuContext, RenderError};

/// What one binding is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    /// `texture_1d<f32>` (filterable).
    Texture1d,
    /// `texture_3d<f32>` (filterable).
    Texture3d,
    /// `texture_3d<u32>`.
    Texture3dUint,
    /// `texture_2d<f32>` (filterable).
    Texture2d,
    /// A filtering `sampler`.
    Sampler,
    /// `texture_storage_3d<r32float, write>`.
    StorageTexture3dR32,
    /// `texture_storage_2d<r32float, write>`.
    StorageTexture2dR32,
    /// `texture_storage_2d<rgba8unorm, write>`.
    StorageTexture2dRgba8,
    /// `texture_storage_2d<rgba32float, write>`.
    StorageTexture2dRgba32,
    /// `var<uniform>`.
    Uniform,
    /// `var<storage, read>`.
    Storage,
    /// `var<storage, read_write>`.
    StorageReadWrite,
}

/// What a bind group holds, which fixes its `@group` index in every kernel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Role {
    /// The kernel's own uniforms, inputs and outputs (every kernel has one).
    Pass,
    /// The medium the Monte Carlo kernels track through (`shaders/shared/medium.wgsl`).
    Medium,
    /// The precomputed features the descriptor reads (`shaders/mrpnn/descriptor.wgsl`).
    Features,
    /// The environment map and the light slots (`shaders/shared/lights.wgsl`).
    Lights,
    /// The network's weights (the generated network modules). The network pass binds no
    /// medium, so the weights take the medium's index there.
    Weights,
}

/// Most bind groups a kernel binds (WebGPU's default `maxBindGroups`).
pub const MAX_GROUPS: usize = 4;

impl Role {
    /// The `@group` index of this role.
    pub const fn index(self) -> u32 {
        match self {
            Role::Pass => 0,
            Role::Medium | Role::Weights => 1,
            Role::Features => 2,
            Role::Lights => 3,
        }
    }
}

/// One bind group's layout: the module that declares it, its role, and its slots (WGSL
/// variable name and type) in binding order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GroupLayout {
    /// The module (a `shaders/` path without `.wgsl`, or a generated module) that declares
    /// the bindings.
    pub module: &'static str,
    /// What the group holds (its `@group` index).
    pub role: Role,
    /// `@binding(i)` is `slots[i]`: the variable's name and type.
    pub slots: &'static [(&'static str, Slot)],
}

impl GroupLayout {
    /// The `@group` index.
    pub fn index(&self) -> u32 {
        self.role.index()
    }

    fn entries(&self) -> Vec<wgpu::BindGroupLayoutEntry> {
        self.slots
            .iter()
            .enumerate()
            .map(|(i, (_, s))| wgpu::BindGroupLayoutEntry {
                binding: i as u32,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: s.ty(),
                count: None,
            })
            .collect()
    }
}

impl Slot {
    fn ty(self) -> wgpu::BindingType {
        use wgpu::{BindingType as B, StorageTextureAccess, TextureFormat, TextureViewDimension};
        let texture = |dim| B::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: true },
            view_dimension: dim,
            multisampled: false,
        };
        let storage_texture = |dim, format| B::StorageTexture {
            access: StorageTextureAccess::WriteOnly,
            format,
            view_dimension: dim,
        };
        let buffer = |ty| B::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        };
        match self {
            Slot::Texture1d => texture(TextureViewDimension::D1),
            Slot::Texture3d => texture(TextureViewDimension::D3),
            Slot::Texture3dUint => B::Texture {
                sample_type: wgpu::TextureSampleType::Uint,
                view_dimension: TextureViewDimension::D3,
                multisampled: false,
            },
            Slot::Texture2d => texture(TextureViewDimension::D2),
            Slot::Sampler => B::Sampler(wgpu::SamplerBindingType::Filtering),
            Slot::StorageTexture3dR32 => {
                storage_texture(TextureViewDimension::D3, TextureFormat::R32Float)
            }
            Slot::StorageTexture2dR32 => {
                storage_texture(TextureViewDimension::D2, TextureFormat::R32Float)
            }
            Slot::StorageTexture2dRgba8 => {
                storage_texture(TextureViewDimension::D2, TextureFormat::Rgba8Unorm)
            }
            Slot::StorageTexture2dRgba32 => {
                storage_texture(TextureViewDimension::D2, TextureFormat::Rgba32Float)
            }
            Slot::Uniform => buffer(wgpu::BufferBindingType::Uniform),
            Slot::Storage => buffer(wgpu::BufferBindingType::Storage { read_only: true }),
            Slot::StorageReadWrite => buffer(wgpu::BufferBindingType::Storage { read_only: false }),
        }
    }
}

/// A group's resources by name (a [`bind_group!`] struct).
pub trait Bindings<'a> {
    /// The group's layout.
    fn layout() -> &'static GroupLayout;
    /// The resources in binding order.
    fn resources(&self) -> Vec<wgpu::BindingResource<'a>>;
}

/// A resource a slot takes: a whole buffer, a texture view or a sampler.
pub trait IntoBinding<'a> {
    /// As a binding resource.
    fn binding(self) -> wgpu::BindingResource<'a>;
}

impl<'a> IntoBinding<'a> for &'a wgpu::Buffer {
    fn binding(self) -> wgpu::BindingResource<'a> {
        self.as_entire_binding()
    }
}

impl<'a> IntoBinding<'a> for &'a wgpu::TextureView {
    fn binding(self) -> wgpu::BindingResource<'a> {
        wgpu::BindingResource::TextureView(self)
    }
}

impl<'a> IntoBinding<'a> for &'a wgpu::Sampler {
    fn binding(self) -> wgpu::BindingResource<'a> {
        wgpu::BindingResource::Sampler(self)
    }
}

/// The Rust type a slot of [`bind_group!`] takes.
macro_rules! slot_resource {
    (Uniform, $a:lifetime) => { &$a wgpu::Buffer };
    (Storage, $a:lifetime) => { &$a wgpu::Buffer };
    (StorageReadWrite, $a:lifetime) => { &$a wgpu::Buffer };
    (Sampler, $a:lifetime) => { &$a wgpu::Sampler };
    ($texture:ident, $a:lifetime) => { &$a wgpu::TextureView };
}
pub(crate) use slot_resource;

/// Declares a bind group once: a struct of its resources named as the WGSL variables, in
/// binding order, with the module that declares them and the group's [`Role`]:
///
/// ```ignore
/// bind_group! {
///     /// Group doc.
///     pub struct FmaBindings in "bench/fma_peak" as Pass {
///         /// Field doc.
///         params: Uniform,
///         /// Field doc.
///         sink: StorageReadWrite,
///     }
/// }
/// ```
macro_rules! bind_group {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident in $module:literal as $role:ident {
            $( $(#[$field_meta:meta])* $field:ident : $slot:ident ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        $vis struct $name<'a> {
            $( $(#[$field_meta])* pub $field: $crate::gpu::bind::slot_resource!($slot, 'a), )+
        }

        impl<'a> $crate::gpu::bind::Bindings<'a> for $name<'a> {
            fn layout() -> &'static $crate::gpu::bind::GroupLayout {
                static LAYOUT: $crate::gpu::bind::GroupLayout = $crate::gpu::bind::GroupLayout {
                    module: $module,
                    role: $crate::gpu::bind::Role::$role,
                    slots: &[$( (stringify!($field), $crate::gpu::bind::Slot::$slot) ),+],
                };
                &LAYOUT
            }

            fn resources(&self) -> Vec<wgpu::BindingResource<'a>> {
                vec![$( $crate::gpu::bind::IntoBinding::binding(self.$field) ),+]
            }
        }
    };
}
pub(crate) use bind_group;

/// A bind group and the layout it was made for (so a kernel binds it at its role's index).
#[derive(Clone, Debug)]
pub struct Group {
    pub(crate) group: wgpu::BindGroup,
    pub(crate) layout: &'static GroupLayout,
}

impl Group {
    /// The layout it was made for.
    pub fn layout(&self) -> &'static GroupLayout {
        self.layout
    }
}

impl GpuContext {
    /// The device's bind group layout for `layout`, created once per context and shared.
    pub fn group_layout(&self, layout: &'static GroupLayout) -> wgpu::BindGroupLayout {
        let mut cache = self.layouts.lock().expect("layout cache");
        cache
            .entry((layout.module, layout.role))
            .or_insert_with(|| {
                self.device
                    .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                        label: Some(layout.module),
                        entries: &layout.entries(),
                    })
            })
            .clone()
    }

    /// The bind group of `bindings`.
    pub fn group<'a, B: Bindings<'a>>(&self, bindings: B) -> Group {
        let layout = B::layout();
        let entries: Vec<wgpu::BindGroupEntry> = bindings
            .resources()
            .into_iter()
            .enumerate()
            .map(|(i, resource)| wgpu::BindGroupEntry {
                binding: i as u32,
                resource,
            })
            .collect();
        Group {
            group: self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(layout.module),
                layout: &self.group_layout(layout),
                entries: &entries,
            }),
            layout,
        }
    }
}

/// One binding a module declares: group, binding, variable name and type.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Declared {
    /// `@group`.
    pub group: u32,
    /// `@binding`.
    pub binding: u32,
    /// The variable's name.
    pub name: String,
    /// Its type.
    pub slot: Slot,
}

/// Every binding `module` declares, by naga reflection, sorted by group and binding.
pub fn declared_bindings(module: &naga::Module) -> Result<Vec<Declared>, String> {
    let mut found = Vec::new();
    for (_, var) in module.global_variables.iter() {
        let Some(b) = &var.binding else { continue };
        let name = var.name.clone().unwrap_or_default();
        let slot = match (&module.types[var.ty].inner, var.space) {
            (naga::TypeInner::Image { dim, class, .. }, _) => {
                use naga::{ImageClass as C, ImageDimension as D, StorageFormat as F};
                match (dim, class) {
                    (D::D1, C::Sampled { .. }) => Slot::Texture1d,
                    (D::D3, C::Sampled { kind, .. }) if *kind == naga::ScalarKind::Uint => {
                        Slot::Texture3dUint
                    }
                    (D::D3, C::Sampled { .. }) => Slot::Texture3d,
                    (D::D2, C::Sampled { .. }) => Slot::Texture2d,
                    (D::D3, C::Storage { format, .. }) if *format == F::R32Float => {
                        Slot::StorageTexture3dR32
                    }
                    (D::D2, C::Storage { format, .. }) => match format {
                        F::R32Float => Slot::StorageTexture2dR32,
                        F::Rgba8Unorm => Slot::StorageTexture2dRgba8,
                        F::Rgba32Float => Slot::StorageTexture2dRgba32,
                        other => return Err(format!("{name}: unhandled storage format {other:?}")),
                    },
                    other => return Err(format!("{name}: unhandled image {other:?}")),
                }
            }
            (naga::TypeInner::Sampler { .. }, _) => Slot::Sampler,
            (_, naga::AddressSpace::Uniform) => Slot::Uniform,
            (_, naga::AddressSpace::Storage { access }) => {
                if access.contains(naga::StorageAccess::STORE) {
                    Slot::StorageReadWrite
                } else {
                    Slot::Storage
                }
            }
            (_, space) => return Err(format!("{name}: unhandled space {space:?}")),
        };
        found.push(Declared {
            group: b.group,
            binding: b.binding,
            name,
            slot,
        });
    }
    found.sort_by_key(|d| (d.group, d.binding));
    Ok(found)
}

/// Checks that `declared` (a module's bindings) holds exactly `layout`'s slots at its group:
/// the same names and types at the same binding numbers. `file` names the module in errors.
pub fn check_bindings(
    declared: &[Declared],
    layout: &GroupLayout,
    file: &str,
) -> Result<(), String> {
    let at: Vec<(u32, &str, Slot)> = declared
        .iter()
        .filter(|d| d.group == layout.index())
        .map(|d| (d.binding, d.name.as_str(), d.slot))
        .collect();
    let want: Vec<(u32, &str, Slot)> = layout
        .slots
        .iter()
        .enumerate()
        .map(|(i, (name, slot))| (i as u32, *name, *slot))
        .collect();
    if at == want {
        return Ok(());
    }
    let show = |v: &[(u32, &str, Slot)]| {
        v.iter()
            .map(|(b, n, s)| format!("{b}: {n} ({s:?})"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    Err(format!(
        "{file} @group({}) ({:?}, declared in {}): the shader binds [{}], the host's layout \
         [{}]",
        layout.index(),
        layout.role,
        layout.module,
        show(&at),
        show(&want)
    ))
}

impl From<crate::gpu::shader::ShaderError> for RenderError {
    fn from(e: crate::gpu::shader::ShaderError) -> RenderError {
        RenderError::Gpu(e.to_string())
    }
}
