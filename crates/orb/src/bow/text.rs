//! DBoW2's text format as ORB-SLAM2 reads and writes it (`ORBvoc.txt`):
//!
//! ```text
//! k L  scoring weighting
//! parent is_leaf b0 b1 ... b31  weight        (one line per node 1, 2, ...; root implicit)
//! ```
//!
//! ORB-SLAM2's writer puts two spaces before the scoring code and before the weight (each
//! byte is followed by a space); the reader splits on any white space. Weights are written
//! as the shortest decimal that reads back to the same `f64`, so a file we write loads back
//! to the identical vocabulary (ORB-SLAM2 prints 6 significant digits; its files keep their
//! text through a load and save here, but for an exponent such as `1e-05`).

use std::fmt::Write as _;
use std::path::Path;

use super::scoring::{Scoring, Weighting};
use super::vocabulary::{Node, TreeShape, Vocabulary};
use crate::error::{Error, Result};

impl Vocabulary {
    /// Reads a DBoW2 / ORB-SLAM2 text vocabulary.
    pub fn load_text(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| Error::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        parse(&text, &path.display().to_string())
    }

    /// Parses a DBoW2 / ORB-SLAM2 text vocabulary held in memory.
    pub fn from_text(text: &str) -> Result<Self> {
        parse(text, "<memory>")
    }

    /// Writes the vocabulary in ORB-SLAM2's text layout.
    pub fn save_text(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        std::fs::write(path, self.to_text()).map_err(|e| Error::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })
    }

    /// The vocabulary in ORB-SLAM2's text layout.
    pub fn to_text(&self) -> String {
        let s = self.shape();
        // ~ 4 characters per byte and 20 for the rest of a line
        let mut out = String::with_capacity(self.node_count() * 150);
        let _ = writeln!(
            out,
            "{} {}  {} {}",
            s.k, s.levels, s.scoring as i32, s.weighting as i32
        );
        for node in self.nodes() {
            let _ = write!(out, "{} {} ", node.parent, u8::from(node.is_leaf));
            for b in node.descriptor {
                let _ = write!(out, "{b} ");
            }
            let _ = writeln!(out, " {}", node.weight);
        }
        out
    }
}

fn parse(text: &str, path: &str) -> Result<Vocabulary> {
    let err = |line: usize, message: String| Error::Parse {
        path: path.to_string(),
        line,
        message,
    };
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    let (_, header) = lines
        .next()
        .ok_or_else(|| err(1, "empty file: no `k L scoring weighting` line".into()))?;
    let head: Vec<&str> = header.split_ascii_whitespace().collect();
    let [k, levels, scoring, weighting] = head[..] else {
        return Err(err(
            1,
            format!("expected `k L scoring weighting`, found {header:?}"),
        ));
    };
    let int = |tok: &str, what: &str| -> Result<i64> {
        tok.parse::<i64>()
            .map_err(|_| err(1, format!("{what} {tok:?} is not an integer")))
    };
    let (k, levels) = (int(k, "k")?, int(levels, "L")?);
    let shape = TreeShape {
        k: usize::try_from(k).map_err(|_| err(1, format!("negative k {k}")))?,
        levels: usize::try_from(levels).map_err(|_| err(1, format!("negative L {levels}")))?,
        scoring: Scoring::from_code(int(scoring, "scoring")?).map_err(|e| err(1, e.to_string()))?,
        weighting: Weighting::from_code(int(weighting, "weighting")?)
            .map_err(|e| err(1, e.to_string()))?,
    };
    shape.validate().map_err(|e| err(1, e.to_string()))?;

    let mut nodes = Vec::new();
    for (no, line) in lines {
        let mut tokens = line.split_ascii_whitespace();
        let Some(first) = tokens.next() else {
            continue; // blank lines (e.g. at the end) carry nothing
        };
        let parent = first
            .parse::<u32>()
            .map_err(|_| err(no, format!("parent id {first:?} is not a node id")))?;
        let mut next = |what: &str| {
            tokens.next().ok_or_else(|| {
                err(
                    no,
                    format!("line ends before the {what} (truncated?): expected 35 fields"),
                )
            })
        };
        let leaf = next("leaf flag")?;
        let is_leaf = leaf
            .parse::<i64>()
            .map_err(|_| err(no, format!("leaf flag {leaf:?} is not an integer")))?
            > 0;
        let mut descriptor = [0u8; 32];
        for (i, b) in descriptor.iter_mut().enumerate() {
            let tok = next("32 descriptor bytes")?;
            *b = tok
                .parse::<u8>()
                .map_err(|_| err(no, format!("descriptor byte {i} {tok:?} is not in 0..=255")))?;
        }
        let w = next("weight")?;
        let weight = w
            .parse::<f64>()
            .map_err(|_| err(no, format!("weight {w:?} is not a number")))?;
        if let Some(extra) = tokens.next() {
            return Err(err(
                no,
                format!("unexpected field {extra:?} after the weight"),
            ));
        }
        nodes.push(Node {
            parent,
            descriptor,
            weight,
            is_leaf,
        });
    }
    Vocabulary::from_nodes(shape, &nodes).map_err(|e| match e {
        Error::InvalidVocabulary(m) => {
            Error::InvalidVocabulary(format!("{path}: {m} (node n is on line n + 1)"))
        }
        other => other,
    })
}
