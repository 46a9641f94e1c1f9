//! Image formation: exposure, sensor noise, motion blur and vision outages.

use rand_distr::{Distribution, StandardNormal};

use crate::error::{Error, Result, check_at_least};
use crate::rng::{Stream, rng};

/// What a vision outage does to the frames in its interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum OutageKind {
    /// The frames are black (lens covered, lights off), only sensor noise remains.
    Black,
    /// The frames are blurred so strongly that no corner survives.
    Blur,
}

impl std::fmt::Display for OutageKind {
    /// `black` or `blur`, as `--outage` spells them.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            OutageKind::Black => "black",
            OutageKind::Blur => "blur",
        })
    }
}

/// An interval `[start, end)` (seconds) of broken frames, to make tracking fail on purpose.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Outage {
    /// Start, seconds from the start of the sequence.
    pub start: f64,
    /// End (exclusive), seconds.
    pub end: f64,
    /// Black or blurred.
    pub kind: OutageKind,
}

impl std::str::FromStr for Outage {
    type Err = Error;

    /// `START:SECONDS[:black|blur]` (seconds from the start of the sequence, black by default),
    /// the form of the command lines' `--outage`.
    fn from_str(text: &str) -> Result<Self> {
        let invalid = |reason| Error::InvalidOutage {
            value: text.to_string(),
            reason,
        };
        let mut fields = text.split(':');
        let mut number = |what| {
            let field = fields.next().ok_or_else(|| invalid(what))?;
            field.trim().parse::<f64>().map_err(|_| invalid(what))
        };
        let start = number("START is not a number")?;
        let seconds = number("SECONDS is not a number")?;
        let kind = match fields.next().map(str::trim) {
            None | Some("black") => OutageKind::Black,
            Some("blur") => OutageKind::Blur,
            Some(_) => return Err(invalid("the kind is neither black nor blur")),
        };
        if fields.next().is_some() {
            return Err(invalid("too many fields"));
        }
        if !(start.is_finite() && start >= 0.0) {
            return Err(invalid("START must be finite and >= 0"));
        }
        if !(seconds.is_finite() && seconds > 0.0) {
            return Err(invalid("SECONDS must be finite and > 0"));
        }
        Ok(Outage {
            start,
            end: start + seconds,
            kind,
        })
    }
}

/// How radiance becomes an 8-bit image.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ImageEffects {
    /// Grey level of radiance 1 at nominal exposure.
    pub gain: f64,
    /// Relative amplitude of a slow exposure change (auto-exposure hunting), e.g. 0.2.
    pub exposure_variation: f64,
    /// Period of the exposure change, seconds.
    pub exposure_period: f64,
    /// Standard deviation of the additive sensor noise, grey levels.
    pub noise_sigma: f64,
    /// Number of sub-frame renders averaged over the exposure time (1 = no motion blur).
    pub motion_blur_samples: usize,
    /// Exposure time over which motion blurs, seconds.
    pub exposure_time: f64,
    /// Vision outages.
    pub outages: Vec<Outage>,
    /// Camera–IMU time offset, s: the image stamped `t` shows the scene at IMU time
    /// `t + time_offset` (Kalibr's `timeshift_cam_imu`: `t_imu = t_camera + shift`).
    #[cfg_attr(feature = "serde", serde(default))]
    pub time_offset: f64,
}

impl Default for ImageEffects {
    /// Mid-grey exposure, 1 grey level of noise, no blur, no exposure change, no outage.
    fn default() -> Self {
        ImageEffects {
            gain: 255.0,
            exposure_variation: 0.0,
            exposure_period: 7.0,
            noise_sigma: 1.0,
            motion_blur_samples: 1,
            exposure_time: 0.005,
            outages: Vec::new(),
            time_offset: 0.0,
        }
    }
}

/// Box-blur radius of a [`OutageKind::Blur`] frame, pixels.
const OUTAGE_BLUR_RADIUS: usize = 15;

