//! Progress bars with an ETA for long work, on stderr (hidden when it is not a terminal).

use indicatif::{ProgressBar, ProgressStyle};

/// A bar over `total` steps of `what`, showing elapsed time and ETA.
pub fn bar(total: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} {msg} [{elapsed_precise}, ETA {eta}]")
            .expect("valid template"),
    );
    bar.set_message(what.to_string());
    bar
}
