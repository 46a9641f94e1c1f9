//! Our binary vocabulary format: the same nodes as the text format, as little-endian
//! arrays a load can copy instead of parse, with a checksum so corruption is an error and
//! not a silently different vocabulary.
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 8 | magic `SLAMBOW\0` |
//! | 8 | 4 | format version (1) |
//! | 12 | 4 | k |
//! | 16 | 4 | L |
//! | 20 | 4 | scoring code (DBoW2's) |
//! | 24 | 4 | weighting code (DBoW2's) |
//! | 28 | 8 | n, nodes below the root |
//! | 36 | 4n | parent of node 1..=n |
//! | | n | leaf flag (0 or 1) |
//! | | 32n | descriptors |
//! | | 8n | weights (`f64`) |
//! | end - 4 | 4 | CRC-32 (IEEE) of all bytes before it |

use std::path::Path;

use super::scoring::{Scoring, Weighting};
use super::vocabulary::{Node, TreeShape, Vocabulary};
use crate::error::{Error, Result};

/// The first eight bytes of a binary vocabulary.
pub const MAGIC: [u8; 8] = *b"SLAMBOW\0";
/// The version this crate writes and reads.
pub const VERSION: u32 = 1;
const HEADER: usize = 36;
const PER_NODE: usize = 4 + 1 + 32 + 8;

impl Vocabulary {
    /// Reads a binary vocabulary written by [`Vocabulary::save_binary`].
    pub fn load_binary(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| Error::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        decode(&bytes, &path.display().to_string())
    }

    /// Decodes a binary vocabulary held in memory.
    pub fn from_binary(bytes: &[u8]) -> Result<Self> {
        decode(bytes, "<memory>")
    }

    /// Writes the vocabulary in the binary format.
    pub fn save_binary(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        std::fs::write(path, self.to_binary()).map_err(|e| Error::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })
    }

    /// The vocabulary in the binary format.
    pub fn to_binary(&self) -> Vec<u8> {
        let s = self.shape();
        let n = self.node_count() - 1;
        let mut out = Vec::with_capacity(HEADER + n * PER_NODE + 4);
        out.extend_from_slice(&MAGIC);
        for v in [
            VERSION,
            s.k as u32,
            s.levels as u32,
            s.scoring as u32,
            s.weighting as u32,
        ] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&(n as u64).to_le_bytes());
        out.extend(self.nodes().flat_map(|nd| nd.parent.to_le_bytes()));
        out.extend(self.nodes().map(|nd| u8::from(nd.is_leaf)));
        out.extend(self.nodes().flat_map(|nd| nd.descriptor));
        out.extend(self.nodes().flat_map(|nd| nd.weight.to_le_bytes()));
        let crc = crc32fast::hash(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        out
    }
}

/// Whether `bytes` start like a binary vocabulary (to tell the two formats apart).
pub fn is_binary(bytes: &[u8]) -> bool {
    bytes.starts_with(&MAGIC)
}

fn decode(bytes: &[u8], path: &str) -> Result<Vocabulary> {
    let err = |message: String| Error::Format {
        path: path.to_string(),
        message,
    };
    if bytes.len() < HEADER + 4 {
        return Err(err(format!(
            "{} bytes: shorter than the {}-byte header (truncated?)",
            bytes.len(),
            HEADER + 4
        )));
    }
    if !is_binary(bytes) {
        return Err(err("no `SLAMBOW` magic: not a binary vocabulary".into()));
    }
    let u32_at =
        |o: usize| u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    let version = u32_at(8);
    if version != VERSION {
        return Err(err(format!(
            "format version {version}, this reader knows {VERSION}"
        )));
    }
    let mut n_bytes = [0u8; 8];
    n_bytes.copy_from_slice(&bytes[28..36]);
    let n = u64::from_le_bytes(n_bytes);
    let expected = usize::try_from(n)
        .ok()
        .and_then(|n| n.checked_mul(PER_NODE))
        .and_then(|b| b.checked_add(HEADER + 4))
        .ok_or_else(|| err(format!("node count {n} is impossible")))?;
    if bytes.len() != expected {
        return Err(err(format!(
            "{} bytes, {n} nodes need {expected} ({})",
            bytes.len(),
            if bytes.len() < expected {
                "truncated"
            } else {
                "trailing bytes"
            }
        )));
    }
    let body = &bytes[..expected - 4];
    let stored = u32_at(expected - 4);
    let actual = crc32fast::hash(body);
    if stored != actual {
        return Err(err(format!(
            "checksum {actual:08x} differs from the stored {stored:08x} (corrupt)"
        )));
    }
    let code = |o: usize| i64::from(u32_at(o));
    let shape = TreeShape {
        k: u32_at(12) as usize,
        levels: u32_at(16) as usize,
        scoring: Scoring::from_code(code(20))?,
        weighting: Weighting::from_code(code(24))?,
    };
    let n = n as usize;
    let (parents, rest) = body[HEADER..].split_at(4 * n);
    let (leaves, rest) = rest.split_at(n);
    let (descriptors, weights) = rest.split_at(32 * n);
    let nodes: Vec<Node> = parents
        .chunks_exact(4)
        .zip(leaves)
        .zip(descriptors.chunks_exact(32))
        .zip(weights.chunks_exact(8))
        .map(|(((p, &l), d), w)| {
            let mut descriptor = [0u8; 32];
            descriptor.copy_from_slice(d);
            let mut wb = [0u8; 8];
            wb.copy_from_slice(w);
            Node {
                parent: u32::from_le_bytes([p[0], p[1], p[2], p[3]]),
                descriptor,
                weight: f64::from_le_bytes(wb),
                is_leaf: l != 0,
            }
        })
        .collect();
    if let Some(i) = leaves.iter().position(|&l| l > 1) {
        return Err(err(format!(
            "leaf flag {} of node {} is not 0 or 1",
            leaves[i],
            i + 1
        )));
    }
    Vocabulary::from_nodes(shape, &nodes)
}

#[cfg(feature = "serde")]
impl serde::Serialize for Vocabulary {
    /// As the bytes of the binary format.
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_bytes(&self.to_binary())
    }
}

#[cfg(feature = "serde")]
impl<'de> serde::Deserialize<'de> for Vocabulary {
    /// From the bytes of the binary format, validated as a file would be.
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let bytes: Vec<u8> = serde::Deserialize::deserialize(d)?;
        Vocabulary::from_binary(&bytes).map_err(serde::de::Error::custom)
    }
}
