//! Fix validation: the ENU reference is set only once N consecutive fixes agree; afterwards each
//! fix is gated by its status, satellites and reported accuracy, and by an innovation test
//! against the IMU-predicted position; a timeout detects dropouts. Every rejection says why.
//!
//! The thesis took the first fix as the reference and every later fix at face value; one
//! multipath fix at start-up then shifted the whole ENU frame, and one later outlier pulled the
//! pose by tens of metres. The agreement rule and the χ² innovation gate remove both.

use nalgebra::{Matrix3, Vector3};

use crate::fix::{FixStatus, GnssFix};
use crate::local::LocalFrame;
use crate::wgs84::Geodetic;

/// Validation settings.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ValidationConfig {
    /// Consecutive agreeing fixes needed before the reference is set (their mean).
    pub reference_fixes: usize,
    /// Two consecutive fixes agree when they are closer than this plus `max_speed · Δt`, m.
    pub agreement_tolerance: f64,
    /// The fastest the platform moves, m/s.
    pub max_speed: f64,
    /// The worst solution type accepted.
    pub min_status: FixStatus,
    /// Fewest satellites accepted (when the fix reports them).
    pub min_satellites: u32,
    /// Largest reported horizontal standard deviation accepted, m.
    pub max_horizontal_sigma: f64,
    /// Largest reported vertical standard deviation accepted, m.
    pub max_vertical_sigma: f64,
    /// User-equivalent range error turning HDOP into metres, m.
    pub uere: f64,
    /// Standard deviations (horizontal, vertical) assumed when a fix reports none, m; `None`
    /// rejects such fixes.
    pub assumed_sigmas: Option<(f64, f64)>,
    /// Innovation gate: largest squared Mahalanobis distance to the predicted position
    /// (χ² with 3 degrees of freedom; 16.27 is the 99.9% quantile).
    pub innovation_chi2: f64,
    /// Time without an accepted fix after which GPS counts as lost, s.
    pub timeout: f64,
}

impl Default for ValidationConfig {
    /// 5 agreeing fixes within 5 m + 20 m/s · Δt, at least an autonomous fix with 4 satellites,
    /// σ ≤ 10 m / 20 m, UERE 3 m, 99.9% gate, 1 s timeout.
    fn default() -> Self {
        Self {
            reference_fixes: 5,
            agreement_tolerance: 5.0,
            max_speed: 20.0,
            min_status: FixStatus::Fix,
            min_satellites: 4,
            max_horizontal_sigma: 10.0,
            max_vertical_sigma: 20.0,
            uere: 3.0,
            assumed_sigmas: Some((5.0, 10.0)),
            innovation_chi2: 16.27,
            timeout: 1.0,
        }
    }
}

/// Why a fix was not used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Rejection {
    /// A NaN or infinite number, or a latitude/longitude out of range.
    #[error("invalid fix: {0}")]
    Invalid(String),
    /// Not after the previous fix.
    #[error("time {t} s is not after the previous fix at {previous} s")]
    NotIncreasing {
        /// The fix's time.
        t: f64,
        /// The previous fix's time.
        previous: f64,
    },
    /// Solution type below the minimum.
    #[error("status {status:?} is below the minimum {min:?}")]
    Status {
        /// The fix's status.
        status: FixStatus,
        /// The minimum.
        min: FixStatus,
    },
    /// Too few satellites.
    #[error("{count} satellites, at least {min} needed")]
    Satellites {
        /// Reported.
        count: u32,
        /// Needed.
        min: u32,
    },
    /// Reported accuracy too poor (or missing with no assumed one).
    #[error(
        "reported accuracy {horizontal:.2} m / {vertical:.2} m exceeds {max_horizontal} m / {max_vertical} m"
    )]
    Accuracy {
        /// Horizontal σ, m (NaN if not reported).
        horizontal: f64,
        /// Vertical σ, m.
        vertical: f64,
        /// The horizontal limit.
        max_horizontal: f64,
        /// The vertical limit.
        max_vertical: f64,
    },
    /// Still collecting the consecutive fixes that set the reference.
    #[error("reference not set yet: {agreeing} of {needed} agreeing fixes")]
    ReferencePending {
        /// Agreeing fixes so far (this one included).
        agreeing: usize,
        /// Needed.
        needed: usize,
    },
    /// During reference selection: too far from the previous fix, the count restarts.
    #[error(
        "{distance:.2} m from the previous fix, more than {allowed:.2} m: reference selection restarts"
    )]
    Disagrees {
        /// Distance to the previous fix, m.
        distance: f64,
        /// The allowed distance, m.
        allowed: f64,
    },
    /// Too far from the IMU-predicted position.
    #[error("innovation {mahalanobis2:.1} (squared Mahalanobis) exceeds the gate {gate}")]
    Innovation {
        /// Squared Mahalanobis distance.
        mahalanobis2: f64,
        /// The gate.
        gate: f64,
    },
}

