//! The contract between a shader module's bindings and the host: each module's bind group is
//! a [`GroupLayout`] (its slots in binding order, numbered 0, 1, 2, ... by position), bind groups
//! are built from resources in that order ([`GpuContext::bind_group`]), and a test checks every
//! layout against the bindings naga reads from the module. Pipelines are [`Kernel`]s with
//! explicit layouts, dispatched by invocation count (the workgroup size comes from the shader).

use crate::{GpuContext, RenderError, shader};
use bytemuck::Pod;
use wgpu::util::DeviceExt;

/// What one binding is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    /// `texture_1d<f32>` (filterable).
    Texture1d,
    /// `texture_3d<f32>` (filterable).
    Texture3d,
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

/// One bind group of a shader module: which module declares it, at which group index, and its
/// slots in binding order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GroupLayout {
    /// The `shaders/` file stem that declares the bindings.
    pub module: &'static str,
    /// The `@group` index.
    pub group: u32,
    /// `@binding(i)` is `slots[i]`.
    pub slots: &'static [Slot],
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

impl GroupLayout {
    fn key(&self) -> (&'static str, u32) {
        (self.module, self.group)
    }

    fn entries(&self) -> Vec<wgpu::BindGroupLayoutEntry> {
        self.slots
            .iter()
            .enumerate()
            .map(|(i, s)| wgpu::BindGroupLayoutEntry {
                binding: i as u32,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: s.ty(),
                count: None,
            })
            .collect()
    }
}

/// A compute pipeline with its explicit layout and the workgroup size its shader declares.
#[derive(Clone, Debug)]
pub struct Kernel {
    pipeline: wgpu::ComputePipeline,
    workgroup_size: [u32; 3],
    groups: usize,
}

/// How many workgroups a dispatch runs.
#[derive(Clone, Copy, Debug)]
pub enum Dispatch<'a> {
    /// Enough to cover these invocations (x, y, z).
    Covering([u32; 3]),
    /// Workgroup counts the GPU wrote at this byte offset of the buffer.
    Indirect(&'a wgpu::Buffer, u64),
}

impl Kernel {
    /// Encodes one dispatch of enough workgroups to cover `invocations` (x, y, z), with
    /// `groups[i]` bound at group i (`None` where this entry point uses no group i).
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        groups: &[Option<&wgpu::BindGroup>],
        invocations: [u32; 3],
    ) {
        self.encode_timed(encoder, groups, Dispatch::Covering(invocations), None);
    }

    /// Encodes one indirect dispatch (workgroup counts at `offset` bytes into `args`), with
    /// `groups` as for [`Self::encode`].
    pub fn encode_indirect(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        groups: &[Option<&wgpu::BindGroup>],
        args: &wgpu::Buffer,
        offset: u64,
    ) {
        self.encode_timed(encoder, groups, Dispatch::Indirect(args, offset), None);
    }

    /// Encodes one dispatch in a pass of its own, writing timestamps at its start and end if
    /// asked.
    pub fn encode_timed(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        groups: &[Option<&wgpu::BindGroup>],
        dispatch: Dispatch,
        timestamps: Option<wgpu::ComputePassTimestampWrites>,
    ) {
        debug_assert_eq!(
            groups.len(),
            self.groups,
            "one entry per group of the layout"
        );
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: None,
            timestamp_writes: timestamps,
        });
        pass.set_pipeline(&self.pipeline);
        for (i, g) in groups.iter().enumerate() {
            if let Some(g) = g {
                pass.set_bind_group(i as u32, *g, &[]);
            }
        }
        match dispatch {
            Dispatch::Covering(invocations) => {
                let [x, y, z] = [0, 1, 2].map(|a| invocations[a].div_ceil(self.workgroup_size[a]));
                pass.dispatch_workgroups(x, y, z);
            }
            Dispatch::Indirect(args, offset) => pass.dispatch_workgroups_indirect(args, offset),
        }
    }

    /// Invocations per workgroup along x (the shader's `@workgroup_size`).
    pub fn workgroup_width(&self) -> u32 {
        self.workgroup_size[0]
    }
}

