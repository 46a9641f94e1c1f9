//! Line-oriented text files (csv, TUM lists): rows with their line numbers, fields parsed with
//! errors that name the file, the line and the offending text.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result, SkippedRow};

/// A whole text file in memory.
pub(crate) struct TextFile {
    pub path: PathBuf,
    text: String,
}

/// How the fields of a row are separated.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Separator {
    /// Commas; spaces around a field are ignored (EuRoC csv).
    Comma,
    /// Runs of spaces or tabs (TUM, KITTI).
    Whitespace,
}

/// One data row: its 1-based line number and its fields.
pub(crate) struct Row<'a> {
    pub path: &'a Path,
    pub line: usize,
    pub fields: Vec<&'a str>,
}

impl TextFile {
    pub fn read(path: &Path) -> Result<Self> {
        Ok(Self {
            path: path.to_path_buf(),
            text: read_utf8(path)?,
        })
    }

    /// Reads a record of samples: bytes that are not UTF-8 become U+FFFD, so that their row
    /// fails to parse on its own (see [`TextFile::sample_rows`]) instead of the whole file.
    pub fn read_lossy(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(Error::io(path))?;
        Ok(Self {
            path: path.to_path_buf(),
            text: String::from_utf8_lossy(&bytes).into_owned(),
        })
    }

