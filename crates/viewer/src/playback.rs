//! Playing a volume sequence (a volume path with a frame pattern, `mrpnn_volume::sequence`):
//! play, pause and scrub over the frames on disk; each frame's volume loads on a second thread
//! while the one before renders, and only the volume's features are rebuilt (the kernels, the
//! phase LUT and the lights stay). Two volumes in memory at most: the shown one's bricks on the
//! GPU and the next one loading.

use eframe::egui;
use mrpnn_volume::Volume;
use mrpnn_volume::sequence::{frame_path, frames_on_disk, has_pattern};
use std::thread::JoinHandle;
use web_time::Instant;

/// Samples a played frame accumulates before the next one is shown.
pub(crate) const SAMPLES_PER_PLAYED_FRAME: u32 = 4;

pub(crate) struct Playback {
    pattern: String,
    /// The frame numbers on disk, sorted.
    frames: Vec<u32>,
    /// Which of them is shown.
    shown: usize,
    pub(crate) playing: bool,
    /// The frame being loaded and its loader.
    loading: Option<(usize, JoinHandle<Result<Volume, String>>)>,
    /// A loaded frame waiting to be shown.
    ready: Option<(usize, Volume)>,
    /// Frames shown while playing, and when the last one was.
    pub(crate) played: u32,
    last_switch: Option<Instant>,
    /// Wall clock between the last two frames shown while playing, ms (its load, upload,
    /// features and the frames it accumulated).
    pub(crate) ms_per_frame: Option<f64>,
}

impl Playback {
    /// The sequence a volume path names, if it has a frame pattern; an error if no frame of
    /// it is on disk.
    fn detect(path: &str) -> Result<Option<Playback>, String> {
        if !has_pattern(path) {
            return Ok(None);
        }
        let frames = frames_on_disk(path);
        if frames.is_empty() {
            return Err(format!("{path}: no frame of this sequence is on disk"));
        }
        Ok(Some(Playback {
            pattern: path.to_string(),
            frames,
            shown: 0,
            playing: false,
            loading: None,
            ready: None,
            played: 0,
            last_switch: None,
            ms_per_frame: None,
        }))
    }

    /// The volume a scene's volume path names, and its sequence if the path has a frame
    /// pattern (the volume is then its first frame's).
    pub(crate) fn open(path: &str) -> Result<(Option<Playback>, Volume), String> {
        let playback = Playback::detect(path)?;
        let first = playback
            .as_ref()
            .map_or(path.to_string(), |p| frame_path(&p.pattern, p.frames[0]));
        let volume = mrpnn_volume::load_volume(&first).map_err(|e| e.to_string())?;
        Ok((playback, volume))
    }

    fn request(&mut self, index: usize) {
        if self.loading.as_ref().is_some_and(|(i, _)| *i == index)
            || self.ready.as_ref().is_some_and(|(i, _)| *i == index)
        {
            return;
        }
        let path = frame_path(&self.pattern, self.frames[index]);
        let loader =
            std::thread::spawn(move || mrpnn_volume::load_volume(&path).map_err(|e| e.to_string()));
        self.loading = Some((index, loader));
        self.ready = None;
    }

    /// The volume to show now, if one is due: a scrubbed-to frame once loaded, or while
    /// playing the next frame once the shown one has [`SAMPLES_PER_PLAYED_FRAME`] samples (or
    /// all it will get, `target`) and the next has loaded. Starts loading the frame after the
    /// shown one while playing.
    pub(crate) fn poll(&mut self, samples: u32, target: u32) -> Option<Result<Volume, String>> {
        if self.loading.as_ref().is_some_and(|(_, l)| l.is_finished()) {
            let (i, loader) = self.loading.take().expect("checked");
            match loader.join() {
                Ok(Ok(volume)) => self.ready = Some((i, volume)),
                Ok(Err(e)) => return Some(Err(e)),
                Err(_) => return Some(Err("loading a frame panicked".into())),
            }
        }
        let next = (self.shown + 1) % self.frames.len();
        let due = match &self.ready {
            Some((i, _)) if *i != next => true,
            Some(_) => self.playing && samples >= SAMPLES_PER_PLAYED_FRAME.min(target),
            None => false,
        };
        if due {
            let (i, volume) = self.ready.take().expect("checked");
            self.shown = i;
            if self.playing {
                self.played += 1;
                let now = Instant::now();
                if let Some(t) = self.last_switch {
                    self.ms_per_frame = Some(1000.0 * (now - t).as_secs_f64());
                }
                self.last_switch = Some(now);
            }
            return Some(Ok(volume));
        }
        if self.playing && self.frames.len() > 1 {
            self.request(next);
        }
        None
    }

    /// The sequence's controls: play or pause, and the frame slider (scrubbing loads that
    /// frame).
    pub(crate) fn ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Sequence");
        ui.horizontal(|ui| {
            let label = if self.playing { "pause" } else { "play" };
            if ui.button(label).clicked() {
                self.playing = !self.playing;
                self.last_switch = None;
            }
            let mut index = self.shown;
            let last = self.frames.len() - 1;
            let frames = &self.frames;
            let slider = egui::Slider::new(&mut index, 0..=last)
                .custom_formatter(|v, _| frames[v as usize].to_string())
                .text("frame");
            if ui.add(slider).changed() && index != self.shown {
                self.playing = false;
                self.request(index);
            }
        });
        ui.label(format!(
            "frame {} ({} of {}){}",
            self.frames[self.shown],
            self.shown + 1,
            self.frames.len(),
            self.ms_per_frame
                .map(|ms| format!(", {ms:.0} ms per frame with its rebuilds"))
                .unwrap_or_default()
        ));
    }
}
