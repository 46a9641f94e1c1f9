//! Maps that outlive the process: [`Atlas::save`] and [`Atlas::load`] (every map of the atlas),
//! [`Map::save`] and [`Map::load`] (one map).
//!
//! A map file is a 24-byte header and a payload:
//!
//! | bytes | content |
//! |---|---|
//! | 0..8 | [`MAGIC`], `SLAMMAP\0` |
//! | 8..12 | [`FORMAT_VERSION`], u32 little-endian |
//! | 12..20 | payload length in bytes, u64 little-endian |
//! | 20..24 | CRC-32 (IEEE) of the payload, u32 little-endian |
//! | 24.. | the payload: postcard of the vocabulary's [`VocabularyFingerprint`] (if the maps have a keyframe database) and the whole [`Map`]s, oldest first, the active one last |
//!
//! Version 1 held one map; it is still read (as an atlas of that map).
//!
//! The map goes whole (keyframes with their frames and IMU states, points with their
//! observations and counters, covisibility and spanning tree, the keyframe database, loop
//! edges, erased keyframes' anchors, the IMU initialisation); only the frames' grids are left
//! out and rebuilt. A file is written to a temporary file in the same folder, synced, and renamed
//! over the target (then the folder is synced), so a crash leaves the old file or the new one,
//! never a torn one. Loading checks
//! the header, the length, the checksum, then the map's own consistency: every id referred to
//! exists and every keypoint index is in range, so that a file that passes never makes the
//! pipeline panic.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use slam_orb::bow::Vocabulary;

use super::atlas::Atlas;
use super::ids::{KeyFrameId, MapId};
use super::store::Map;
use crate::error::{Error, Result};

/// The first bytes of a map file.
pub const MAGIC: [u8; 8] = *b"SLAMMAP\0";

/// The version of the format this build writes (it reads this and version 1, one map).
pub const FORMAT_VERSION: u32 = 2;
/// The version whose payload held one map.
const ONE_MAP_VERSION: u32 = 1;

/// Bytes before the payload.
const HEADER_LEN: usize = 24;

/// What identifies a vocabulary: a map's bag-of-words vectors mean nothing under another.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct VocabularyFingerprint {
    /// Its words.
    pub words: u64,
    /// CRC-32 of its nodes (parent, descriptor, weight, leaf flag in id order).
    pub nodes_crc: u32,
}

impl VocabularyFingerprint {
    /// The fingerprint of `vocabulary`.
    pub fn of(vocabulary: &Vocabulary) -> Self {
        let mut crc = crc32fast::Hasher::new();
        for node in vocabulary.nodes() {
            crc.update(&node.parent.to_le_bytes());
            crc.update(&node.descriptor);
            crc.update(&node.weight.to_bits().to_le_bytes());
            crc.update(&[u8::from(node.is_leaf)]);
        }
        Self {
            words: vocabulary.word_count() as u64,
            nodes_crc: crc.finalize(),
        }
    }
}

/// What is wrong with a map file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MapFileProblem {
    /// Reading or writing failed.
    #[error("{0}")]
    Io(String),
    /// The file does not start with [`MAGIC`].
    #[error("not a map file (wrong magic bytes)")]
    NotAMapFile,
    /// The file's format version is not one this build reads.
    #[error("format version {found}, this build reads versions 1 to {FORMAT_VERSION}")]
    Version {
        /// The file's.
        found: u32,
    },
    /// The file is shorter or longer than its header says.
    #[error("{got} bytes, the header says {expected}")]
    Length {
        /// Header plus payload length.
        expected: u64,
        /// The file's size.
        got: u64,
    },
    /// The payload's CRC-32 differs from the header's.
    #[error("checksum {computed:08x}, the header says {stored:08x} (corrupted)")]
    Checksum {
        /// In the header.
        stored: u32,
        /// Of the payload.
        computed: u32,
    },
    /// The payload does not decode as a map.
    #[error("payload does not decode: {0}")]
    Decode(String),
    /// The decoded map contradicts itself.
    #[error("inconsistent map: {0}")]
    Inconsistent(String),
    /// The map was built with another vocabulary than the one given.
    #[error("made with another vocabulary ({} words, nodes crc {:08x}) than the one given ({} words, {:08x})", file.words, file.nodes_crc, given.words, given.nodes_crc)]
    Vocabulary {
        /// The file's.
        file: VocabularyFingerprint,
        /// The given one's.
        given: VocabularyFingerprint,
    },
}

/// The payload: written borrowing the maps, read owning them (version 1: `M` one map).
#[derive(serde::Serialize, serde::Deserialize)]
struct Payload<M> {
    vocabulary: Option<VocabularyFingerprint>,
    map: M,
}

fn error(path: &Path, problem: MapFileProblem) -> Error {
    Error::MapFile {
        path: path.to_path_buf(),
        problem,
    }
}

fn io_error(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |e| error(path, MapFileProblem::Io(e.to_string()))
}

