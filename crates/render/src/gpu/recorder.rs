//! [`Recorder`]: the command encoder a submit's passes are recorded into, each dispatch under a
//! pass name, and the one pass timer of the crate: untimed, or timed by GPU timestamps where
//! the adapter's are trustworthy, else by wall clock with a submit and wait at each change of
//! pass name (lavapipe's timestamps do not wait for a dispatch to finish).

use super::bind::Group;
use super::kernel::{Dispatch, Kernel};
use crate::{GpuContext, RenderError};
use web_time::Instant;

/// Most dispatches a timed recorder times with GPU timestamps.
pub const MAX_TIMED_DISPATCHES: u32 = 512;

/// Milliseconds per pass name, summed over the pass's dispatches, in first-recorded order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PassTimes {
    /// (pass name, ms).
    pub passes: Vec<(&'static str, f64)>,
    /// GPU timestamps (true) or wall clock around each pass and its wait (false).
    pub gpu_timestamps: bool,
}

impl PassTimes {
    /// The time of pass `name`, ms (`None`: it did not run).
    pub fn ms(&self, name: &str) -> Option<f64> {
        self.passes
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, t)| *t)
    }

    fn add(&mut self, name: &'static str, ms: f64) {
        match self.passes.iter_mut().find(|(n, _)| *n == name) {
            Some((_, t)) => *t += ms,
            None => self.passes.push((name, ms)),
        }
    }
}

enum Timing {
    Off,
    /// The pass being recorded and when its clock started.
    Wall(Option<(&'static str, Instant)>),
    /// The query set and the pass name of each dispatch written into it.
    Gpu(wgpu::QuerySet, Vec<&'static str>),
}

/// Records a submit's passes (see the module docs).
pub struct Recorder<'c> {
    ctx: &'c GpuContext,
    encoder: wgpu::CommandEncoder,
    timing: Timing,
    times: PassTimes,
    error: Option<RenderError>,
}

impl<'c> Recorder<'c> {
    /// An untimed recorder.
    pub fn new(ctx: &'c GpuContext) -> Recorder<'c> {
        Recorder {
            ctx,
            encoder: ctx.encoder(),
            timing: Timing::Off,
            times: PassTimes::default(),
            error: None,
        }
    }

    /// A timed recorder; waits for the work already submitted first, so that it is no pass's.
    pub fn timed(ctx: &'c GpuContext) -> Result<Recorder<'c>, RenderError> {
        ctx.wait()?;
        let gpu = ctx
            .device
            .features()
            .contains(wgpu::Features::TIMESTAMP_QUERY)
            && ctx.adapter_info.device_type != wgpu::DeviceType::Cpu;
        let timing = if gpu {
            Timing::Gpu(
                ctx.device.create_query_set(&wgpu::QuerySetDescriptor {
                    label: Some("pass timestamps"),
                    ty: wgpu::QueryType::Timestamp,
                    count: 2 * MAX_TIMED_DISPATCHES,
                }),
                Vec::new(),
            )
        } else {
            Timing::Wall(None)
        };
        Ok(Recorder {
            ctx,
            encoder: ctx.encoder(),
            timing,
            times: PassTimes {
                passes: Vec::new(),
                gpu_timestamps: gpu,
            },
            error: None,
        })
    }

    /// The encoder, for copies and clears that belong to the next pass.
    pub fn encoder(&mut self) -> &mut wgpu::CommandEncoder {
        &mut self.encoder
    }

    /// Records one dispatch of `kernel` with `groups` as part of pass `pass`.
    pub fn dispatch(
        &mut self,
        pass: &'static str,
        kernel: &Kernel,
        groups: &[&Group],
        dispatch: Dispatch,
    ) {
        match &mut self.timing {
            Timing::Off => kernel.record(&mut self.encoder, groups, dispatch, None),
            Timing::Wall(current) => {
                if current.is_none_or(|(name, _)| name != pass) {
                    self.close_wall_pass();
                    self.timing = Timing::Wall(Some((pass, Instant::now())));
                }
                kernel.record(&mut self.encoder, groups, dispatch, None);
            }
            Timing::Gpu(set, names) => {
                let i = names.len() as u32;
                let timestamps = (i < MAX_TIMED_DISPATCHES).then(|| {
                    names.push(pass);
                    wgpu::ComputePassTimestampWrites {
                        query_set: set,
                        beginning_of_pass_write_index: Some(2 * i),
                        end_of_pass_write_index: Some(2 * i + 1),
                    }
                });
                if timestamps.is_none() {
                    self.error
                        .get_or_insert(RenderError::InvalidParameter(format!(
                            "more than {MAX_TIMED_DISPATCHES} dispatches to time in one submit"
                        )));
                }
                kernel.record(&mut self.encoder, groups, dispatch, timestamps);
            }
        }
    }

    /// Under wall-clock timing, submits and waits for the pass being recorded and adds its
    /// time; nothing otherwise.
    fn close_wall_pass(&mut self) {
        if let Timing::Wall(current) = &mut self.timing
            && let Some((name, start)) = current.take()
        {
            let done = std::mem::replace(&mut self.encoder, self.ctx.encoder());
            if let Err(e) = self
                .ctx
                .submit("a timed pass", done)
                .and_then(|_| self.ctx.wait())
            {
                self.error.get_or_insert(e);
            }
            self.times.add(name, start.elapsed().as_secs_f64() * 1e3);
        }
    }

    /// Runs host work `f` that belongs to pass `pass` (e.g. a table computed on the CPU and
    /// uploaded); a timed recorder times it, after finishing the GPU pass before it.
    pub fn host<T>(&mut self, pass: &'static str, f: impl FnOnce() -> T) -> T {
        self.close_wall_pass();
        let start = Instant::now();
        let out = f();
        if !matches!(self.timing, Timing::Off) {
            self.times.add(pass, start.elapsed().as_secs_f64() * 1e3);
        }
        out
    }

    /// Submits what was recorded; a timed recorder waits and returns each pass's time (an
    /// untimed one returns no times and does not wait).
    pub fn submit(self, what: &str) -> Result<PassTimes, RenderError> {
        let Recorder {
            ctx,
            mut encoder,
            timing,
            mut times,
            error,
        } = self;
        if let Some(e) = error {
            return Err(e);
        }
        match timing {
            Timing::Off => ctx.submit(what, encoder)?,
            Timing::Wall(current) => {
                ctx.submit(what, encoder)?;
                ctx.wait()?;
                if let Some((name, start)) = current {
                    times.add(name, start.elapsed().as_secs_f64() * 1e3);
                }
            }
            Timing::Gpu(set, names) => {
                let n = names.len() as u32;
                let bytes = 2 * n as u64 * std::mem::size_of::<u64>() as u64;
                let resolved = ctx.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("pass timestamps"),
                    size: bytes.max(8),
                    usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                    mapped_at_creation: false,
                });
                if n > 0 {
                    encoder.resolve_query_set(&set, 0..2 * n, &resolved, 0);
                }
                ctx.submit(what, encoder)?;
                if n > 0 {
                    let words = super::readback::read_buffer_u32(ctx, &resolved, bytes)?;
                    let tick = |i: usize| words[2 * i] as u64 | (words[2 * i + 1] as u64) << 32;
                    let period_ms = ctx.queue.get_timestamp_period() as f64 * 1e-6;
                    for (k, name) in names.iter().enumerate() {
                        let ticks = tick(2 * k + 1).saturating_sub(tick(2 * k));
                        times.add(name, ticks as f64 * period_ms);
                    }
                }
            }
        }
        Ok(times)
    }
}
