//! Training labels of algorithm.md section 7 on the GPU (`shaders/labels/label_walks.wgsl`):
//! random walks from a point with per-collision-order sums, and the first collisions of given
//! rays (`shaders/labels/first_collisions.wgsl`, where gen-data puts its points). Same medium
//! code (`shaders/shared/medium.wgsl`) as the path tracer.

use crate::gpu::bind::{Bindings, Group, bind_group};
use crate::gpu::kernel::Kernel;
use crate::gpu::readback;
use crate::shared::counters::{WORK_COUNTER_BYTES, WorkCounter, WorkCounts};
use crate::shared::medium::MediumBindings;
use crate::{GpuContext, GpuScene, RenderError, wgsl};
use bytemuck::{Pod, Zeroable};

bind_group! {
    /// The label walks' own bindings (`labels/label_walks.wgsl`).
    pub struct LabelWalksBindings in "labels/label_walks" as Pass {
        /// [`LabelParams`].
        params: Uniform,
        /// The queries.
        queries: Storage,
        /// Per invocation, its walks' sums per collision order.
        orders: StorageReadWrite,
        /// Per invocation, the sum and sum of squares of its walks' totals.
        moments: StorageReadWrite,
        /// The work counters ([`WorkCounter`]).
        stats: StorageReadWrite,
    }
}

bind_group! {
    /// The first-collision pass's own bindings (`labels/first_collisions.wgsl`).
    pub struct FirstCollisionsBindings in "labels/first_collisions" as Pass {
        /// [`CollisionParams`].
        params: Uniform,
        /// The rays.
        rays: Storage,
        /// Per ray, the distance to its first collision (-1: none).
        hits: StorageReadWrite,
    }
}

/// One label query: a point, its view direction and the phase asymmetry.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct WalkQuery {
    /// The point u (unit-cube world units).
    pub u: [f32; 3],
    /// HG asymmetry g.
    pub g: f32,
    /// Unit view direction omega (camera to medium).
    pub omega: [f32; 3],
    /// Stable index: selects the query's random stream, whatever the batching.
    pub id: u32,
}

/// A ray for [`LabelWalker::first_collisions`].
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct CollisionRay {
    /// Ray origin.
    pub origin: [f32; 3],
    /// Stable index (random stream).
    pub id: u32,
    /// Unit direction.
    pub direction: [f32; 3],
    /// Padding.
    pub _pad: u32,
}

crate::gpu_struct!(
    WalkQuery,
    "labels/label_walks",
    "WalkQuery",
    [u, g, omega, id]
);
crate::gpu_struct!(
    CollisionRay,
    "labels/first_collisions",
    "Ray",
    [origin, id, direction]
);

/// Uniforms of `label_walks.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct LabelParams {
    /// Unit vector toward the sun.
    pub sun_dir: [f32; 3],
    /// Queries in the dispatch.
    pub count: u32,
    /// Invocations per query.
    pub threads_per_query: u32,
    /// Walks per invocation.
    pub walks_per_thread: u32,
    /// Collision orders kept per walk.
    pub max_orders: u32,
    /// Seed of the random streams.
    pub seed: u32,
    /// Throughput factor per collision.
    pub walk_albedo: f32,
    /// Padding.
    pub _pad: [u32; 3],
}

crate::gpu_struct!(
    LabelParams,
    "labels/label_walks",
    "LabelParams",
    [
        sun_dir,
        count,
        threads_per_query,
        walks_per_thread,
        max_orders,
        seed,
        walk_albedo
    ]
);

/// Uniforms of `first_collisions.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct CollisionParams {
    /// Rays in the dispatch.
    pub count: u32,
    /// Seed of the random streams.
    pub seed: u32,
    /// Padding.
    pub _pad: [u32; 2],
}

crate::gpu_struct!(
    CollisionParams,
    "labels/first_collisions",
    "CollisionParams",
    [count, seed]
);