impl Atlas {
    /// Writes every map of the atlas to `path` (see the module's format), recording the
    /// fingerprint of the `vocabulary` their keyframe databases were made with.
    pub fn save(&self, path: &Path, vocabulary: Option<&Vocabulary>) -> Result<()> {
        write(path, self.maps().collect(), vocabulary)
    }

    /// Reads an atlas written by [`Atlas::save`] (or a map by [`Map::save`]): its maps in
    /// their order, numbered from 0, the last one active; with a `vocabulary`, refuses maps
    /// whose keyframe databases were made with another one. Every problem of the file is an
    /// [`Error::MapFile`] naming it, keyframe or point ids shared by two maps included.
    pub fn load(path: &Path, vocabulary: Option<&Vocabulary>) -> Result<Atlas> {
        let maps = read(path, vocabulary)?;
        let mut ids = std::collections::BTreeSet::new();
        for map in &maps {
            let keyframes = map.keyframes.keys().map(|k| ("keyframe", k.0));
            let points = map.points.keys().map(|p| ("point", p.0));
            if let Some((what, id)) = keyframes.chain(points).find(|&id| !ids.insert(id)) {
                let problem = format!("{what} {id} is in two maps");
                return Err(error(path, MapFileProblem::Inconsistent(problem)));
            }
        }
        let mut maps = maps.into_iter();
        let mut atlas = Atlas::from(maps.next().unwrap_or_default());
        for map in maps {
            atlas.push_loaded(map);
        }
        Ok(atlas)
    }
}

impl Map {
    /// Writes the map alone to `path` (an atlas of one map, see [`Atlas::save`]).
    pub fn save(&self, path: &Path, vocabulary: Option<&Vocabulary>) -> Result<()> {
        write(path, vec![self], vocabulary)
    }

    /// Reads a map written by [`Map::save`] (as [`Atlas::load`] does); a file of several maps
    /// is refused: [`Atlas::load`] reads it.
    pub fn load(path: &Path, vocabulary: Option<&Vocabulary>) -> Result<Map> {
        let mut maps = read(path, vocabulary)?;
        match maps.len() {
            1 => Ok(maps.remove(0)),
            n => Err(error(
                path,
                MapFileProblem::Inconsistent(format!("{n} maps where one was expected (an atlas)")),
            )),
        }
    }
}

/// Writes `maps` (oldest first, the active one last) to `path`.
fn write(path: &Path, maps: Vec<&Map>, vocabulary: Option<&Vocabulary>) -> Result<()> {
    let payload = Payload {
        vocabulary: vocabulary.map(VocabularyFingerprint::of),
        map: maps,
    };
    let payload = postcard::to_allocvec(&payload)
        .map_err(|e| error(path, MapFileProblem::Decode(e.to_string())))?;
    let mut bytes = Vec::with_capacity(HEADER_LEN + payload.len());
    bytes.extend_from_slice(&MAGIC);
    bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
    bytes.extend_from_slice(&payload);
    replace_file(path, |file| file.write_all(&bytes)).map_err(io_error(path))
}

/// The maps of the file at `path`, each checked, numbered from 0 in their order.
fn read(path: &Path, vocabulary: Option<&Vocabulary>) -> Result<Vec<Map>> {
    let bytes = fs::read(path).map_err(io_error(path))?;
    let (version, payload) = check_container(&bytes).map_err(|p| error(path, p))?;
    let decode = |e: postcard::Error| error(path, MapFileProblem::Decode(e.to_string()));
    let (file, mut maps) = if version == ONE_MAP_VERSION {
        let one = postcard::from_bytes::<Payload<Map>>(payload).map_err(decode)?;
        (one.vocabulary, vec![one.map])
    } else {
        let all = postcard::from_bytes::<Payload<Vec<Map>>>(payload).map_err(decode)?;
        (all.vocabulary, all.map)
    };
    if let (Some(file), Some(given)) = (file, vocabulary.map(VocabularyFingerprint::of))
        && file != given
    {
        return Err(error(path, MapFileProblem::Vocabulary { file, given }));
    }
    if maps.is_empty() {
        let problem = MapFileProblem::Inconsistent("no map".into());
        return Err(error(path, problem));
    }
    for (i, map) in maps.iter_mut().enumerate() {
        check_consistency(map).map_err(|m| error(path, MapFileProblem::Inconsistent(m)))?;
        for kf in map.keyframes.values_mut() {
            kf.rebuild_grid();
        }
        map.id = MapId(i as u64);
    }
    Ok(maps)
}

/// Replaces `path` by what `write` puts into a temporary file beside it: synced, then renamed
/// over `path`, and the folder synced so that the rename lasts. A failure (or a kill) before
/// the rename leaves the previous file as it was; the temporary file of a failure is removed.
pub(super) fn replace_file(
    path: &Path,
    write: impl FnOnce(&mut fs::File) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let temporary = temporary_path(path);
    let written = fs::File::create(&temporary).and_then(|mut file| {
        write(&mut file)?;
        file.sync_all()
    });
    if let Err(e) = written.and_then(|()| fs::rename(&temporary, path)) {
        // Best effort: the temporary file is of no use to anyone.
        let _ = fs::remove_file(&temporary);
        return Err(e);
    }
    sync_folder(path)
}

