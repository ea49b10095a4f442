//! Progress on a terminal: one line per finished phase (reading, features,
//! initialisation, GMM-EM, S̄, MRF-EM …) and a live line for the current one,
//! or a bar of steps for a batch job (grid search, experiments), drawn on
//! stderr. Hidden unless stderr is a terminal, so pipes, logs and tests see
//! only the summary and the errors.

use std::io::IsTerminal;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// The progress display of one run.
pub struct Progress(ProgressBar);

impl Progress {
    /// A display on stderr, hidden unless stderr is a terminal.
    pub fn stderr() -> Self {
        let target = if std::io::stderr().is_terminal() {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        };
        let bar = ProgressBar::with_draw_target(None, target);
        if !bar.is_hidden() {
            // Keeps the spinner and clock moving through long steps that report
            // nothing (PDDP, S̄); a hidden bar needs no ticker thread.
            bar.enable_steady_tick(Duration::from_millis(120));
        }
        Progress(bar)
    }

    /// A display that draws nothing.
    pub fn hidden() -> Self {
        Progress(ProgressBar::hidden())
    }

    fn begin(&self, what: &str, template: &str, len: Option<u64>) {
        // State first, style last: a redraw in between would otherwise show the
        // new template with the previous phase's name.
        self.0.set_prefix(what.to_string());
        self.0.set_message("");
        self.0.set_position(0);
        match len {
            Some(l) => self.0.set_length(l),
            None => self.0.unset_length(),
        }
        self.0.reset_elapsed();
        if let Ok(style) = ProgressStyle::with_template(template) {
            self.0.set_style(style.progress_chars("=> "));
        }
    }

    /// Starts a phase without steps of its own (a spinner).
    pub fn phase(&self, what: &str) {
        self.begin(what, "{prefix} {spinner} {msg} ({elapsed})", None);
    }

    /// A bar of `len` steps labelled `what` on stderr (hidden unless stderr is
    /// a terminal), for batch jobs that report a position with [`Progress::set`].
    pub fn bar(len: u64, what: &str) -> Self {
        let p = Progress::stderr();
        p.begin(
            what,
            "{prefix} [{bar:40}] {pos}/{len} ({elapsed}, eta {eta})",
            Some(len),
        );
        p
    }

    /// Sets the position of a bar.
    pub fn set(&self, pos: u64) {
        self.0.set_position(pos);
    }

    /// Starts a phase of `len` items (files, recordings).
    pub fn items(&self, what: &str, len: u64) {
        self.begin(
            what,
            "{prefix} [{bar:30}] {pos}/{len} {msg} ({elapsed})",
            Some(len),
        );
    }

    /// One more item done (safe from rayon threads).
    pub fn item_done(&self) {
        self.0.inc(1);
    }

    /// Starts an EM phase: the line shows the iteration and the objective.
    pub fn iterations(&self, what: &str) {
        self.begin(
            what,
            "{prefix} {spinner} iteration {pos}, objective {msg} ({elapsed})",
            None,
        );
    }

    /// Observer of `terrain_cluster::GmmEm::fit_observed` and
    /// `terrain_cluster::MrfEm::fit_observed`: iteration `t` recorded `objective`.
    pub fn iteration(&self, t: usize, objective: f64) {
        self.0.set_position(t as u64);
        self.0.set_message(format!("{objective:.6e}"));
    }

    /// Ends the current phase, leaving `what: detail (time)` above the live line.
    pub fn done(&self, detail: &str) {
        self.0
            .println(phase_line(&self.0.prefix(), detail, self.0.elapsed()));
    }

    /// Prints `line` on stderr whether or not the display is visible (warnings,
    /// the run's one-line description), without tearing the live line.
    pub fn note(&self, line: &str) {
        self.0.suspend(|| eprintln!("{line}"));
    }

    /// Clears the live line.
    pub fn finish(&self) {
        self.0.finish_and_clear();
    }
}

impl Drop for Progress {
    /// An error ends the run mid-phase: clear the line so that the error
    /// message starts on a clean one.
    fn drop(&mut self) {
        self.0.finish_and_clear();
    }
}

/// The line a finished phase leaves: `features: 503 windows × 6 (0.12 s)`.
fn phase_line(what: &str, detail: &str, elapsed: Duration) -> String {
    let secs = elapsed.as_secs_f64();
    if detail.is_empty() {
        format!("{what} ({secs:.2} s)")
    } else {
        format!("{what}: {detail} ({secs:.2} s)")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phase_lines_name_phase_detail_and_time() {
        assert_eq!(
            phase_line("features", "503 windows × 6", Duration::from_millis(1234)),
            "features: 503 windows × 6 (1.23 s)"
        );
        assert_eq!(
            phase_line("reading inputs", "", Duration::ZERO),
            "reading inputs (0.00 s)"
        );
    }

    #[test]
    fn a_hidden_display_keeps_the_phase_state() {
        let p = Progress::hidden();
        p.iterations("MRF-EM");
        p.iteration(7, -1742.25);
        assert_eq!(p.0.prefix(), "MRF-EM");
        assert_eq!(p.0.position(), 7);
        assert_eq!(p.0.message(), "-1.742250e3");
        p.items("reading inputs", 3);
        assert_eq!((p.0.position(), p.0.length()), (0, Some(3)));
        p.item_done();
        assert_eq!(p.0.position(), 1);
        p.phase("initialisation");
        assert_eq!(p.0.length(), None);
        p.finish();
    }

    #[test]
    fn a_bar_has_its_length_label_and_position() {
        let p = Progress::bar(12, "grid search");
        assert_eq!(
            (p.0.prefix(), p.0.length()),
            ("grid search".into(), Some(12))
        );
        p.set(5);
        assert_eq!(p.0.position(), 5);
        p.finish();
    }
}
