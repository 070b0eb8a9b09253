//! How much rendering one window refresh does, and the frame times the status line shows.
//!
//! Each refresh of the window costs time beside the kernel's: egui's drawing and the present
//! (measured about 65 ms for the 1100 x 720 window on lavapipe, where the window is rasterised
//! on the same two cores as the kernel; a vsync interval at most on a GPU). Rendering one frame
//! per refresh would add that to every frame a person waits for, so a refresh renders as much
//! as keeps the window's share of the wall clock near [`WINDOW_SHARE`]: whole frames where they
//! fit, a band of rows where a frame does not, so that the window still answers within
//! [`MAX_REFRESH_MS`]. The first refresh after a restart stops at the first whole frame: a
//! change is shown as soon as its frame exists.

use web_time::Instant;

/// The share of the wall clock the window's own refreshes may take while frames accumulate.
pub const WINDOW_SHARE: f64 = 0.2;

/// Kernel time one refresh may spend at most, ms: the window answers input at least this
/// often (plus its own drawing).
pub const MAX_REFRESH_MS: f64 = 400.0;

/// Window refreshes remembered for the window's cost (a median, so one slow refresh does not
/// swing it).
const WINDOW_SAMPLES: usize = 9;

/// Whether a refresh renders at most one frame: in a page the GPU cannot be waited for, so a
/// frame's time cannot be measured to budget a refresh by.
pub const ONE_FRAME_PER_REFRESH: bool = cfg!(target_arch = "wasm32");

/// The refresh budget and the frame times since the last restart.
#[derive(Default)]
pub struct Pacing {
    /// Kernel ms per image row at the current size (the last band's).
    ms_per_row: Option<f64>,
    /// Recent window costs, ms: from the end of one refresh's rendering to the start of the
    /// next's.
    window_ms: Vec<f64>,
    last_step_end: Option<Instant>,
    /// The start of the first refresh's rendering since the restart.
    since: Option<Instant>,
    /// Whole frames since the restart, their summed kernel time and when the last ended.
    frames: u32,
    kernel_total_ms: f64,
    last_frame_end: Option<Instant>,
    /// Kernel time of the bands of the frame in progress, ms.
    frame_kernel_ms: f64,
    /// The kernel's time for the last whole frame, ms.
    pub last_kernel_ms: f64,
}

impl Pacing {
    /// Forgets the per-row time (it belongs to the old size).
    pub fn resized(&mut self) {
        self.ms_per_row = None;
    }

    /// Starts counting frames afresh (the window's cost and the per-row time carry over).
    pub fn restarted(&mut self) {
        *self = Pacing {
            ms_per_row: self.ms_per_row,
            window_ms: std::mem::take(&mut self.window_ms),
            ..Pacing::default()
        };
    }

    /// Called as a refresh starts rendering: records the window's cost since the last one
    /// and returns this refresh's kernel budget, ms.
    pub fn refresh_started(&mut self) -> f64 {
        let now = Instant::now();
        self.since.get_or_insert(now);
        if let Some(end) = self.last_step_end.take() {
            if self.window_ms.len() == WINDOW_SAMPLES {
                self.window_ms.remove(0);
            }
            self.window_ms.push(ms_between(end, now));
        }
        if self.frames == 0 {
            MAX_REFRESH_MS
        } else {
            (self.window_ms() * (1.0 - WINDOW_SHARE) / WINDOW_SHARE).min(MAX_REFRESH_MS)
        }
    }

    /// Called as a refresh has finished rendering (and submitted its display pass).
    pub fn refresh_ended(&mut self) {
        self.last_step_end = Some(Instant::now());
    }

