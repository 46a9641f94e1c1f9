//! OpenCV FileStorage YAML (the dialect of ORB-SLAM's settings files) read through
//! serde-saphyr, with look-ups whose errors name the file, the key and the value.
//!
//! The dialect is not YAML as written: its first line `%YAML:1.0` is no valid directive,
//! matrices carry the local tag `!!opencv-matrix`, and `Key:value` or `data:[` may lack the
//! space YAML needs after a key's colon. [`normalise`] drops the first two and adds the space;
//! the rest is plain YAML (a matrix is `{rows, cols, dt, data}`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nalgebra::{DMatrix, Matrix4};
use serde::Deserialize;
use slam_optim::lie::Se3;

use crate::error::{Error, Result};
use crate::transform::rigid;

/// The top-level keys of a settings file and their values.
pub(crate) struct OpenCvYaml {
    path: PathBuf,
    entries: BTreeMap<String, Node>,
}

/// A value as the dialect writes it; numbers written in a way YAML reads as text (`3.e-03`,
/// `nan`) are read as numbers when asked for one.
#[derive(Deserialize)]
#[serde(untagged)]
enum Node {
    Number(f64),
    Text(String),
    Matrix(RawMatrix),
    Other(serde::de::IgnoredAny),
}

#[derive(Deserialize)]
struct RawMatrix {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

/// The dialect's text made YAML: no `%YAML` line, no `!!opencv-matrix` tag, a space after
/// each key's colon.
pub(crate) fn normalise(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 64);
    for (i, line) in text.lines().enumerate() {
        if i == 0 && line.starts_with("%YAML") {
            continue;
        }
        let line = line.replace("!!opencv-matrix", "");
        match line.find(':') {
            Some(colon)
                if is_key(&line[..colon])
                    && line[colon + 1..].starts_with(|c: char| !c.is_whitespace()) =>
            {
                out.push_str(&line[..=colon]);
                out.push(' ');
                out.push_str(&line[colon + 1..]);
            }
            _ => out.push_str(&line),
        }
        out.push('\n');
    }
    out
}

/// A plain key (possibly indented): letters, digits, `_`, `.`, `-`.
fn is_key(text: &str) -> bool {
    let key = text.trim_start();
    !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '-'))
}

impl OpenCvYaml {
    /// Parses `text`, the contents of `path`, after [`normalise`].
    pub(crate) fn parse(path: &Path, text: &str) -> Result<Self> {
        // NaN and infinities reach the look-ups, which name the key that holds them.
        let mut options = serde_saphyr::Options::default();
        options.non_finite_float_policy = serde_saphyr::NonFiniteFloatPolicy::PassThrough;
        let entries =
            serde_saphyr::from_str_with_options(&normalise(text), options).map_err(|e| {
                Error::Yaml {
                    path: path.to_path_buf(),
                    message: e.to_string(),
                }
            })?;
        Ok(Self {
            path: path.to_path_buf(),
            entries,
        })
    }

    /// Whether the file has `key`.
    pub(crate) fn has(&self, key: &str) -> bool {
        self.entries.contains_key(key)
    }

