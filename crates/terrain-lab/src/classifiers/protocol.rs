//! How `terrain-lab classifiers` splits windows into folds: whole runs held
//! out, or the BorealTC paper's leaky 5 s pieces.

/// How `terrain-lab classifiers` splits windows into folds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Protocol {
    /// Whole runs are held out (grouped k-fold by run).
    Runs,
    /// The BorealTC paper's protocol (LaRocque et al. 2024): each run is
    /// cut into pieces of [`PAPER_PIECE_NS`] and the pieces are dealt to
    /// stratified, shuffled folds (their `StratifiedKFold(5, shuffle=True,
    /// random_state=21)`; here seed [`PAPER_SEED`] of our generator, not
    /// scikit-learn's permutation). Pieces of one run land in training and
    /// test: not a held-out result.
    Paper,
}

/// The paper's piece length, 5 s.
pub const PAPER_PIECE_NS: u64 = 5_000_000_000;

/// The paper's `random_state`, used as the fold seed of [`Protocol::Paper`].
pub const PAPER_SEED: u64 = 21;

/// The piece of every window under [`Protocol::Paper`]: windows of one run
/// whose start lies in the same [`PAPER_PIECE_NS`] span from the run's first
/// window form one piece (ids unique across runs). Rows are run-major, as a
/// [`WindowSet`](terrain_eval::dataset::WindowSet) is.
pub fn paper_pieces(run: &[u32], start_ns: &[u64]) -> Vec<u32> {
    let mut out = Vec::with_capacity(run.len());
    let (mut id, mut last): (u32, Option<(u32, u64)>) = (0, None);
    let mut run_start = 0u64;
    for (&r, &t) in run.iter().zip(start_ns) {
        if last.map(|(lr, _)| lr) != Some(r) {
            run_start = t;
        }
        let piece = t.saturating_sub(run_start) / PAPER_PIECE_NS;
        match last {
            Some((lr, lp)) if lr == r && lp == piece => {}
            Some(_) => id += 1,
            None => {}
        }
        last = Some((r, piece));
        out.push(id);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_pieces_are_five_seconds_of_one_run() {
        // Two runs, windows every second; the second run starts at 100 s.
        let run = [0, 0, 0, 0, 0, 0, 0, 1, 1, 1];
        let s = 1_000_000_000u64;
        let start = [
            0,
            s,
            2 * s,
            3 * s,
            4 * s,
            5 * s,
            6 * s,
            100 * s,
            101 * s,
            106 * s,
        ];
        assert_eq!(
            paper_pieces(&run, &start),
            [0, 0, 0, 0, 0, 1, 1, 2, 2, 3],
            "5 s from each run's first window; ids unique across runs"
        );
    }
}
