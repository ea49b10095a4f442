//! [`Msprt`]: the MSPRT hold of Fig. 4.2, as reconstructed in ALGORITHMS.md §3.3
//! (the figure was lost in the OCR; §4.4.1 and §4.3.2 of the dissertation
//! describe it in prose).
//!
//! Given the filtered class `c_max = argmax p_t`, its probability `p_max`, the
//! unfiltered prediction `a_t` and the previous filtered class `ã_{t−1}`:
//!
//! | condition | `ã_t` | adaptive window | [`MsprtDecision`] |
//! |---|---|---|---|
//! | first window (after construction or reset) | `a_1` (E20) | `[a_1]` | `Initial` |
//! | `c_max ≠ ã_{t−1}`, `p_max > T` | `c_max` | reset to `[a_t]` | `Switch` |
//! | `c_max ≠ ã_{t−1}`, `p_max ≤ T` | `ã_{t−1}` | halve | `HoldRejected` |
//! | `c_max = ã_{t−1}`, `a_t ≠ ã_{t−1}` | `ã_{t−1}` | halve | `HoldUnfilteredDisagrees` |
//! | `c_max = ã_{t−1} = a_t` | `ã_{t−1}` | grow by 1 | `HoldConfirmed` |
//!
//! The test is strict (`p_max > T`, eq. 4.7 with one shared threshold
//! `T = 1/(1 + A)`). E54: the error rate (4.3) is that of assigning class i, not
//! "class m". Only the adaptive scheme acts on the window column; the MSPRT column
//! applies to every scheme by default (A25, [`MsprtScope`](super::MsprtScope)).

use super::FilterError;
use super::params::check_threshold;

/// The branch of Fig. 4.2 one filter step took.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MsprtDecision {
    /// The first window after construction or [`reset`](Msprt::reset): `ã = a`,
    /// no test.
    Initial,
    /// The filtered argmax differs from the filtered class and its probability
    /// exceeds T: the MSPRT accepts the change.
    Switch,
    /// The filtered argmax differs from the filtered class but its probability
    /// does not exceed T: unsuccessful MSPRT, the class is held.
    HoldRejected,
    /// The filtered argmax agrees with the filtered class, but the unfiltered
    /// prediction says "change".
    HoldUnfilteredDisagrees,
    /// Filtered argmax, filtered class and unfiltered prediction all agree.
    HoldConfirmed,
}

/// What the adaptive scheme does to its window after a step (§3.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum WindowAction {
    /// Leave it (first window).
    Keep,
    /// Keep only the current prediction ("all but the current entry are
    /// rejected").
    Reset,
    /// Keep the most recent ⌈|W|/2⌉ predictions.
    Halve,
    /// Keep everything; the next push grows it by 1.
    Grow,
}

impl MsprtDecision {
    /// Whether the MSPRT accepted a change of the filtered class.
    pub fn switched(self) -> bool {
        self == MsprtDecision::Switch
    }

    /// What the adaptive window does after this decision.
    pub fn window_action(self) -> WindowAction {
        match self {
            MsprtDecision::Initial => WindowAction::Keep,
            MsprtDecision::Switch => WindowAction::Reset,
            MsprtDecision::HoldRejected | MsprtDecision::HoldUnfilteredDisagrees => {
                WindowAction::Halve
            }
            MsprtDecision::HoldConfirmed => WindowAction::Grow,
        }
    }
}

/// The MSPRT hold with one shared threshold T: the filtered class `ã` and the
/// rule that changes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Msprt {
    threshold: f64,
    current: Option<usize>,
}

impl Msprt {
    /// A test with threshold `threshold` = T and no filtered class yet.
    ///
    /// # Errors
    ///
    /// [`FilterError::InvalidParameter`] naming `threshold` unless 0 < T < 1.
    pub fn new(threshold: f64) -> Result<Self, FilterError> {
        check_threshold("threshold", threshold)?;
        Ok(Self {
            threshold,
            current: None,
        })
    }