/// How labels are estimated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WalkSettings {
    /// Unit vector toward the sun.
    pub sun_direction: [f32; 3],
    /// Extinction per unit density (eps).
    pub density_scale: f32,
    /// Walks per query (rounded up to a multiple of the walks per invocation).
    pub walks: u32,
    /// Collision orders kept, i.e. the bounce cap (the authors: 512).
    pub max_orders: u32,
    /// Throughput factor per collision; 1 gives per-order sums valid for every albedo.
    pub walk_albedo: f32,
    /// Seed of the random streams.
    pub seed: u32,
}

/// Work counters of a label batch.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WalkStats {
    /// Walks run.
    pub walks: u64,
    /// Collisions (scattering vertices) over all walks.
    pub collisions: u64,
    /// Density lookups.
    pub lookups: u64,
    /// Walks stopped by the bounce cap (their higher orders are dropped).
    pub bounce_capped: u64,
    /// Tracked rays stopped by the step cap (should be 0).
    pub step_capped: u64,
}

impl std::ops::AddAssign for WalkStats {
    fn add_assign(&mut self, o: WalkStats) {
        self.walks += o.walks;
        self.collisions += o.collisions;
        self.lookups += o.lookups;
        self.bounce_capped += o.bounce_capped;
        self.step_capped += o.step_capped;
    }
}

/// The label estimate at one query.
#[derive(Clone, Debug, PartialEq)]
pub struct PointLabel {
    /// Mean contribution of collision order k+1 over the walks (`orders[0]` = first collision
    /// after u); with walk albedo 1 these are the c_k of algorithm.md section 7.
    pub orders: Vec<f32>,
    /// Mean of the walk totals: the label at the walk albedo.
    pub mean: f32,
    /// Standard error of `mean` (from the walks' sample variance).
    pub std_error: f32,
    /// Walks averaged.
    pub walks: u32,
}

impl PointLabel {
    /// S_ms at albedo `a` from the per-order sums: sum over k of a^k c_k (valid when the walks
    /// ran at walk albedo 1).
    pub fn s_ms(&self, a: f32) -> f32 {
        let mut w = 1.0f64;
        let mut s = 0.0f64;
        for &c in &self.orders {
            w *= a as f64;
            s += w * c as f64;
        }
        s as f32
    }
}

/// Walks per invocation: one, as the path tracer runs one path per invocation. On lavapipe
/// (Mesa 22.3) a loop over walks in one invocation returned wrong later walks in dense media:
/// at 32 walks per invocation, the labels of the default cloud at density 128 came out 11%
/// below the finite-differenced path-traced renders (mean z^2 4.6 over 54 pixels), and at
/// density 24 they agreed (`labels_match_path_traced_renders_in_dense_media`). Every data set
/// made before 2026-12-21 has that bias where the walks are long.
const WALKS_PER_THREAD: u32 = 1;

/// The label kernels.
pub struct LabelWalker {
    walks: Kernel,
    first: Kernel,
}

impl LabelWalker {
    /// Compiles the two kernels.
    pub fn new(ctx: &GpuContext) -> Result<LabelWalker, RenderError> {
        let kernel = |module: &str, io| {
            ctx.kernel(
                &wgsl::compose(module)?,
                "main",
                &[MediumBindings::layout(), io],
            )
        };
        Ok(LabelWalker {
            walks: kernel("labels/label_walks", LabelWalksBindings::layout())?,
            first: kernel("labels/first_collisions", FirstCollisionsBindings::layout())?,
        })
    }

    fn run(
        ctx: &GpuContext,
        kernel: &Kernel,
        medium: &Group,
        io: &Group,
        invocations: u32,
    ) -> Result<(), RenderError> {
        let mut encoder = ctx.encoder();
        kernel.encode(&mut encoder, &[medium, io], [invocations, 1, 1]);
        ctx.submit("the label pass", encoder)
    }