impl Rejection {
    /// The name of the reason (the variant's name: `Innovation`, `Status`, …), to count
    /// rejections by kind.
    pub fn kind(&self) -> &'static str {
        match self {
            Rejection::Invalid(_) => "Invalid",
            Rejection::NotIncreasing { .. } => "NotIncreasing",
            Rejection::Status { .. } => "Status",
            Rejection::Satellites { .. } => "Satellites",
            Rejection::Accuracy { .. } => "Accuracy",
            Rejection::ReferencePending { .. } => "ReferencePending",
            Rejection::Disagrees { .. } => "Disagrees",
            Rejection::Innovation { .. } => "Innovation",
        }
    }
}

/// A fix that passed: the fix and its position in the reference frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValidatedFix {
    /// The fix as read.
    pub fix: GnssFix,
    /// Its position in the local ENU frame O, with covariance.
    pub position: EnuPosition,
}

/// A position in the local ENU frame O with its covariance: a validated fix's, or the
/// IMU-predicted antenna position the innovation gate compares it with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnuPosition {
    /// Position in O, m.
    pub enu: Vector3<f64>,
    /// Its covariance, m².
    pub covariance: Matrix3<f64>,
}

/// Where GPS stands at a given time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GpsHealth {
    /// No reference yet.
    NoReference,
    /// The last fix was accepted `age` seconds ago, within the timeout.
    Valid {
        /// Seconds since the last accepted fix.
        age: f64,
    },
    /// No accepted fix since `since` (longer than the timeout).
    Dropout {
        /// Time of the last accepted fix, s.
        since: f64,
    },
}

/// The validator: feed every fix in time order.
#[derive(Debug, Clone)]
pub struct Validator {
    config: ValidationConfig,
    frame: Option<LocalFrame>,
    /// Consecutive agreeing candidates for the reference: time and ECEF position.
    candidates: Vec<(f64, Vector3<f64>)>,
    last_time: Option<f64>,
    last_accepted: Option<f64>,
}

impl Validator {
    /// A validator that chooses its reference from the first agreeing fixes.
    pub fn new(config: ValidationConfig) -> Self {
        Self {
            config,
            frame: None,
            candidates: Vec::new(),
            last_time: None,
            last_accepted: None,
        }
    }

    /// A validator with a known reference (a surveyed origin, or the one a map was built in).
    pub fn with_reference(config: ValidationConfig, frame: LocalFrame) -> Self {
        Self {
            frame: Some(frame),
            ..Self::new(config)
        }
    }

    /// The settings.
    pub fn config(&self) -> &ValidationConfig {
        &self.config
    }

    /// The ENU frame O, once set.
    pub fn frame(&self) -> Option<&LocalFrame> {
        self.frame.as_ref()
    }

    /// GPS health at time `t` (dropout after the timeout).
    pub fn health(&self, t: f64) -> GpsHealth {
        match (self.frame, self.last_accepted) {
            (None, _) => GpsHealth::NoReference,
            (Some(_), Some(last)) if t - last <= self.config.timeout => {
                GpsHealth::Valid { age: t - last }
            }
            (Some(_), last) => GpsHealth::Dropout {
                since: last.unwrap_or(f64::NEG_INFINITY),
            },
        }
    }