impl ImageEffects {
    /// Checks the settings.
    pub fn validate(&self) -> Result<()> {
        check_at_least("effects.gain", self.gain, 0.0)?;
        check_at_least("effects.exposure_variation", self.exposure_variation, 0.0)?;
        check_at_least("effects.exposure_period", self.exposure_period, 1e-3)?;
        check_at_least("effects.noise_sigma", self.noise_sigma, 0.0)?;
        check_at_least("effects.exposure_time", self.exposure_time, 0.0)?;
        if !(self.time_offset.is_finite() && self.time_offset.abs() <= 1.0) {
            return Err(Error::InvalidConfig {
                what: "effects.time_offset",
                value: self.time_offset.to_string(),
            });
        }
        if self.motion_blur_samples == 0 {
            return Err(Error::InvalidConfig {
                what: "effects.motion_blur_samples",
                value: "0".into(),
            });
        }
        for o in &self.outages {
            if !(o.start.is_finite() && o.end.is_finite() && o.start <= o.end) {
                return Err(Error::InvalidConfig {
                    what: "effects.outages",
                    value: format!("[{}, {})", o.start, o.end),
                });
            }
        }
        Ok(())
    }

    /// The outage active at time `t`, if any.
    pub fn outage_at(&self, t: f64) -> Option<OutageKind> {
        self.outages
            .iter()
            .find(|o| t >= o.start && t < o.end)
            .map(|o| o.kind)
    }

    /// Sub-frame times of the exposure centred on `t`.
    pub fn exposure_times(&self, t: f64) -> Vec<f64> {
        let n = self.motion_blur_samples.max(1);
        if n == 1 {
            return vec![t];
        }
        (0..n)
            .map(|i| t + self.exposure_time * ((i as f64 + 0.5) / n as f64 - 0.5))
            .collect()
    }

    /// The 8-bit image of `radiance` (`width` wide) taken at time `t`; `stream` identifies the
    /// image (frame and camera) so that its noise is reproducible.
    pub fn expose(
        &self,
        radiance: &[f32],
        width: usize,
        t: f64,
        seed: u64,
        stream: u64,
    ) -> Vec<u8> {
        let gain = self.gain
            * (1.0
                + self.exposure_variation
                    * (std::f64::consts::TAU * t / self.exposure_period).sin());
        let signal: Vec<f32> = match self.outage_at(t) {
            Some(OutageKind::Black) => vec![0.0; radiance.len()],
            Some(OutageKind::Blur) => box_blur(radiance, width, OUTAGE_BLUR_RADIUS),
            None => radiance.to_vec(),
        };
        let mut rng = rng(seed, Stream::ImageNoise, stream);
        signal
            .iter()
            .map(|&s| {
                let n: f64 = if self.noise_sigma > 0.0 {
                    StandardNormal.sample(&mut rng)
                } else {
                    0.0
                };
                let v = (s as f64 * gain + n * self.noise_sigma) as f32;
                // Round half up of the clamped value (`round` is a libm call on x86-64).
                (v.clamp(0.0, 255.0) + 0.5) as u8
            })
            .collect()
    }
}