    /// Distance along each ray to its first real collision (delta tracking at `density_scale`),
    /// or `None` where the ray leaves the medium.
    pub fn first_collisions(
        &self,
        ctx: &GpuContext,
        scene: &GpuScene,
        density_scale: f32,
        rays: &[CollisionRay],
        seed: u32,
    ) -> Result<Vec<Option<f32>>, RenderError> {
        if rays.is_empty() {
            return Ok(Vec::new());
        }
        if !(density_scale.is_finite() && density_scale > 0.0) {
            return Err(RenderError::InvalidParameter(format!(
                "density scale {density_scale}: must be finite and > 0"
            )));
        }
        let params = ctx.uniform(
            "collision params",
            &CollisionParams {
                count: rays.len() as u32,
                seed,
                _pad: [0; 2],
            },
        );
        let ray_buf = ctx.storage("rays", bytemuck::cast_slice(rays));
        let bytes = rays.len() as u64 * size_of::<f32>() as u64;
        let hits = ctx.storage_zeroed("hits", bytes);
        let io = ctx.group(FirstCollisionsBindings {
            params: &params,
            rays: &ray_buf,
            hits: &hits,
        });
        let medium = scene.medium_group(ctx, density_scale);
        Self::run(ctx, &self.first, &medium, &io, rays.len() as u32)?;
        let t = readback::read_buffer_f32(ctx, &hits, bytes)?;
        Ok(t.into_iter().map(|t| (t >= 0.0).then_some(t)).collect())
    }

    /// Estimates the label at each query with `settings.walks` walks (see the module docs).
    /// Queries go through in dispatches that fit the adapter's storage-buffer limit (each walk
    /// keeps its own `max_orders` sums).
    pub fn walk(
        &self,
        ctx: &GpuContext,
        scene: &GpuScene,
        settings: &WalkSettings,
        queries: &[WalkQuery],
    ) -> Result<(Vec<PointLabel>, WalkStats), RenderError> {
        validate(settings)?;
        let limit = ctx.device.limits().max_storage_buffer_binding_size;
        let per_query =
            settings.walks as u64 * settings.max_orders as u64 * size_of::<f32>() as u64;
        let per_dispatch = (limit / per_query.max(1)).max(1) as usize;
        let mut labels = Vec::with_capacity(queries.len());
        let mut stats = WalkStats::default();
        for chunk in queries.chunks(per_dispatch) {
            let (l, s) = self.walk_dispatch(ctx, scene, settings, chunk)?;
            labels.extend(l);
            stats += s;
        }
        Ok((labels, stats))
    }