    /// An error for `key` whose `value` is wrong for `reason`.
    pub(crate) fn bad(&self, key: &str, value: impl ToString, reason: impl Into<String>) -> Error {
        Error::BadValue {
            path: self.path.clone(),
            key: key.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    /// An error for the missing `key`.
    pub(crate) fn missing(&self, key: &str) -> Error {
        Error::MissingKey {
            path: self.path.clone(),
            key: key.into(),
        }
    }

    /// The finite number at `key`, `None` without the key.
    pub(crate) fn optional_number(&self, key: &str) -> Result<Option<f64>> {
        let value = match self.entries.get(key) {
            None => return Ok(None),
            Some(Node::Number(v)) => *v,
            Some(Node::Text(text)) => text
                .trim()
                .parse()
                .map_err(|_| self.bad(key, format!("{text:?}"), "not a number"))?,
            Some(_) => return Err(self.bad(key, "a matrix or map", "not a number")),
        };
        if value.is_finite() {
            Ok(Some(value))
        } else {
            Err(self.bad(key, value, "not a finite number"))
        }
    }

    /// The finite number at `key`.
    pub(crate) fn number(&self, key: &str) -> Result<f64> {
        self.optional_number(key)?.ok_or_else(|| self.missing(key))
    }

    /// The number at `key`, which must be > 0.
    pub(crate) fn positive(&self, key: &str) -> Result<f64> {
        let value = self.number(key)?;
        if value > 0.0 {
            Ok(value)
        } else {
            Err(self.bad(key, value, "must be > 0"))
        }
    }

    /// The whole number at `key` in `range`, `None` without the key.
    pub(crate) fn optional_count(
        &self,
        key: &str,
        range: std::ops::RangeInclusive<u32>,
    ) -> Result<Option<u32>> {
        let Some(value) = self.optional_number(key)? else {
            return Ok(None);
        };
        if value.fract() == 0.0 && range.contains(&(value as u32)) && value >= 0.0 {
            Ok(Some(value as u32))
        } else {
            Err(self.bad(
                key,
                value,
                format!(
                    "must be a whole number in {}..={}",
                    range.start(),
                    range.end()
                ),
            ))
        }
    }

    /// The text at `key`, `None` without the key.
    pub(crate) fn optional_text(&self, key: &str) -> Result<Option<&str>> {
        match self.entries.get(key) {
            None => Ok(None),
            Some(Node::Text(text)) => Ok(Some(text)),
            Some(Node::Number(v)) => Err(self.bad(key, v, "not a text")),
            Some(_) => Err(self.bad(key, "a matrix or map", "not a text")),
        }
    }

    /// The matrix of finite numbers at `key` (`!!opencv-matrix`) with one of the `shapes`
    /// (rows, cols), `None` without the key.
    pub(crate) fn optional_matrix(
        &self,
        key: &str,
        shapes: &[(usize, usize)],
    ) -> Result<Option<DMatrix<f64>>> {
        let m = match self.entries.get(key) {
            None => return Ok(None),
            Some(Node::Matrix(m)) => m,
            Some(Node::Number(v)) => return Err(self.bad(key, v, "not a matrix")),
            Some(Node::Text(t)) => return Err(self.bad(key, format!("{t:?}"), "not a matrix")),
            Some(Node::Other(_)) => {
                return Err(self.bad(key, "a map without rows, cols and data", "not a matrix"));
            }
        };
        let shape = format!("{}x{} with {} numbers", m.rows, m.cols, m.data.len());
        if !shapes.contains(&(m.rows, m.cols)) || m.data.len() != m.rows * m.cols {
            let wanted: Vec<String> = shapes.iter().map(|(r, c)| format!("{r}x{c}")).collect();
            return Err(self.bad(
                key,
                shape,
                format!("must be {} with as many numbers", wanted.join(" or ")),
            ));
        }
        if let Some(v) = m.data.iter().find(|v| !v.is_finite()) {
            return Err(self.bad(key, v, "not a finite number"));
        }
        Ok(Some(DMatrix::from_row_slice(m.rows, m.cols, &m.data)))
    }

    /// The rigid transform at `key` (a 4x4 matrix), `None` without the key.
    pub(crate) fn optional_transform(&self, key: &str) -> Result<Option<Se3>> {
        let Some(m) = self.optional_matrix(key, &[(4, 4)])? else {
            return Ok(None);
        };
        let m: Matrix4<f64> = m.fixed_view::<4, 4>(0, 0).into_owned();
        rigid(&m)
            .map(Some)
            .map_err(|reason| self.bad(key, m, reason))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_dialect_is_made_yaml() {
        let text = "%YAML:1.0\nA.b:2\nM: !!opencv-matrix\n   rows: 1\n   data:[1, 2]\nC: \"x:y\"\n";
        assert_eq!(
            normalise(text),
            "A.b: 2\nM: \n   rows: 1\n   data: [1, 2]\nC: \"x:y\"\n"
        );
    }

    #[test]
    fn numbers_yaml_reads_as_text_are_numbers() {
        let yaml = OpenCvYaml::parse(Path::new("s.yaml"), "a: 3.e-03\nb: 1\nc: nan\n").unwrap();
        assert_eq!(yaml.number("a").unwrap(), 3e-3);
        assert_eq!(yaml.number("b").unwrap(), 1.0);
        let e = yaml.number("c").unwrap_err().to_string();
        assert!(
            e.contains("s.yaml") && e.contains("c") && e.contains("NaN"),
            "{e}"
        );
    }
}