    /// A test that accepts every change (T = 0: `p_max ≥ 1/k > 0`), for the
    /// schemes the hold does not apply to ([`MsprtScope::AdaptiveOnly`](super::MsprtScope::AdaptiveOnly)).
    pub(crate) fn without_hold() -> Self {
        Self {
            threshold: 0.0,
            current: None,
        }
    }

    /// The threshold T.
    pub fn threshold(&self) -> f64 {
        self.threshold
    }

    /// The filtered class `ã` after the last decision, `None` before the first.
    pub fn current(&self) -> Option<usize> {
        self.current
    }

    /// Forgets the filtered class; the next decision is [`MsprtDecision::Initial`].
    pub fn reset(&mut self) {
        self.current = None;
    }

    /// One step of Fig. 4.2: updates and returns the branch taken; the new
    /// filtered class is [`Msprt::current`].
    ///
    /// `max_class` = `c_max`, `p_max` its filtered probability, `single_class` =
    /// `a_t`. On the first call `ã = a_t` (E20: Algorithm 1's "a_1 = a_1").
    pub fn decide(&mut self, max_class: usize, p_max: f64, single_class: usize) -> MsprtDecision {
        let Some(previous) = self.current else {
            self.current = Some(single_class);
            return MsprtDecision::Initial;
        };
        if max_class != previous {
            if p_max > self.threshold {
                self.current = Some(max_class);
                MsprtDecision::Switch
            } else {
                MsprtDecision::HoldRejected
            }
        } else if single_class != previous {
            MsprtDecision::HoldUnfilteredDisagrees
        } else {
            MsprtDecision::HoldConfirmed
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_branch_of_fig_4_2() {
        let mut m = Msprt::new(0.7).unwrap();
        assert_eq!(m.current(), None);
        assert_eq!(m.decide(2, 0.4, 1), MsprtDecision::Initial);
        assert_eq!(m.current(), Some(1), "ã_1 = a_1");
        // c_max ≠ ã, p_max ≤ T (equality holds: the test is strict).
        assert_eq!(m.decide(0, 0.7, 0), MsprtDecision::HoldRejected);
        assert_eq!(m.current(), Some(1));
        // c_max = ã, a ≠ ã.
        assert_eq!(m.decide(1, 0.9, 2), MsprtDecision::HoldUnfilteredDisagrees);
        assert_eq!(m.current(), Some(1));
        // c_max = ã = a.
        assert_eq!(m.decide(1, 0.5, 1), MsprtDecision::HoldConfirmed);
        // c_max ≠ ã, p_max > T; a_t does not matter.
        let d = m.decide(0, 0.71, 2);
        assert_eq!(d, MsprtDecision::Switch);
        assert!(d.switched());
        assert_eq!(m.current(), Some(0));
        m.reset();
        assert_eq!(m.decide(1, 0.99, 2), MsprtDecision::Initial);
        assert_eq!(m.current(), Some(2));
    }

    #[test]
    fn window_actions() {
        use MsprtDecision::*;
        let actions: Vec<WindowAction> = [
            Initial,
            Switch,
            HoldRejected,
            HoldUnfilteredDisagrees,
            HoldConfirmed,
        ]
        .map(MsprtDecision::window_action)
        .to_vec();
        assert_eq!(
            actions,
            [
                WindowAction::Keep,
                WindowAction::Reset,
                WindowAction::Halve,
                WindowAction::Halve,
                WindowAction::Grow
            ]
        );
    }

    #[test]
    fn threshold_is_validated() {
        for t in [0.0, 1.0, f64::NAN] {
            assert!(matches!(
                Msprt::new(t),
                Err(FilterError::InvalidParameter {
                    field: "threshold",
                    ..
                })
            ));
        }
        assert_eq!(Msprt::new(0.51).unwrap().threshold(), 0.51);
        let mut free = Msprt::without_hold();
        free.decide(0, 1.0, 0);
        assert_eq!(free.decide(1, 1e-3, 1), MsprtDecision::Switch);
    }
}
