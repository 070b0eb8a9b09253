//! Progress with an ETA for long work, on stderr: a bar on a terminal; where stderr is not a
//! terminal (a log file, CI, a batch scheduler), where a bar would draw nothing, a plain line at
//! most every [`LOG_INTERVAL`], so a redirected run still says how far it is.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Least time between two progress lines when stderr is not a terminal.
pub const LOG_INTERVAL: Duration = Duration::from_secs(30);

/// Progress over a known number of steps (the subset of `indicatif::ProgressBar` we use).
pub struct Progress {
    bar: ProgressBar,
    /// When the last line was printed (or the work began); `None` on a terminal.
    last_line: Option<Mutex<Instant>>,
}

/// A bar over `total` steps of `what`, showing elapsed time and ETA.
pub fn bar(total: u64, what: &str) -> Progress {
    let terminal = std::io::stderr().is_terminal();
    let target = if terminal {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    };
    let bar = ProgressBar::with_draw_target(Some(total), target);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} {msg} [{elapsed_precise}, ETA {eta}]")
            .expect("valid template"),
    );
    bar.set_message(what.to_string());
    Progress {
        bar,
        last_line: (!terminal).then(|| Mutex::new(Instant::now())),
    }
}

impl Progress {
    /// Advances by `n` steps.
    pub fn inc(&self, n: u64) {
        self.bar.inc(n);
        self.log();
    }

    /// Sets the steps done.
    pub fn set_position(&self, pos: u64) {
        self.bar.set_position(pos);
        self.log();
    }

    /// Sets the number of steps (for work that learns it once begun).
    pub fn set_length(&self, total: u64) {
        self.bar.set_length(total);
    }

    /// Steps done so far.
    pub fn position(&self) -> u64 {
        self.bar.position()
    }

    /// Removes the bar.
    pub fn finish_and_clear(&self) {
        self.bar.finish_and_clear();
    }

    fn log(&self) {
        let Some(last) = &self.last_line else { return };
        let mut last = last.lock().unwrap_or_else(|e| e.into_inner());
        if last.elapsed() < LOG_INTERVAL {
            return;
        }
        *last = Instant::now();
        eprintln!(
            "{}",
            log_line(
                &self.bar.message(),
                self.bar.position(),
                self.bar.length().unwrap_or(0),
                self.bar.elapsed(),
                self.bar.eta()
            )
        );
    }
}

/// One progress line: `what: pos/len (P%), elapsed E, ETA T`.
fn log_line(what: &str, pos: u64, len: u64, elapsed: Duration, eta: Duration) -> String {
    let percent = if len == 0 {
        100.0
    } else {
        100.0 * pos as f64 / len as f64
    };
    format!(
        "{what}: {pos}/{len} ({percent:.0}%), elapsed {}, ETA {}",
        clock(elapsed),
        clock(eta)
    )
}

/// `h:mm:ss`.
fn clock(d: Duration) -> String {
    let s = d.as_secs();
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_lines_say_how_far_and_how_long() {
        assert_eq!(
            log_line(
                "labels",
                250,
                1000,
                Duration::from_secs(75),
                Duration::from_secs(3725)
            ),
            "labels: 250/1000 (25%), elapsed 0:01:15, ETA 1:02:05"
        );
        assert_eq!(
            log_line("frames", 0, 0, Duration::ZERO, Duration::ZERO),
            "frames: 0/0 (100%), elapsed 0:00:00, ETA 0:00:00"
        );
    }

    #[test]
    fn a_hidden_bar_still_counts() {
        let p = bar(10, "steps");
        p.inc(3);
        p.set_position(7);
        assert_eq!(p.position(), 7);
        p.finish_and_clear();
    }
}
