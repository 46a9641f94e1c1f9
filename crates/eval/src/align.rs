//! Which alignment the estimate gets before its errors are computed; the fit itself is
//! `slam_optim::align::umeyama` (evo's `geometry.umeyama_alignment`).

/// The alignment applied to the estimate before computing errors.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum Alignment {
    /// Rotation and translation (evo `-a`).
    #[default]
    Se3,
    /// Rotation, translation and scale (evo `-as`), for monocular estimates.
    Sim3,
    /// No alignment.
    None,
}

impl std::str::FromStr for Alignment {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "se3" => Ok(Self::Se3),
            "sim3" => Ok(Self::Sim3),
            "none" => Ok(Self::None),
            other => Err(format!("unknown alignment {other:?} (se3, sim3, none)")),
        }
    }
}