/// Syncs the folder holding `path`, which makes a rename in it durable (POSIX); other
/// systems cannot open a folder as a file and have nothing to do.
fn sync_folder(path: &Path) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        let folder = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        fs::File::open(folder)?.sync_all()?;
    }
    #[cfg(not(unix))]
    let _ = path;
    Ok(())
}

/// `path.tmp.<pid>` beside `path`: the same file system, so the rename is atomic.
pub(super) fn temporary_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(format!(".tmp.{}", std::process::id()));
    path.with_file_name(name)
}

/// The format version and payload of a file whose header, length and checksum hold.
fn check_container(bytes: &[u8]) -> std::result::Result<(u32, &[u8]), MapFileProblem> {
    let Some((header, payload)) = bytes.split_at_checked(HEADER_LEN) else {
        return Err(
            if bytes.len() >= MAGIC.len() && bytes[..MAGIC.len()] != MAGIC {
                MapFileProblem::NotAMapFile
            } else {
                MapFileProblem::Length {
                    expected: HEADER_LEN as u64,
                    got: bytes.len() as u64,
                }
            },
        );
    };
    let field = |range: std::ops::Range<usize>| &header[range];
    if field(0..8) != MAGIC {
        return Err(MapFileProblem::NotAMapFile);
    }
    let le4 =
        |r: std::ops::Range<usize>| u32::from_le_bytes(field(r).try_into().unwrap_or_default());
    let found = le4(8..12);
    if !(ONE_MAP_VERSION..=FORMAT_VERSION).contains(&found) {
        return Err(MapFileProblem::Version { found });
    }
    let length = u64::from_le_bytes(field(12..20).try_into().unwrap_or_default());
    if length != payload.len() as u64 {
        return Err(MapFileProblem::Length {
            expected: (HEADER_LEN as u64).saturating_add(length),
            got: bytes.len() as u64,
        });
    }
    let stored = le4(20..24);
    let computed = crc32fast::hash(payload);
    if stored != computed {
        return Err(MapFileProblem::Checksum { stored, computed });
    }
    Ok((found, payload))
}

/// Whether the map refers only to keyframes and points it has, at keypoints they have, both
/// directions of each observation agreeing; else what is wrong.
fn check_consistency(map: &Map) -> std::result::Result<(), String> {
    for (id, kf) in &map.keyframes {
        let frame = kf.frame();
        let n = frame.keypoints.len();
        let lengths = [
            frame.descriptors.len(),
            frame.u_right.len(),
            frame.depth.len(),
            frame.map_points.len(),
            frame.outliers.len(),
        ];
        if kf.id() != *id || id.0 >= map.next_keyframe || lengths.iter().any(|l| *l != n) {
            return Err(format!("keyframe {} is malformed", id.0));
        }
        for (index, mp) in frame.map_points.iter().enumerate() {
            let Some(mp) = mp else { continue };
            let back = map.points.get(mp).and_then(|p| p.observations().get(id));
            if back != Some(&index) {
                return Err(format!(
                    "keyframe {} keypoint {index} refers to point {} which does not list it",
                    id.0, mp.0
                ));
            }
        }
    }
    for (id, point) in &map.points {
        if point.id() != *id || id.0 >= map.next_point || point.observations().is_empty() {
            return Err(format!("point {} is malformed", id.0));
        }
        for (kf, index) in point.observations() {
            let forth = map.keyframes.get(kf).and_then(|k| k.map_point(*index));
            if forth != Some(*id) {
                return Err(format!(
                    "point {} lists keyframe {} keypoint {index}, which does not see it",
                    id.0, kf.0
                ));
            }
        }
    }
    let exists = |kf: &KeyFrameId| map.keyframes.contains_key(kf);
    let anchored = |kf: &KeyFrameId| exists(kf) || map.erased.contains_key(kf);
    let missing = |what: &str, kf: KeyFrameId| Err(format!("{what} refers to keyframe {}", kf.0));
    if let Some(kf) = map
        .covisibility
        .referenced()
        .into_iter()
        .find(|k| !exists(k))
    {
        return missing("the covisibility graph", kf);
    }
    if let Some(database) = &map.database {
        let Some(mut keyframes) = database.checked_keyframes() else {
            return Err("the keyframe database's indexes disagree".into());
        };
        if let Some(kf) = keyframes.find(|k| !exists(k)) {
            return missing("the keyframe database", kf);
        }
    }
    if let Some(&(a, b)) = map
        .loop_edges
        .iter()
        .find(|(a, b)| !exists(a) || !exists(b))
    {
        return missing("a loop edge", if exists(&a) { b } else { a });
    }
    if let Some((kf, _)) = map
        .erased
        .iter()
        .find(|(kf, (parent, _))| exists(kf) || !anchored(parent))
    {
        return missing("an erased keyframe's anchor", *kf);
    }
    if let Some(imu) = &map.imu
        && imu.estimate.velocities.len() != imu.keyframes.len()
    {
        return Err("the IMU initialisation has a velocity per keyframe missing".into());
    }
    Ok(())
}