    /// The data rows: blank lines and `#` comments are skipped, a UTF-8 BOM and `\r` removed.
    pub fn rows(&self, separator: Separator) -> impl Iterator<Item = Row<'_>> {
        let text = self.text.strip_prefix('\u{feff}').unwrap_or(&self.text);
        text.lines().enumerate().filter_map(move |(i, raw)| {
            let line = raw.trim();
            if line.is_empty() || line.starts_with('#') {
                return None;
            }
            let fields = match separator {
                Separator::Comma => line.split(',').map(str::trim).collect(),
                Separator::Whitespace => line.split_ascii_whitespace().collect(),
            };
            Some(Row {
                path: &self.path,
                line: i + 1,
                fields,
            })
        })
    }

    /// The rows of a listing, each with `min..=max` fields and a stamp (read by `stamp`) in the
    /// order `order` asks for, turned into items by `item`. The first bad row is the error.
    pub fn stamped_rows<S, T>(
        &self,
        separator: Separator,
        fields: (usize, usize),
        order: Monotonic<S>,
        stamp: impl Fn(&Row<'_>) -> Result<S>,
        item: impl FnMut(&Row<'_>, S) -> Result<T>,
    ) -> Result<Vec<T>>
    where
        S: PartialOrd + Copy + std::fmt::Display,
    {
        self.rows_skipping(separator, fields, order, stamp, item, None)
    }

    /// [`TextFile::stamped_rows`] for a record of samples: a row whose fields do not parse
    /// (a wrong field count, a value that is not a finite number) is one bad sample, dropped
    /// and listed in the second vector. Stamps out of order are still the error: dropping
    /// every row after a corrupted stamp far ahead would silently lose the rest of the record.
    pub fn sample_rows<S, T>(
        &self,
        separator: Separator,
        fields: (usize, usize),
        order: Monotonic<S>,
        stamp: impl Fn(&Row<'_>) -> Result<S>,
        item: impl FnMut(&Row<'_>, S) -> Result<T>,
    ) -> Result<(Vec<T>, Vec<SkippedRow>)>
    where
        S: PartialOrd + Copy + std::fmt::Display,
    {
        let mut skipped = Vec::new();
        let items =
            self.rows_skipping(separator, fields, order, stamp, item, Some(&mut skipped))?;
        Ok((items, skipped))
    }

    /// The rows as items; with `skipped`, rows that do not parse go there instead of being
    /// the error.
    fn rows_skipping<S, T>(
        &self,
        separator: Separator,
        (min, max): (usize, usize),
        mut order: Monotonic<S>,
        stamp: impl Fn(&Row<'_>) -> Result<S>,
        mut item: impl FnMut(&Row<'_>, S) -> Result<T>,
        mut skipped: Option<&mut Vec<SkippedRow>>,
    ) -> Result<Vec<T>>
    where
        S: PartialOrd + Copy + std::fmt::Display,
    {
        let mut items = Vec::new();
        for row in self.rows(separator) {
            let parsed = row.expect_fields(min, max).and_then(|()| stamp(&row));
            let parsed = match parsed {
                Ok(t) => order.check(&row, t).and_then(|()| item(&row, t)),
                Err(e) => Err(e),
            };
            match (parsed, skipped.as_deref_mut()) {
                (Ok(it), _) => items.push(it),
                (
                    Err(Error::Parse {
                        path,
                        line,
                        message,
                    }),
                    Some(skipped),
                ) => {
                    skipped.push(SkippedRow {
                        path,
                        line,
                        reason: message,
                    });
                }
                (Err(e), _) => return Err(e),
            }
        }
        Ok(items)
    }
}

/// The text of `path`; bytes that are not UTF-8 are an error naming the line and the byte
/// (the OS error of `read_to_string` names neither).
pub(crate) fn read_utf8(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(Error::io(path))?;
    utf8(path, bytes, 1)
}

/// `bytes` as text; `line` is the line of their first byte in `path`, which errors name.
pub(crate) fn utf8(path: &Path, bytes: Vec<u8>, line: usize) -> Result<String> {
    String::from_utf8(bytes).map_err(|e| {
        let bytes = e.as_bytes();
        let at = e.utf8_error().valid_up_to();
        let before = &bytes[..at];
        let column = at
            - before
                .iter()
                .rposition(|&b| b == b'\n')
                .map_or(0, |i| i + 1);
        Error::Parse {
            path: path.to_path_buf(),
            line: line + before.iter().filter(|&&b| b == b'\n').count(),
            message: format!(
                "not UTF-8: byte 0x{:02x} at column {}",
                bytes[at],
                column + 1
            ),
        }
    })
}

impl Row<'_> {
    pub fn error(&self, message: impl Into<String>) -> Error {
        Error::Parse {
            path: self.path.to_path_buf(),
            line: self.line,
            message: message.into(),
        }
    }

    /// Checks the number of fields: exactly `min` when `max == min`, else `min..=max`.
    pub fn expect_fields(&self, min: usize, max: usize) -> Result<()> {
        let n = self.fields.len();
        if n < min || n > max {
            let want = if min == max {
                format!("{min}")
            } else if max == usize::MAX {
                format!("at least {min}")
            } else {
                format!("{min} to {max}")
            };
            return Err(self.error(format!("expected {want} fields, found {n}")));
        }
        Ok(())
    }

    /// A finite number in field `i`.
    pub fn f64(&self, i: usize) -> Result<f64> {
        let s = self.field(i)?;
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(_) => Err(self.error(format!("field {} is not finite: {s:?}", i + 1))),
            Err(_) => Err(self.error(format!("field {} is not a number: {s:?}", i + 1))),
        }
    }

    /// Three finite numbers from field `i` on.
    pub fn vector3(&self, i: usize) -> Result<nalgebra::Vector3<f64>> {
        Ok(nalgebra::Vector3::new(
            self.f64(i)?,
            self.f64(i + 1)?,
            self.f64(i + 2)?,
        ))
    }

    /// An integer in field `i` (nanosecond stamps).
    pub fn i64(&self, i: usize) -> Result<i64> {
        let s = self.field(i)?;
        s.parse::<i64>()
            .map_err(|_| self.error(format!("field {} is not an integer: {s:?}", i + 1)))
    }

    /// A nanosecond stamp in field `i`: an integer, or one written with a decimal fraction
    /// (`1403715274312143104.0000000000`, as some ground-truth exports are), rounded to the
    /// nearest nanosecond.
    pub fn nanoseconds(&self, i: usize) -> Result<i64> {
        let s = self.field(i)?;
        let (whole, fraction) = s.split_once('.').unwrap_or((s, ""));
        let not_stamp = || self.error(format!("field {} is not a nanosecond stamp: {s:?}", i + 1));
        if !fraction.bytes().all(|b| b.is_ascii_digit()) {
            return Err(not_stamp());
        }
        let ns = whole.parse::<i64>().map_err(|_| not_stamp())?;
        let up = fraction.as_bytes().first().is_some_and(|&d| d >= b'5');
        let step = if whole.starts_with('-') { -1 } else { 1 };
        ns.checked_add(if up { step } else { 0 })
            .ok_or_else(not_stamp)
    }

    pub fn field(&self, i: usize) -> Result<&str> {
        self.fields
            .get(i)
            .copied()
            .ok_or_else(|| self.error(format!("missing field {}", i + 1)))
    }
}

/// Checks the order of stamps, remembering the previous row: listings of sensor data need
/// strictly increasing stamps, trajectory files only non-decreasing ones (real ground truths and
/// estimates repeat a stamp now and then, and evo evaluates them).
pub(crate) struct Monotonic<T> {
    previous: Option<T>,
    allow_equal: bool,
}

impl<T: PartialOrd + Copy + std::fmt::Display> Monotonic<T> {
    /// Each stamp after the previous one.
    pub fn strict() -> Self {
        Self {
            previous: None,
            allow_equal: false,
        }
    }

    /// Each stamp equal to or after the previous one.
    pub fn non_decreasing() -> Self {
        Self {
            previous: None,
            allow_equal: true,
        }
    }

    pub fn check(&mut self, row: &Row<'_>, stamp: T) -> Result<()> {
        if let Some(previous) = self.previous {
            let order = stamp.partial_cmp(&previous);
            let ok = order == Some(std::cmp::Ordering::Greater)
                || (self.allow_equal && order == Some(std::cmp::Ordering::Equal));
            if !ok {
                return Err(Error::NonMonotonic {
                    path: row.path.to_path_buf(),
                    line: row.line,
                    stamp: stamp.to_string(),
                    previous: previous.to_string(),
                    allowed: if self.allow_equal {
                        "not before"
                    } else {
                        "after"
                    },
                });
            }
        }
        self.previous = Some(stamp);
        Ok(())
    }
}