    /// One dispatch of [`Self::walk`].
    fn walk_dispatch(
        &self,
        ctx: &GpuContext,
        scene: &GpuScene,
        settings: &WalkSettings,
        queries: &[WalkQuery],
    ) -> Result<(Vec<PointLabel>, WalkStats), RenderError> {
        if queries.is_empty() {
            return Ok((Vec::new(), WalkStats::default()));
        }
        for q in queries {
            if !(q.g.is_finite() && q.g.abs() < 1.0) || q.u.iter().any(|v| !v.is_finite()) {
                return Err(RenderError::InvalidParameter(format!(
                    "label query {}: g {} must be in (-1, 1) and u {:?} finite",
                    q.id, q.g, q.u
                )));
            }
        }
        let per_thread = WALKS_PER_THREAD.min(settings.walks);
        let threads = settings.walks.div_ceil(per_thread);
        let slots = queries.len() as u64 * threads as u64;
        let order_bytes = slots * settings.max_orders as u64 * size_of::<f32>() as u64;
        let moment_bytes = slots * size_of::<[f32; 2]>() as u64;
        let limit = ctx.device.limits().max_storage_buffer_binding_size;
        if order_bytes > limit {
            return Err(RenderError::InvalidParameter(format!(
                "{} queries x {} walks x {} orders need {order_bytes} bytes; this adapter allows \
                 {limit}: use fewer walks or collision orders",
                queries.len(),
                settings.walks,
                settings.max_orders
            )));
        }
        let p = LabelParams {
            sun_dir: settings.sun_direction,
            count: queries.len() as u32,
            threads_per_query: threads,
            walks_per_thread: per_thread,
            max_orders: settings.max_orders,
            seed: settings.seed,
            walk_albedo: settings.walk_albedo,
            _pad: [0; 3],
        };
        let params = ctx.uniform("label params", &p);
        let qbuf = ctx.storage("label queries", bytemuck::cast_slice(queries));
        let (orders, moments, stats) = ctx.checked("allocating label buffers", || {
            (
                ctx.storage_zeroed("orders", order_bytes),
                ctx.storage_zeroed("moments", moment_bytes),
                ctx.storage_zeroed("label stats", WORK_COUNTER_BYTES),
            )
        })?;
        let io = ctx.group(LabelWalksBindings {
            params: &params,
            queries: &qbuf,
            orders: &orders,
            moments: &moments,
            stats: &stats,
        });
        let medium = scene.medium_group(ctx, settings.density_scale);
        Self::run(ctx, &self.walks, &medium, &io, slots as u32)?;
        let order_data = readback::read_buffer_f32(ctx, &orders, order_bytes)?;
        let moment_data = readback::read_buffer_f32(ctx, &moments, moment_bytes)?;
        let s = WorkCounts::read(ctx, &stats)?;
        let stats = WalkStats {
            walks: s.get(WorkCounter::Paths),
            collisions: s.get(WorkCounter::Vertices),
            lookups: s.get(WorkCounter::Lookups),
            bounce_capped: s.get(WorkCounter::BounceCapped),
            step_capped: s.get(WorkCounter::StepCapped),
        };
        let n = (threads * per_thread) as f64;
        let k = settings.max_orders as usize;
        let labels = (0..queries.len())
            .map(|qi| {
                let mut sums = vec![0f64; k];
                let (mut sum, mut sum_sq) = (0f64, 0f64);
                for t in 0..threads as usize {
                    let slot = qi * threads as usize + t;
                    for (acc, v) in sums.iter_mut().zip(&order_data[slot * k..(slot + 1) * k]) {
                        *acc += *v as f64;
                    }
                    sum += moment_data[slot * 2] as f64;
                    sum_sq += moment_data[slot * 2 + 1] as f64;
                }
                let mean = sum / n;
                let var = ((sum_sq / n - mean * mean) * n / (n - 1.0).max(1.0)).max(0.0);
                let mut orders: Vec<f32> = sums.iter().map(|v| (v / n) as f32).collect();
                while orders.last() == Some(&0.0) {
                    orders.pop();
                }
                PointLabel {
                    orders,
                    mean: mean as f32,
                    std_error: (var / n).sqrt() as f32,
                    walks: n as u32,
                }
            })
            .collect();
        Ok((labels, stats))
    }
}

fn validate(s: &WalkSettings) -> Result<(), RenderError> {
    let l = s.sun_direction;
    let len = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
    if !(len.is_finite() && (len - 1.0).abs() < 1e-3) {
        return Err(RenderError::InvalidParameter(format!(
            "sun direction {l:?}: must be a unit vector"
        )));
    }
    if !(s.density_scale.is_finite() && s.density_scale > 0.0) {
        return Err(RenderError::InvalidParameter(format!(
            "density scale {}: must be finite and > 0",
            s.density_scale
        )));
    }
    if s.walks == 0 || s.max_orders == 0 {
        return Err(RenderError::InvalidParameter(format!(
            "{} walks x {} orders: both must be >= 1",
            s.walks, s.max_orders
        )));
    }
    if !(0.0..=1.0).contains(&s.walk_albedo) {
        return Err(RenderError::InvalidParameter(format!(
            "walk albedo {}: must be in [0, 1]",
            s.walk_albedo
        )));
    }
    Ok(())
}
