//! The GPS fallback as the SLAM system uses it: a [`Validator`] gating each fix against the
//! filter's prediction, and the [`FallbackFilter`] it corrects.

use slam_optim::lie::Se3;
use slam_preint::ImuSample;

use crate::error::{Error, Result};
use crate::eskf::{FallbackFilter, PoseEstimate};
use crate::fix::GnssFix;
use crate::validate::{GpsHealth, Rejection, Validator};

/// What became of one fix.
#[derive(Debug, Clone, PartialEq)]
pub enum GpsOutcome {
    /// Used; the squared Mahalanobis distance of its innovation.
    Accepted {
        /// `yᵀ S⁻¹ y`.
        mahalanobis2: f64,
    },
    /// Not used, and why.
    Rejected(Rejection),
}

/// Validator + filter, fed IMU samples and fixes in time order.
#[derive(Debug, Clone)]
pub struct GpsFallback {
    validator: Validator,
    filter: FallbackFilter,
    accepted: usize,
    rejected: usize,
}

impl GpsFallback {
    /// From a validator whose reference is set (the frame `T_wo` was estimated in) and a
    /// filter started from the last good state.
    pub fn new(validator: Validator, filter: FallbackFilter) -> Result<Self> {
        if validator.frame().is_none() {
            return Err(Error::Degenerate(
                "the GPS fallback needs a validator with its ENU reference set".into(),
            ));
        }
        Ok(Self {
            validator,
            filter,
            accepted: 0,
            rejected: 0,
        })
    }

    /// One IMU sample.
    pub fn imu(&mut self, sample: &ImuSample) -> Result<()> {
        self.filter.propagate(sample)
    }

    /// One fix: propagated to, gated (status, accuracy, innovation against the prediction)
    /// and, if accepted, used. A fix older than the filter's time is rejected as out of order.
    pub fn gps(&mut self, fix: &GnssFix) -> Result<GpsOutcome> {
        if fix.t < self.filter.time() {
            self.rejected += 1;
            return Ok(GpsOutcome::Rejected(Rejection::NotIncreasing {
                t: fix.t,
                previous: self.filter.time(),
            }));
        }
        if fix.t.is_finite() {
            self.filter.propagate_to(fix.t)?;
        }
        let prediction = self.filter.predicted_enu();
        match self.validator.check(fix, Some(&prediction)) {
            Ok(v) => {
                let mahalanobis2 =
                    self.filter
                        .update_gps(fix.t, &v.position.enu, &v.position.covariance)?;
                self.accepted += 1;
                Ok(GpsOutcome::Accepted { mahalanobis2 })
            }
            Err(r) => {
                self.rejected += 1;
                Ok(GpsOutcome::Rejected(r))
            }
        }
    }

    /// The current body pose in W with covariance.
    pub fn estimate(&self) -> PoseEstimate {
        self.filter.estimate()
    }

    /// The camera pose `T_wc = T_wb · T_bc`.
    pub fn t_wc(&self, t_bc: &Se3) -> Se3 {
        self.filter.t_wc(t_bc)
    }

    /// GPS health at the filter's time.
    pub fn health(&self) -> GpsHealth {
        self.validator.health(self.filter.time())
    }

    /// The filter.
    pub fn filter(&self) -> &FallbackFilter {
        &self.filter
    }

    /// The validator.
    pub fn validator(&self) -> &Validator {
        &self.validator
    }

    /// Fixes accepted and rejected so far.
    pub fn counts(&self) -> (usize, usize) {
        (self.accepted, self.rejected)
    }
}
