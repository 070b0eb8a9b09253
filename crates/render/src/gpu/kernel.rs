//! Compute pipelines ([`Kernel`]): compiled from a composed module with explicit layouts, each
//! layout checked against the module's bindings by name and type, dispatched by invocation
//! count (the workgroup size comes from the shader) or indirectly. Buffer helpers and submits.

use super::bind::{Group, GroupLayout, MAX_GROUPS, check_bindings, declared_bindings};
use super::shader::Composed;
use crate::{GpuContext, RenderError};
use bytemuck::Pod;
use wgpu::util::DeviceExt;

/// A compute pipeline with its layouts and the workgroup size its shader declares.
#[derive(Clone, Debug)]
pub struct Kernel {
    label: String,
    pipeline: wgpu::ComputePipeline,
    workgroup_size: [u32; 3],
    layouts: [Option<&'static GroupLayout>; MAX_GROUPS],
}

/// How many workgroups a dispatch runs.
#[derive(Clone, Copy, Debug)]
pub enum Dispatch<'a> {
    /// Enough to cover these invocations (x, y, z).
    Covering([u32; 3]),
    /// Workgroup counts the GPU wrote at this byte offset of the buffer (an
    /// [`IndirectArgs`] there).
    Indirect(&'a wgpu::Buffer, u64),
}

/// The arguments of one indirect dispatch as the GPU writes them: workgroups along x, y, z.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct IndirectArgs {
    /// Workgroups along x, y and z.
    pub workgroups: [u32; 3],
}

/// Bytes of one [`IndirectArgs`].
pub const INDIRECT_ARGS_BYTES: u64 = std::mem::size_of::<IndirectArgs>() as u64;

impl Kernel {
    /// Records one dispatch in a compute pass of its own (with timestamp writes if given),
    /// each group at its role's index. The groups must be exactly the kernel's layouts.
    pub fn record(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        groups: &[&Group],
        dispatch: Dispatch,
        timestamps: Option<wgpu::ComputePassTimestampWrites>,
    ) {
        debug_assert!(
            groups.len() == self.layouts.iter().flatten().count()
                && groups
                    .iter()
                    .all(|g| self.layouts[g.layout.index() as usize] == Some(g.layout)),
            "{}: bound {:?}, the kernel takes {:?}",
            self.label,
            groups.iter().map(|g| g.layout.module).collect::<Vec<_>>(),
            self.layouts
                .iter()
                .flatten()
                .map(|l| l.module)
                .collect::<Vec<_>>()
        );
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(&self.label),
            timestamp_writes: timestamps,
        });
        pass.set_pipeline(&self.pipeline);
        for g in groups {
            pass.set_bind_group(g.layout.index(), &g.group, &[]);
        }
        match dispatch {
            Dispatch::Covering(invocations) => {
                let [x, y, z] = [0, 1, 2].map(|a| invocations[a].div_ceil(self.workgroup_size[a]));
                pass.dispatch_workgroups(x, y, z);
            }
            Dispatch::Indirect(args, offset) => pass.dispatch_workgroups_indirect(args, offset),
        }
    }

    /// Records one dispatch covering `invocations`, untimed.
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        groups: &[&Group],
        invocations: [u32; 3],
    ) {
        self.record(encoder, groups, Dispatch::Covering(invocations), None);
    }

    /// Invocations per workgroup along x (the shader's `@workgroup_size`).
    pub fn workgroup_width(&self) -> u32 {
        self.workgroup_size[0]
    }
}

impl GpuContext {
    /// Compiles entry point `entry` of `module` with `layouts` (each at its role's index),
    /// after checking each against the bindings the module declares (names, types, binding
    /// numbers) and that the entry point uses no group it is not given. Shader errors name the
    /// file and line.
    pub fn kernel(
        &self,
        module: &Composed,
        entry: &str,
        layouts: &[&'static GroupLayout],
    ) -> Result<Kernel, RenderError> {
        let label = format!("{}/{entry}", module.root);
        let (naga_module, info) = module.validate(module.capabilities())?;
        let (index, entry_point) = naga_module
            .entry_points
            .iter()
            .enumerate()
            .find(|(_, e)| e.name == entry)
            .ok_or_else(|| RenderError::Gpu(format!("{label}: no such entry point")))?;
        let declared = declared_bindings(&naga_module).map_err(RenderError::Gpu)?;
        let mut slots: [Option<&'static GroupLayout>; MAX_GROUPS] = [None; MAX_GROUPS];
        for layout in layouts {
            let i = layout.index() as usize;
            if let Some(other) = slots[i] {
                return Err(RenderError::Gpu(format!(
                    "{label}: {} and {} both take group {i}",
                    other.module, layout.module
                )));
            }
            check_bindings(&declared, layout, &module.label()).map_err(RenderError::Gpu)?;
            slots[i] = Some(layout);
        }
        let uses = info.get_entry_point(index);
        for (handle, var) in naga_module.global_variables.iter() {
            if let Some(b) = &var.binding
                && !uses[handle].is_empty()
                && slots.get(b.group as usize).copied().flatten().is_none()
            {
                return Err(RenderError::Gpu(format!(
                    "{label}: uses {} at @group({}), for which it is given no layout",
                    var.name.as_deref().unwrap_or("?"),
                    b.group
                )));
            }
        }
        let workgroup_size = entry_point.workgroup_size;
        let top = slots.iter().rposition(Option::is_some).map_or(0, |i| i + 1);
        let group_layouts: Vec<Option<wgpu::BindGroupLayout>> = slots[..top]
            .iter()
            .map(|l| l.map(|l| self.group_layout(l)))
            .collect();
        let layout_refs: Vec<Option<&wgpu::BindGroupLayout>> =
            group_layouts.iter().map(|l| l.as_ref()).collect();
        let (pipeline, error) =
            crate::platform::scoped(&self.device, wgpu::ErrorFilter::Validation, || {
                let pipeline_layout =
                    self.device
                        .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                            label: Some(&label),
                            bind_group_layouts: &layout_refs,
                            immediate_size: 0,
                        });
                let shader = self
                    .device
                    .create_shader_module(wgpu::ShaderModuleDescriptor {
                        label: Some(&label),
                        source: wgpu::ShaderSource::Wgsl(module.text.as_str().into()),
                    });
                self.device
                    .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                        label: Some(&label),
                        layout: Some(&pipeline_layout),
                        module: &shader,
                        entry_point: Some(entry),
                        compilation_options: Default::default(),
                        cache: None,
                    })
            });
        match error {
            Some(e) => Err(RenderError::Gpu(format!("{label}: {e:?}"))),
            None => Ok(Kernel {
                label,
                pipeline,
                workgroup_size,
                layouts: slots,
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
