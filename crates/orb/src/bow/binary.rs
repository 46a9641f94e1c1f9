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

use std::io::Read;
use std::path::Path;

use super::scoring::{Scoring, Weighting};
use super::vocabulary::{NodeArrays, TreeShape, Vocabulary};
use crate::error::{Error, Result};

/// The first eight bytes of a binary vocabulary.
pub const MAGIC: [u8; 8] = *b"SLAMBOW\0";
/// The version this crate writes and reads.
pub const VERSION: u32 = 1;
const HEADER: usize = 36;
const PER_NODE: usize = 4 + 1 + 32 + 8;

/// Bytes read (and checksummed) at a time: loading streams the file instead of holding it,
/// so a large vocabulary costs the memory of its arrays only.
const CHUNK: usize = 1 << 16;

impl Vocabulary {
    /// Reads a binary vocabulary written by [`Vocabulary::save_binary`].
    pub fn load_binary(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let io = |e: std::io::Error| Error::Io {
            path: name.clone(),
            message: e.to_string(),
        };
        let file = std::fs::File::open(path).map_err(io)?;
        let len = file.metadata().map_err(io)?.len();
        decode(file, len, &name)
    }

    /// Decodes a binary vocabulary held in memory.
    pub fn from_binary(bytes: &[u8]) -> Result<Self> {
        decode(bytes, bytes.len() as u64, "<memory>")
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

/// Reads `count` items of `size` bytes, checksummed, handing them over a chunk at a time.
fn section(
    r: &mut impl Read,
    crc: &mut crc32fast::Hasher,
    buf: &mut [u8],
    count: usize,
    size: usize,
    mut items: impl FnMut(std::slice::ChunksExact<'_, u8>),
) -> std::io::Result<()> {
    let per_chunk = buf.len() / size;
    let mut left = count;
    while left > 0 {
        let m = left.min(per_chunk);
        let chunk = &mut buf[..m * size];
        r.read_exact(chunk)?;
        crc.update(chunk);
        items(chunk.chunks_exact(size));
        left -= m;
    }
    Ok(())
}

fn decode(mut r: impl Read, len: u64, path: &str) -> Result<Vocabulary> {
    let err = |message: String| Error::Format {
        path: path.to_string(),
        message,
    };
    let truncated = |e: std::io::Error| err(format!("{e} (truncated?)"));
    if len < (HEADER + 4) as u64 {
        return Err(err(format!(
            "{len} bytes: shorter than the {}-byte header (truncated?)",
            HEADER + 4
        )));
    }
    let mut head = [0u8; HEADER];
    r.read_exact(&mut head).map_err(truncated)?;
    if !is_binary(&head) {
        return Err(err("no `SLAMBOW` magic: not a binary vocabulary".into()));
    }
    let u32_at = |o: usize| u32::from_le_bytes([head[o], head[o + 1], head[o + 2], head[o + 3]]);
    let version = u32_at(8);
    if version != VERSION {
        return Err(err(format!(
            "format version {version}, this reader knows {VERSION}"
        )));
    }
    let mut n_bytes = [0u8; 8];
    n_bytes.copy_from_slice(&head[28..36]);
    let n = u64::from_le_bytes(n_bytes);
    let expected = n
        .checked_mul(PER_NODE as u64)
        .and_then(|b| b.checked_add((HEADER + 4) as u64))
        .filter(|_| usize::try_from(n).is_ok())
        .ok_or_else(|| err(format!("node count {n} is impossible")))?;
    if len != expected {
        return Err(err(format!(
            "{len} bytes, {n} nodes need {expected} ({})",
            if len < expected {
                "truncated"
            } else {
                "trailing bytes"
            }
        )));
    }
    let n = n as usize;
    let mut crc = crc32fast::Hasher::new();
    crc.update(&head);
    let mut buf = vec![0u8; CHUNK];
    // node arrays with the root at index 0
    let mut a = NodeArrays {
        parents: Vec::with_capacity(n + 1),
        is_leaf: Vec::with_capacity(n + 1),
        descriptors: Vec::with_capacity(n + 1),
        weights: Vec::with_capacity(n + 1),
    };
    a.parents.push(0);
    a.is_leaf.push(false);
    a.descriptors.push([0; 4]);
    a.weights.push(0.0);
    let mut flags_ok = true;
    let word = |b: &[u8]| {
        let mut x = [0u8; 8];
        x.copy_from_slice(b);
        u64::from_le_bytes(x)
    };
    (|| -> std::io::Result<()> {
        section(&mut r, &mut crc, &mut buf, n, 4, |c| {
            let p = c.map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
            a.parents.extend(p);
        })?;
        section(&mut r, &mut crc, &mut buf, n, 1, |c| {
            for b in c {
                flags_ok &= b[0] <= 1;
                a.is_leaf.push(b[0] == 1);
            }
        })?;
        section(&mut r, &mut crc, &mut buf, n, 32, |c| {
            let d = c.map(|b| std::array::from_fn(|i| word(&b[8 * i..8 * i + 8])));
            a.descriptors.extend(d);
        })?;
        section(&mut r, &mut crc, &mut buf, n, 8, |c| {
            a.weights.extend(c.map(|b| f64::from_bits(word(b))));
        })
    })()
    .map_err(truncated)?;
    let mut stored = [0u8; 4];
    r.read_exact(&mut stored).map_err(truncated)?;
    let (stored, actual) = (u32::from_le_bytes(stored), crc.finalize());
    if stored != actual {
        return Err(err(format!(
            "checksum {actual:08x} differs from the stored {stored:08x} (corrupt)"
        )));
    }
    if !flags_ok {
        return Err(err("a leaf flag is neither 0 nor 1".into()));
    }
    let code = |o: usize| i64::from(u32_at(o));
    let shape = TreeShape {
        k: u32_at(12) as usize,
        levels: u32_at(16) as usize,
        scoring: Scoring::from_code(code(20))?,
        weighting: Weighting::from_code(code(24))?,
    };
    Vocabulary::from_arrays(shape, a)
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