impl GpuContext {
    /// The device's bind group layout for `layout`, created once per context and shared.
    pub fn group_layout(&self, layout: &GroupLayout) -> wgpu::BindGroupLayout {
        let mut cache = self.layouts.lock().expect("layout cache");
        cache
            .entry(layout.key())
            .or_insert_with(|| {
                self.device
                    .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                        label: Some(layout.module),
                        entries: &layout.entries(),
                    })
            })
            .clone()
    }

    /// A bind group of `layout` with `resources` bound in binding order (one per slot).
    pub fn bind_group(
        &self,
        layout: &GroupLayout,
        resources: &[wgpu::BindingResource],
    ) -> wgpu::BindGroup {
        assert_eq!(
            resources.len(),
            layout.slots.len(),
            "{} group {}: one resource per slot",
            layout.module,
            layout.group
        );
        let entries: Vec<wgpu::BindGroupEntry> = resources
            .iter()
            .enumerate()
            .map(|(i, r)| wgpu::BindGroupEntry {
                binding: i as u32,
                resource: r.clone(),
            })
            .collect();
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(layout.module),
            layout: &self.group_layout(layout),
            entries: &entries,
        })
    }

    /// Compiles entry point `entry` of shader module `module` (composed with its imports) with
    /// `groups[i]` as its group i; shader errors name the file and line.
    pub fn kernel(
        &self,
        module: &str,
        entry: &str,
        groups: &[Option<&GroupLayout>],
    ) -> Result<Kernel, RenderError> {
        self.kernel_with(module, entry, groups, &[])
    }

    /// [`Self::kernel`] with import aliases (see [`shader::compose_with`]).
    pub fn kernel_with(
        &self,
        module: &str,
        entry: &str,
        groups: &[Option<&GroupLayout>],
        aliases: &[(&str, &str)],
    ) -> Result<Kernel, RenderError> {
        let label = format!("{module}/{entry}");
        let composed =
            shader::compose_with(module, aliases).map_err(|e| RenderError::Gpu(e.to_string()))?;
        let (naga_module, _) = composed
            .validate(composed.capabilities())
            .map_err(|e| RenderError::Gpu(e.to_string()))?;
        let workgroup_size = naga_module
            .entry_points
            .iter()
            .find(|e| e.name == entry)
            .ok_or_else(|| RenderError::Gpu(format!("{label}: no such entry point")))?
            .workgroup_size;
        let layouts: Vec<Option<wgpu::BindGroupLayout>> = groups
            .iter()
            .map(|g| g.map(|g| self.group_layout(g)))
            .collect();
        let layout_refs: Vec<Option<&wgpu::BindGroupLayout>> =
            layouts.iter().map(|l| l.as_ref()).collect();
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let pipeline_layout = self
            .device
            .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(&label),
                bind_group_layouts: &layout_refs,
                immediate_size: 0,
            });
        let shader = self
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(&label),
                source: wgpu::ShaderSource::Wgsl(composed.text.into()),
            });
        let pipeline = self
            .device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(&label),
                layout: Some(&pipeline_layout),
                module: &shader,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            });
        match pollster::block_on(scope.pop()) {
            Some(e) => Err(RenderError::Gpu(format!("{label}: {e:?}"))),
            None => Ok(Kernel {
                pipeline,
                workgroup_size,
                groups: groups.len(),
            }),
        }
    }

    /// A uniform buffer holding `value` (rewritable with `queue.write_buffer`).
    pub fn uniform<T: Pod>(&self, label: &str, value: &T) -> wgpu::Buffer {
        self.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytemuck::bytes_of(value),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            })
    }

    /// A storage buffer holding `bytes` (readable back and rewritable).
    pub fn storage(&self, label: &str, bytes: &[u8]) -> wgpu::Buffer {
        self.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes,
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST,
            })
    }

    /// A zeroed storage buffer of `bytes` bytes (readable back and rewritable).
    pub fn storage_zeroed(&self, label: &str, bytes: u64) -> wgpu::Buffer {
        self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: bytes,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    /// Submits `encoder`'s commands, turning validation errors into [`RenderError`]; `what`
    /// names the work in the message. Does not wait.
    pub fn submit(&self, what: &str, encoder: wgpu::CommandEncoder) -> Result<(), RenderError> {
        self.checked(what, || self.queue.submit([encoder.finish()]))
            .map(|_| ())
    }

    /// A new command encoder.
    pub fn encoder(&self) -> wgpu::CommandEncoder {
        self.device.create_command_encoder(&Default::default())
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use wgpu::naga;

    /// Checks `layout` against the bindings naga finds at its group in its module.
    pub(crate) fn check(layout: &GroupLayout) -> Result<(), String> {
        let composed = shader::compose(layout.module).map_err(|e| e.to_string())?;
        let (module, _) = composed
            .validate(composed.capabilities())
            .map_err(|e| e.to_string())?;
        let mut found: Vec<(u32, String, Slot)> = Vec::new();
        for (_, var) in module.global_variables.iter() {
            let Some(b) = &var.binding else { continue };
            if b.group != layout.group {
                continue;
            }
            let name = var.name.clone().unwrap_or_default();
            let slot = match (&module.types[var.ty].inner, var.space) {
                (naga::TypeInner::Image { dim, class, .. }, _) => match (dim, class) {
                    (naga::ImageDimension::D1, naga::ImageClass::Sampled { .. }) => Slot::Texture1d,
                    (naga::ImageDimension::D3, naga::ImageClass::Sampled { .. }) => Slot::Texture3d,
                    (naga::ImageDimension::D2, naga::ImageClass::Sampled { .. }) => Slot::Texture2d,
                    (
                        naga::ImageDimension::D3,
                        naga::ImageClass::Storage {
                            format: naga::StorageFormat::R32Float,
                            ..
                        },
                    ) => Slot::StorageTexture3dR32,
                    (
                        naga::ImageDimension::D2,
                        naga::ImageClass::Storage {
                            format: naga::StorageFormat::R32Float,
                            ..
                        },
                    ) => Slot::StorageTexture2dR32,
                    (
                        naga::ImageDimension::D2,
                        naga::ImageClass::Storage {
                            format: naga::StorageFormat::Rgba8Unorm,
                            ..
                        },
                    ) => Slot::StorageTexture2dRgba8,
                    (
                        naga::ImageDimension::D2,
                        naga::ImageClass::Storage {
                            format: naga::StorageFormat::Rgba32Float,
                            ..
                        },
                    ) => Slot::StorageTexture2dRgba32,
                    other => return Err(format!("{name}: unhandled image {other:?}")),
                },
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
            found.push((b.binding, name, slot));
        }
        found.sort_by_key(|f| f.0);
        let declared: Vec<(u32, Slot)> = found.iter().map(|f| (f.0, f.2)).collect();
        let expected: Vec<(u32, Slot)> = layout
            .slots
            .iter()
            .enumerate()
            .map(|(i, s)| (i as u32, *s))
            .collect();
        if declared != expected {
            return Err(format!(
                "shaders/{}.wgsl group {}: the shader declares {:?}, the host layout says {:?}",
                layout.module, layout.group, found, expected
            ));
        }
        Ok(())
    }

    #[test]
    fn every_group_layout_matches_its_shader() {
        let mut seen = std::collections::HashSet::new();
        for layout in crate::passes::GROUP_LAYOUTS {
            assert!(seen.insert(layout.key()), "{layout:?} is listed twice");
            check(layout).unwrap_or_else(|e| panic!("{e}"));
        }
    }

    #[test]
    fn a_wrong_layout_is_caught() {
        let wrong = GroupLayout {
            slots: &[
                Slot::Texture3d,
                Slot::Texture3d,
                Slot::Texture3d,
                Slot::Uniform,
            ],
            ..crate::volume::MEDIUM_GROUP
        };
        let e = check(&wrong).unwrap_err();
        assert!(e.contains("density_sampler"), "{e}");
    }
}