    /// Rows of an MRPNN frame to render next with `remaining_ms` of the budget left and
    /// `rows_left` rows in the frame; 0 to end the refresh. A first band always gets a row.
    pub fn rows_for(&self, remaining_ms: f64, rows_left: u32, first_band: bool) -> u32 {
        let Some(per_row) = self.ms_per_row else {
            return rows_left;
        };
        let fit = (remaining_ms / per_row).floor().max(0.0) as u32;
        if fit >= rows_left {
            rows_left
        } else if first_band {
            fit.max(1)
        } else if fit as f64 >= 0.25 * rows_left as f64 {
            // A band worth its fixed cost; smaller remainders wait for the next refresh.
            fit
        } else {
            0
        }
    }

    /// Records a band of `rows` rows that took `ms` of kernel time; `frame_done` when it
    /// finished a frame.
    pub fn band_done(&mut self, rows: u32, ms: f64, frame_done: bool) {
        self.ms_per_row = Some(ms / rows.max(1) as f64);
        self.frame_kernel_ms += ms;
        if frame_done {
            self.frame_done();
        }
    }

    /// Records a path-tracer sample per pixel that took `ms` (a frame of the reference).
    pub fn sample_done(&mut self, ms: f64) {
        self.frame_kernel_ms += ms;
        self.frame_done();
    }

    fn frame_done(&mut self) {
        self.last_kernel_ms = self.frame_kernel_ms;
        self.kernel_total_ms += self.frame_kernel_ms;
        self.frame_kernel_ms = 0.0;
        self.frames += 1;
        self.last_frame_end = Some(Instant::now());
    }

    /// Mean kernel ms per frame since the restart (0 before the first frame).
    pub fn kernel_ms(&self) -> f64 {
        self.kernel_total_ms / self.frames.max(1) as f64
    }

    /// Mean wall-clock ms per frame since the restart, the window's refreshes between them
    /// included: what a person waits per frame (0 before the first frame).
    pub fn whole_frame_ms(&self) -> f64 {
        match (self.since, self.last_frame_end) {
            (Some(a), Some(b)) => ms_between(a, b) / self.frames.max(1) as f64,
            _ => 0.0,
        }
    }

    /// The window's cost per refresh, ms (median of the recent ones; 0 before any).
    pub fn window_ms(&self) -> f64 {
        let mut v = self.window_ms.clone();
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(0.0)
    }

    /// Whole frames since the restart.
    pub fn frames(&self) -> u32 {
        self.frames
    }
}

fn ms_between(a: Instant, b: Instant) -> f64 {
    b.duration_since(a).as_secs_f64() * 1e3
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_that_fits_renders_whole_and_a_remainder_too_small_waits() {
        let mut p = Pacing::default();
        assert_eq!(
            p.rows_for(100.0, 80, true),
            80,
            "no estimate yet: the whole frame"
        );
        p.band_done(80, 80.0, true);
        assert_eq!(p.rows_for(100.0, 80, false), 80);
        assert_eq!(p.rows_for(50.0, 80, false), 50, "a band of what fits");
        assert_eq!(p.rows_for(10.0, 80, false), 0, "an eighth of a frame waits");
        assert_eq!(
            p.rows_for(0.2, 80, true),
            1,
            "the first band of a refresh gets a row"
        );
    }

    #[test]
    fn the_budget_keeps_the_window_share_and_the_first_frame_is_not_held_back() {
        let mut p = Pacing::default();
        assert_eq!(
            p.refresh_started(),
            MAX_REFRESH_MS,
            "first frame after a restart"
        );
        p.band_done(10, 100.0, true);
        p.window_ms = vec![65.0];
        let budget = p.refresh_started();
        assert!((budget - 260.0).abs() < 1e-9, "{budget}");
        assert!((65.0 / (65.0 + budget) - WINDOW_SHARE).abs() < 1e-9);
        p.window_ms = vec![1000.0];
        assert_eq!(p.refresh_started(), MAX_REFRESH_MS, "capped");
        p.restarted();
        assert_eq!(p.frames(), 0);
        assert_eq!(p.refresh_started(), MAX_REFRESH_MS);
    }
}
