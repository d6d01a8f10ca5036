//! The command line's progress bar: a [`Progress`] drawn by indicatif on
//! stderr when it is a terminal, hidden in pipes and with `--quiet`.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use radiosity::progress::Progress;
use std::io::IsTerminal;

/// A bar per stage: a bar with a count when the stage's steps are known, a
/// spinner with a count otherwise.
pub struct Bar {
    bar: ProgressBar,
}

impl Bar {
    /// A bar on stderr, hidden when `quiet` or when stderr is not a terminal.
    pub fn new(quiet: bool) -> Bar {
        let target = if quiet || !std::io::stderr().is_terminal() {
            ProgressDrawTarget::hidden()
        } else {
            ProgressDrawTarget::stderr()
        };
        Bar {
            bar: ProgressBar::with_draw_target(None, target),
        }
    }

    /// Clears the bar from the terminal.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl Progress for Bar {
    fn stage(&self, name: &str, steps: u64) {
        let template = if steps > 0 {
            "{elapsed_precise} {prefix:>22} [{bar:30}] {pos}/{len} {msg}"
        } else {
            "{elapsed_precise} {prefix:>22} {spinner} {pos} {msg}"
        };
        if let Ok(style) = ProgressStyle::with_template(template) {
            self.bar.set_style(style.progress_chars("=> "));
        }
        self.bar.set_prefix(name.to_string());
        self.bar.set_length(steps);
        self.bar.set_position(0);
        self.bar.set_message("");
    }

    fn advance(&self, n: u64) {
        self.bar.inc(n);
    }

    fn note(&self, text: &str) {
        self.bar.set_message(text.to_string());
    }
}