    /// Checks one fix; `prediction` (the IMU-predicted antenna position) enables the innovation
    /// gate. The fix that completes the reference is accepted.
    pub fn check(
        &mut self,
        fix: &GnssFix,
        prediction: Option<&EnuPosition>,
    ) -> Result<ValidatedFix, Rejection> {
        let c = &self.config;
        let g = &fix.position;
        if let Err(e) = Geodetic::new(g.latitude, g.longitude, g.altitude) {
            return Err(Rejection::Invalid(e.to_string()));
        }
        if !fix.t.is_finite() {
            return Err(Rejection::Invalid(format!("time {}", fix.t)));
        }
        if let Some(previous) = self.last_time
            && fix.t <= previous
        {
            return Err(Rejection::NotIncreasing { t: fix.t, previous });
        }
        self.last_time = Some(fix.t);
        if fix.status < c.min_status {
            return Err(Rejection::Status {
                status: fix.status,
                min: c.min_status,
            });
        }
        if let Some(count) = fix.satellites
            && count < c.min_satellites
        {
            return Err(Rejection::Satellites {
                count,
                min: c.min_satellites,
            });
        }
        let covariance = self.covariance(fix)?;
        let ecef = g.to_ecef();
        let frame = match self.frame {
            Some(f) => f,
            None => return self.select_reference(fix, ecef, covariance),
        };
        let enu = frame.ecef_to_enu(&ecef);
        if let Some(p) = prediction {
            let d = enu - p.enu;
            let s = p.covariance + covariance;
            let mahalanobis2 = s
                .cholesky()
                .map(|ch| d.dot(&ch.solve(&d)))
                .unwrap_or(f64::INFINITY);
            if mahalanobis2.is_nan() || mahalanobis2 > c.innovation_chi2 {
                return Err(Rejection::Innovation {
                    mahalanobis2,
                    gate: c.innovation_chi2,
                });
            }
        }
        self.last_accepted = Some(fix.t);
        Ok(ValidatedFix {
            fix: *fix,
            position: EnuPosition { enu, covariance },
        })
    }

    /// The fix's ENU covariance, or the accuracy rejection.
    fn covariance(&self, fix: &GnssFix) -> Result<Matrix3<f64>, Rejection> {
        let c = &self.config;
        let cov = fix.enu_covariance(c.uere).or_else(|| {
            c.assumed_sigmas
                .map(|(h, v)| Matrix3::from_diagonal(&Vector3::new(h * h, h * h, v * v)))
        });
        let (horizontal, vertical) = cov.map_or((f64::NAN, f64::NAN), |m| {
            (m[(0, 0)].max(m[(1, 1)]).sqrt(), m[(2, 2)].sqrt())
        });
        let finite = cov.is_some_and(|m| m.iter().all(|x| x.is_finite()));
        if !(finite && horizontal <= c.max_horizontal_sigma && vertical <= c.max_vertical_sigma) {
            return Err(Rejection::Accuracy {
                horizontal,
                vertical,
                max_horizontal: c.max_horizontal_sigma,
                max_vertical: c.max_vertical_sigma,
            });
        }
        // A zero variance would make the filter trust the fix absolutely: floor it at 1 mm².
        Ok(cov.unwrap_or_else(Matrix3::zeros) + Matrix3::identity() * 1e-6)
    }

