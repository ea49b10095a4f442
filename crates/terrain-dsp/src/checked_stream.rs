//! [`CheckedFeatureStream`]: the sample checks in front of the
//! [`FeatureStream`], the one front end of every use of the features.
//!
//! The live daemon, `--replay` (both through the engine of `terrain-filter`)
//! and the batch windowing of data sets (`terraind features`, `train`, the
//! experiments) all push their samples through this type, so that a file
//! cut by the batch tools gives exactly the windows a replay of it gives:
//! a duplicate timestamp or a NaN is rejected and counted by the checks and
//! never reaches the framer, whose restart rules then only see gaps and new
//! time bases. [`CheckedFeatureStream::push`] does not allocate.

use crate::error::DspError;
use crate::features::{FeatureConfig, FeatureStream};
use crate::framer::{Framer, ResetReason};
use crate::sample_checks::{
    CheckOptions, CheckParams, RawSample, SampleChecker, SampleCounters, Verdict,
};
use crate::wheel_features::WheelWindow;
use crate::wheel_track::{WheelCounters, WheelFault, WheelReading};

/// What one [`CheckedFeatureStream::push`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckedPush {
    /// The checks' verdict; a rejected sample went no further.
    pub verdict: Verdict,
    /// The framer dropped its partial window before this sample, and why.
    pub reset: Option<ResetReason>,
    /// A complete window ends with this sample; its features are
    /// [`CheckedFeatureStream::features`].
    pub window_ready: bool,
}

/// Sample checks + framer + features; see the module docs.
#[derive(Debug, Clone)]
pub struct CheckedFeatureStream {
    checker: SampleChecker,
    stream: FeatureStream,
}

impl CheckedFeatureStream {
    /// Validates `options`, plans the checks for `config`'s channels and rate,
    /// the framer and the extractor.
    pub fn new(config: FeatureConfig, options: &CheckOptions) -> Result<Self, DspError> {
        options.validate()?;
        let checker = SampleChecker::new(CheckParams::new(&config, options));
        Ok(CheckedFeatureStream {
            checker,
            stream: FeatureStream::new(config)?,
        })
    }

    /// Checks one sample and, if accepted, frames it; when `window_ready`,
    /// the window's features are computed.
    #[inline]
    pub fn push(&mut self, s: &RawSample) -> Result<CheckedPush, DspError> {
        let verdict = self.checker.check(s);
        if let Verdict::Reject(_) = verdict {
            return Ok(CheckedPush {
                verdict,
                reset: None,
                window_ready: false,
            });
        }
        let out = self.stream.push(&s.reading)?;
        Ok(CheckedPush {
            verdict,
            reset: out.reset,
            window_ready: out.window_ready,
        })
    }

    /// Features of the latest complete window (before normalisation).
    pub fn features(&self) -> &[f64] {
        self.stream.features()
    }

    /// Offers one wheel-service reading ([`FeatureStream::push_wheel`]).
    /// Does not allocate.
    ///
    /// # Errors
    ///
    /// The [`WheelFault`] it was refused for (counted).
    #[inline]
    pub fn push_wheel(&mut self, w: &WheelReading) -> Result<(), WheelFault> {
        self.stream.push_wheel(w)
    }

    /// The wheel readings' counters.
    pub fn wheel_counters(&self) -> WheelCounters {
        self.stream.wheel_counters()
    }

    /// How the latest window's wheel features were found (`None` without
    /// wheel features).
    pub fn wheel_window(&self) -> Option<WheelWindow> {
        self.stream.wheel_window()
    }

    /// The framer (window times, reset count). Its pushes count accepted
    /// samples only.
    pub fn framer(&self) -> &Framer {
        self.stream.framer()
    }

    /// The checks.
    pub fn checker(&self) -> &SampleChecker {
        &self.checker
    }

    /// The checks, to take their degraded mark.
    pub fn checker_mut(&mut self) -> &mut SampleChecker {
        &mut self.checker
    }

    /// The checks' counters.
    pub fn counters(&self) -> SampleCounters {
        self.checker.counters()
    }

    /// The feature configuration.
    pub fn config(&self) -> &FeatureConfig {
        self.stream.config()
    }

    /// Drops the partial window, forgets the last sample's time and the wheel
    /// readings (a new source); counters are kept.
    pub fn reset(&mut self) {
        self.checker.restart();
        self.stream.framer_mut().reset();
        self.stream.clear_wheel();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::channel::ImuReading;
    use crate::sample_checks::Fault;

    fn reading(i: u64) -> ImuReading {
        ImuReading {
            timestamp_ns: i * 10_000_000,
            accel: [0.0, 0.0, 9.81 + (i as f64 * 0.7).sin()],
            gyro: [0.0; 3],
        }
    }

    #[test]
    fn rejected_samples_never_reach_the_framer() {
        let mut checked = CheckedFeatureStream::new(
            FeatureConfig {
                window: 8,
                hop: 4,
                ..FeatureConfig::default()
            },
            &CheckOptions::default(),
        )
        .unwrap();
        let mut plain = checked.stream.clone();
        let mut starts = (vec![], vec![]);
        for i in 0..40u64 {
            let s = RawSample::from(reading(i));
            let out = checked.push(&s).unwrap();
            assert_eq!(out.verdict, Verdict::Accept);
            if i == 20 {
                // A duplicate and a NaN: rejected, no reset, no window.
                let dup = checked.push(&s).unwrap();
                assert_eq!(dup.verdict, Verdict::Reject(Fault::Duplicate));
                let mut nan = RawSample::from(reading(i));
                nan.reading.accel[2] = f64::NAN;
                let nan = checked.push(&nan).unwrap();
                assert_eq!(nan.verdict, Verdict::Reject(Fault::NonFinite));
                assert_eq!((nan.reset, nan.window_ready), (None, false));
            }
            if out.window_ready {
                starts.0.push(checked.framer().window_start_ns());
                assert!(out.reset.is_none());
            }
            if plain.push(&s.reading).unwrap().window_ready {
                starts.1.push(plain.framer().window_start_ns());
                assert_eq!(plain.features(), checked.features());
            }
        }
        // The faulty samples changed nothing: the windows of the clean stream.
        assert_eq!(starts.0, starts.1);
        assert_eq!(checked.framer().resets(), 0);
        let c = checked.counters();
        assert_eq!((c.samples_in, c.accepted, c.rejected()), (42, 40, 2));
        assert!(checked.checker().degraded());
        assert!(checked.checker_mut().take_degraded());
    }

    #[test]
    fn options_are_validated() {
        let bad = CheckOptions {
            resync_after: 0,
            ..CheckOptions::default()
        };
        assert!(matches!(
            CheckedFeatureStream::new(FeatureConfig::default(), &bad),
            Err(DspError::Check(terrain_math::CheckError::InvalidParam {
                field: "resync_after",
                ..
            }))
        ));
    }

    #[test]
    fn reset_accepts_an_earlier_clock() {
        let mut c =
            CheckedFeatureStream::new(FeatureConfig::default(), &CheckOptions::default()).unwrap();
        c.push(&RawSample::from(reading(100))).unwrap();
        c.reset();
        let out = c.push(&RawSample::from(reading(0))).unwrap();
        assert_eq!((out.verdict, out.reset), (Verdict::Accept, None));
    }
}