/// Separable box blur with clamped borders (three passes would approximate a Gaussian; one is
/// enough to erase corners).
fn box_blur(src: &[f32], width: usize, radius: usize) -> Vec<f32> {
    let height = src.len() / width.max(1);
    let blur_line =
        |line: &mut dyn FnMut(usize) -> f32, n: usize, out: &mut dyn FnMut(usize, f32)| {
            let r = radius as isize;
            for i in 0..n as isize {
                let (a, b) = ((i - r).max(0), (i + r).min(n as isize - 1));
                let sum: f32 = (a..=b).map(|j| line(j as usize)).sum();
                out(i as usize, sum / (b - a + 1) as f32);
            }
        };
    let mut tmp = vec![0.0f32; src.len()];
    for y in 0..height {
        blur_line(&mut |x| src[y * width + x], width, &mut |x, v| {
            tmp[y * width + x] = v
        });
    }
    let mut out = vec![0.0f32; src.len()];
    for x in 0..width {
        blur_line(&mut |y| tmp[y * width + x], height, &mut |y, v| {
            out[y * width + x] = v
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exposure_noise_and_outages() {
        let radiance: Vec<f32> = (0..64 * 32)
            .map(|i| ((i * 7919) % 101) as f32 / 100.0)
            .collect();
        let fx = ImageEffects {
            outages: vec![
                Outage {
                    start: 1.0,
                    end: 2.0,
                    kind: OutageKind::Black,
                },
                Outage {
                    start: 3.0,
                    end: 4.0,
                    kind: OutageKind::Blur,
                },
            ],
            ..Default::default()
        };
        fx.validate().unwrap();
        let img = fx.expose(&radiance, 64, 0.0, 1, 0);
        // Without noise the grey level is gain x radiance, rounded.
        let clean = ImageEffects {
            noise_sigma: 0.0,
            ..fx.clone()
        }
        .expose(&radiance, 64, 0.0, 1, 0);
        for (c, r) in clean.iter().zip(&radiance) {
            assert_eq!(*c, (*r * 255.0).round() as u8);
        }
        let diff: Vec<f64> = img
            .iter()
            .zip(&clean)
            .map(|(a, b)| *a as f64 - *b as f64)
            .collect();
        let sd = (diff.iter().map(|d| d * d).sum::<f64>() / diff.len() as f64).sqrt();
        assert!((sd - 1.08).abs() < 0.15, "sd {sd}"); // √(1 + 1/12): noise plus rounding
        assert_eq!(img, fx.expose(&radiance, 64, 0.0, 1, 0), "reproducible");
        assert_ne!(
            img,
            fx.expose(&radiance, 64, 0.0, 1, 1),
            "one stream per image"
        );
        let black = fx.expose(&radiance, 64, 1.5, 1, 0);
        assert!(black.iter().map(|&v| v as f64).sum::<f64>() / black.len() as f64 <= 1.0);
        let blurred = ImageEffects {
            noise_sigma: 0.0,
            ..fx.clone()
        }
        .expose(&radiance, 64, 3.5, 1, 0);
        let steps = |im: &[u8]| {
            im.windows(2)
                .map(|w| (w[0] as i32 - w[1] as i32).abs())
                .sum::<i32>()
        };
        assert!(steps(&blurred) * 10 < steps(&clean));
    }

    #[test]
    fn outages_parse_from_the_command_line_form() {
        let parse = |s: &str| s.parse::<Outage>();
        let black = Outage {
            start: 15.0,
            end: 17.0,
            kind: OutageKind::Black,
        };
        assert_eq!(parse("15:2").unwrap(), black);
        assert_eq!(parse("15:2:black").unwrap(), black);
        for kind in [OutageKind::Black, OutageKind::Blur] {
            assert_eq!(parse(&format!("1:2:{kind}")).unwrap().kind, kind);
        }
        assert_eq!(
            parse("0.5:1.25:blur").unwrap(),
            Outage {
                start: 0.5,
                end: 1.75,
                kind: OutageKind::Blur,
            }
        );
        for bad in [
            "",
            "15",
            "15:",
            "x:2",
            "15:y",
            "15:2:dark",
            "15:2:black:1",
            "-1:2",
            "15:0",
            "15:-2",
            "inf:2",
            "15:nan",
        ] {
            let err = parse(bad).expect_err(bad).to_string();
            assert!(err.contains(&format!("{bad:?}")), "{err}");
        }
    }

    #[test]
    fn bad_settings_are_rejected() {
        assert!(
            ImageEffects {
                motion_blur_samples: 0,
                ..Default::default()
            }
            .validate()
            .is_err()
        );
        assert!(
            ImageEffects {
                noise_sigma: f64::NAN,
                ..Default::default()
            }
            .validate()
            .is_err()
        );
    }
}