    /// Reference selection: count consecutive agreeing fixes, set the reference at the N-th.
    fn select_reference(
        &mut self,
        fix: &GnssFix,
        ecef: Vector3<f64>,
        covariance: Matrix3<f64>,
    ) -> Result<ValidatedFix, Rejection> {
        let c = &self.config;
        if let Some(&(t, previous)) = self.candidates.last() {
            let distance = (ecef - previous).norm();
            let allowed = c.agreement_tolerance + c.max_speed * (fix.t - t);
            if distance > allowed {
                self.candidates.clear();
                self.candidates.push((fix.t, ecef));
                return Err(Rejection::Disagrees { distance, allowed });
            }
        }
        self.candidates.push((fix.t, ecef));
        let needed = c.reference_fixes.max(1);
        if self.candidates.len() < needed {
            return Err(Rejection::ReferencePending {
                agreeing: self.candidates.len(),
                needed,
            });
        }
        let mean = self
            .candidates
            .iter()
            .fold(Vector3::zeros(), |s, (_, p)| s + p)
            / self.candidates.len() as f64;
        let frame = LocalFrame::new(Geodetic::from_ecef(&mean))
            .map_err(|e| Rejection::Invalid(e.to_string()))?;
        self.frame = Some(frame);
        self.candidates.clear();
        self.last_accepted = Some(fix.t);
        Ok(ValidatedFix {
            fix: *fix,
            position: EnuPosition {
                enu: frame.ecef_to_enu(&ecef),
                covariance,
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fix::Accuracy;

    fn frame() -> LocalFrame {
        LocalFrame::new(Geodetic::from_degrees(47.0, 8.0, 400.0).unwrap()).unwrap()
    }

    fn fix_at(t: f64, enu: Vector3<f64>) -> GnssFix {
        GnssFix {
            t,
            position: frame().enu_to_geodetic(&enu),
            accuracy: Accuracy::Sigmas {
                horizontal: 1.0,
                vertical: 2.0,
            },
            status: FixStatus::Fix,
            satellites: Some(9),
        }
    }

    #[test]
    fn reference_needs_consecutive_agreeing_fixes() {
        let mut v = Validator::new(ValidationConfig::default());
        assert_eq!(v.health(0.0), GpsHealth::NoReference);
        let walk = |k: usize| Vector3::new(k as f64 * 0.8, 0.0, 0.0);
        assert!(matches!(
            v.check(&fix_at(0.0, walk(0)), None),
            Err(Rejection::ReferencePending {
                agreeing: 1,
                needed: 5
            })
        ));
        assert!(v.check(&fix_at(0.2, walk(1)), None).is_err());
        // An outlier 40 m away restarts the count.
        let jump = v.check(&fix_at(0.4, Vector3::new(40.0, 0.0, 0.0)), None);
        assert!(matches!(jump, Err(Rejection::Disagrees { .. })), "{jump:?}");
        assert!(jump.unwrap_err().to_string().contains("restarts"));
        for k in 3..7 {
            assert!(
                v.check(&fix_at(0.2 * k as f64, walk(k)), None).is_err(),
                "{k}"
            );
        }
        let accepted = v.check(&fix_at(1.4, walk(7)), None).unwrap();
        // The reference is the mean of fixes 3..=7 (x = 2.4 .. 5.6, mean 4.0).
        assert!(
            (accepted.position.enu - Vector3::new(1.6, 0.0, 0.0)).norm() < 1e-3,
            "{}",
            accepted.position.enu
        );
        assert!(
            (v.frame()
                .unwrap()
                .geodetic_to_enu(&frame().enu_to_geodetic(&walk(5))))
            .norm()
                < 1e-3
        );
        assert!(matches!(v.health(1.5), GpsHealth::Valid { .. }));
        assert_eq!(v.health(3.0), GpsHealth::Dropout { since: 1.4 });
    }

    #[test]
    fn gates_give_readable_reasons() {
        let mut v = Validator::with_reference(ValidationConfig::default(), frame());
        let ok = fix_at(0.0, Vector3::new(3.0, 4.0, 0.0));
        let accepted = v.check(&ok, None).unwrap();
        assert!((accepted.position.enu - Vector3::new(3.0, 4.0, 0.0)).norm() < 1e-6);
        assert!((accepted.position.covariance[(2, 2)] - 4.0).abs() < 1e-5);
        let again = v.check(&ok, None).unwrap_err();
        assert!(matches!(again, Rejection::NotIncreasing { .. }));
        let cases: Vec<(GnssFix, &str)> = vec![
            (
                GnssFix {
                    t: 1.0,
                    status: FixStatus::NoFix,
                    ..ok
                },
                "status",
            ),
            (
                GnssFix {
                    t: 2.0,
                    satellites: Some(3),
                    ..ok
                },
                "satellites",
            ),
            (
                GnssFix {
                    t: 3.0,
                    accuracy: Accuracy::Hdop(5.0),
                    ..ok
                },
                "accuracy",
            ),
            (
                GnssFix {
                    t: 4.0,
                    position: Geodetic {
                        latitude: 2.0,
                        ..ok.position
                    },
                    ..ok
                },
                "latitude",
            ),
            (
                GnssFix {
                    t: 5.0,
                    position: Geodetic {
                        altitude: f64::NAN,
                        ..ok.position
                    },
                    ..ok
                },
                "not finite",
            ),
            (
                GnssFix {
                    t: 6.0,
                    accuracy: Accuracy::Sigmas {
                        horizontal: f64::NAN,
                        vertical: 1.0,
                    },
                    ..ok
                },
                "accuracy",
            ),
        ];
        for (fix, needle) in cases {
            let r = v.check(&fix, None).unwrap_err().to_string();
            assert!(r.contains(needle), "{needle}: {r}");
        }
        // Innovation: 20 m from a prediction with 0.5 m σ.
        let prediction = EnuPosition {
            enu: Vector3::new(3.0, 4.0, 0.0),
            covariance: Matrix3::identity() * 0.25,
        };
        let far = fix_at(7.0, Vector3::new(23.0, 4.0, 0.0));
        let r = v.check(&far, Some(&prediction)).unwrap_err();
        assert!(matches!(r, Rejection::Innovation { mahalanobis2, .. } if mahalanobis2 > 100.0));
        let near = fix_at(8.0, Vector3::new(4.0, 4.5, 1.0));
        assert!(v.check(&near, Some(&prediction)).is_ok());
        // No accuracy reported and none assumed.
        let mut strict = Validator::with_reference(
            ValidationConfig {
                assumed_sigmas: None,
                ..Default::default()
            },
            frame(),
        );
        let r = strict.check(
            &GnssFix {
                accuracy: Accuracy::Unknown,
                ..ok
            },
            None,
        );
        assert!(matches!(r, Err(Rejection::Accuracy { .. })));
    }
}
