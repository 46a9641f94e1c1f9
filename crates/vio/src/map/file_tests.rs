//! Map files: a saved map loads back the same, and a damaged file is an error, never a panic.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use nalgebra::Vector3;
use proptest::prelude::*;
use slam_orb::bow::{BowVector, FeatureVector, Scoring};
use slam_preint::ImuBias;

use super::file::{replace_file, temporary_path};
use super::tests::{check_consistent, frame, three_keyframes};
use super::*;
use crate::error::Error;

/// A folder of its own for each test, under the target dir's temporary folder.
fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("slam-vio-map-file-{test}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A map with something in every part: keyframes with IMU states, points, a database, a loop
/// edge, an erased keyframe's anchor, a loop correction.
fn rich_map() -> Map {
    let mut map = Map::new();
    let ([a, b, c], points) = three_keyframes(&mut map);
    let mut fd = frame(40, 1.5);
    for (i, p) in points.iter().enumerate().skip(5).take(25) {
        fd.map_points[i] = Some(*p);
    }
    let d = map.add_keyframe(&fd).unwrap();
    let bow = |words: &[u32]| BowVector::from_pairs(words.iter().map(|&w| (w, 0.5)).collect());
    for (kf, words) in [
        (a, [1, 2, 3]),
        (b, [3, 4, 5]),
        (c, [5, 6, 7]),
        (d, [1, 7, 9]),
    ] {
        map.add_to_database(kf, bow(&words), FeatureVector::default(), Scoring::L1);
    }
    let imu = KeyFrameImu {
        velocity: Vector3::new(0.1, -0.2, 0.3),
        bias: ImuBias {
            gyro: Vector3::new(1e-3, 2e-3, 3e-3),
            accel: Vector3::new(0.01, 0.02, 0.03),
        },
    };
    map.set_keyframe_imu(a, imu);
    map.add_loop_edge(a, d);
    map.erase_keyframe(b);
    map.mark_corrected();
    map.mark_visible(points[7]);
    check_consistent(&map);
    map
}

/// The map's every serialised field (all but the grids, which are rebuilt).
fn bytes_of(map: &Map) -> Vec<u8> {
    postcard::to_allocvec(map).unwrap()
}

fn problem(result: crate::Result<Map>) -> MapFileProblem {
    match result {
        Err(Error::MapFile { problem, .. }) => problem,
        other => panic!("expected a map-file error, got {other:?}"),
    }
}

#[test]
fn a_saved_map_loads_back_the_same() {
    let map = rich_map();
    let path = scratch("roundtrip").join("map.bin");
    map.save(&path, None).unwrap();
    let loaded = Map::load(&path, None).unwrap();
    check_consistent(&loaded);
    assert_eq!(bytes_of(&loaded), bytes_of(&map), "every field bit for bit");
    assert_eq!(loaded.keyframe_count(), map.keyframe_count());
    assert_eq!(loaded.point_count(), map.point_count());
    for (k, l) in map.keyframes().zip(loaded.keyframes()) {
        assert_eq!(k.id(), l.id());
        assert_eq!(k.t_cw(), l.t_cw());
        assert_eq!(k.imu(), l.imu());
        assert_eq!(map.keyframe_pose(k.id()), loaded.keyframe_pose(k.id()));
        let neighbours = |m: &Map| m.covisibility().neighbours(k.id()).collect::<Vec<_>>();
        assert_eq!(neighbours(&map), neighbours(&loaded));
        assert_eq!(
            map.covisibility().parent(k.id()),
            loaded.covisibility().parent(k.id())
        );
        let near = |f: &crate::Frame| f.grid.features_in_area(20.0, 20.0, 8.0, 0, None);
        assert_eq!(near(k.frame()), near(l.frame()), "the grid is rebuilt");
        assert!(!near(l.frame()).is_empty());
    }
    for (p, q) in map.points().zip(loaded.points()) {
        assert_eq!(
            (p.id(), p.position(), p.observations()),
            (q.id(), q.position(), q.observations())
        );
        assert_eq!((p.visible(), p.found()), (q.visible(), q.found()));
    }
    // The erased keyframe is still placed through its anchor.
    assert_eq!(
        loaded.keyframe_pose(KeyFrameId(1)),
        map.keyframe_pose(KeyFrameId(1))
    );
    assert!(loaded.keyframe_pose(KeyFrameId(1)).is_some());
    let query = BowVector::from_pairs(vec![(1, 0.5), (7, 0.5)]);
    let answers = |m: &Map| m.database().unwrap().query(&query, |_| true);
    assert_eq!(answers(&map), answers(&loaded));
    assert!(!answers(&loaded).is_empty());
    assert_eq!(
        loaded.loop_edges().collect::<Vec<_>>(),
        map.loop_edges().collect::<Vec<_>>()
    );
    assert_eq!(loaded.corrections(), map.corrections());
}

#[test]
fn saving_replaces_the_file_and_leaves_no_temporary() {
    let dir = scratch("replace");
    let path = dir.join("map.bin");
    Map::new().save(&path, None).unwrap();
    rich_map().save(&path, None).unwrap();
    assert_eq!(Map::load(&path, None).unwrap().keyframe_count(), 3);
    let files: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert_eq!(files.len(), 1, "only the map file");
}

/// A map unlike [`rich_map`]'s, so that a save of it over the other shows.
fn other_map() -> Map {
    let mut map = rich_map();
    let e = map.add_keyframe(&frame(30, 2.5)).unwrap();
    map.add_point(Vector3::new(0.5, 0.5, 4.0), e, 3).unwrap();
    map
}

#[test]
fn a_torn_write_leaves_the_previous_file_readable() {
    let dir = scratch("torn");
    let path = dir.join("map.bin");
    let previous = rich_map();
    previous.save(&path, None).unwrap();
    let before = std::fs::read(&path).unwrap();
    let next = other_map();
    let next_path = dir.join("next.bin");
    next.save(&next_path, None).unwrap();
    let next_bytes = std::fs::read(&next_path).unwrap();
    std::fs::remove_file(&next_path).unwrap();
    assert_ne!(next_bytes, before);
    let only_the_map = || {
        let files: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|f| f.unwrap().file_name())
            .collect();
        assert_eq!(files, ["map.bin"], "no temporary left");
    };
    // A writer that fails after n bytes, as a full disk or a kill between two writes would.
    for n in [0, 1, 24, next_bytes.len() / 2, next_bytes.len() - 1] {
        let torn = replace_file(&path, |file| {
            file.write_all(&next_bytes[..n])?;
            Err(std::io::Error::other("killed"))
        });
        assert!(torn.is_err(), "{n} bytes");
        assert_eq!(
            std::fs::read(&path).unwrap(),
            before,
            "{n} bytes: the file is untouched"
        );
        let loaded = Map::load(&path, None).unwrap();
        assert_eq!(bytes_of(&loaded), bytes_of(&previous), "{n} bytes");
        only_the_map();
    }
    // A process killed mid-save leaves its torn temporary file and never renames it.
    std::fs::write(temporary_path(&path), &next_bytes[..next_bytes.len() / 3]).unwrap();
    assert_eq!(
        bytes_of(&Map::load(&path, None).unwrap()),
        bytes_of(&previous)
    );
    // The next save writes over the leftover and replaces the map.
    next.save(&path, None).unwrap();
    assert_eq!(bytes_of(&Map::load(&path, None).unwrap()), bytes_of(&next));
    only_the_map();
}

/// Writes `bytes` to a file of the test's folder.
fn written(dir: &Path, bytes: &[u8]) -> PathBuf {
    let path = dir.join("damaged.bin");
    std::fs::write(&path, bytes).unwrap();
    path
}

#[test]
fn damaged_files_are_clear_errors() {
    let dir = scratch("damaged");
    let path = dir.join("map.bin");
    rich_map().save(&path, None).unwrap();
    let good = std::fs::read(&path).unwrap();
    for len in [0, 5, 8, 23, 24, 25, good.len() / 2, good.len() - 1] {
        let got = problem(Map::load(&written(&dir, &good[..len]), None));
        assert!(
            matches!(got, MapFileProblem::Length { .. }),
            "{len} bytes: {got:?}"
        );
    }
    let mut longer = good.clone();
    longer.push(0);
    assert!(matches!(
        problem(Map::load(&written(&dir, &longer), None)),
        MapFileProblem::Length { .. }
    ));
    let mut flipped = good.clone();
    flipped[good.len() / 2] ^= 0x10;
    assert!(matches!(
        problem(Map::load(&written(&dir, &flipped), None)),
        MapFileProblem::Checksum { .. }
    ));
    let mut magic = good.clone();
    magic[0] = b'X';
    assert_eq!(
        problem(Map::load(&written(&dir, &magic), None)),
        MapFileProblem::NotAMapFile
    );
    let mut future = good.clone();
    future[8..12].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
    assert_eq!(
        problem(Map::load(&written(&dir, &future), None)),
        MapFileProblem::Version {
            found: FORMAT_VERSION + 1
        }
    );
    let missing = Map::load(&dir.join("none.bin"), None);
    assert!(matches!(problem(missing), MapFileProblem::Io(_)));
    let message = Map::load(&written(&dir, &flipped), None)
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("damaged.bin") && message.contains("checksum"),
        "{message}"
    );
}

/// Re-frames `payload` with a valid header, as a writer with a bug would.
fn framed(payload: &[u8]) -> Vec<u8> {
    framed_as(FORMAT_VERSION, payload)
}

/// The same with the format version `version`.
fn framed_as(version: u32, payload: &[u8]) -> Vec<u8> {
    let mut bytes = MAGIC.to_vec();
    bytes.extend_from_slice(&version.to_le_bytes());
    bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
    bytes.extend_from_slice(payload);
    bytes
}

#[test]
fn a_checksummed_but_inconsistent_map_is_refused() {
    let dir = scratch("inconsistent");
    let mut map = rich_map();
    // A keyframe whose keypoint refers to a point that does not list it.
    let kf = map.keyframes.values_mut().next_back().unwrap();
    let frame_of = |k: &KeyFrame| k.frame().map_points.iter().position(Option::is_none);
    let free = frame_of(kf).unwrap();
    kf.set_map_point(free, Some(MapPointId(0)));
    let payload = postcard::to_allocvec(&(None::<VocabularyFingerprint>, vec![&map])).unwrap();
    let got = problem(Map::load(&written(&dir, &framed(&payload)), None));
    assert!(matches!(got, MapFileProblem::Inconsistent(_)), "{got:?}");
    let got = problem(Map::load(&written(&dir, &framed(&[1, 2, 3])), None));
    assert!(matches!(got, MapFileProblem::Decode(_)), "{got:?}");
}

/// Every map of an atlas is written and read back in its order, the last one active; one map
/// alone is refused such a file; a file of version 1 (one map) is still read.
#[test]
fn a_saved_atlas_loads_back_every_map() {
    let dir = scratch("atlas");
    let mut atlas = Atlas::from(rich_map());
    atlas.start_new_map();
    let ([first, ..], _) = three_keyframes(atlas.active_mut());
    let path = dir.join("atlas.bin");
    atlas.save(&path, None).expect("saves");
    let loaded = Atlas::load(&path, None).expect("loads");
    assert_eq!(loaded.map_count(), 2);
    for (a, b) in atlas.maps().zip(loaded.maps()) {
        assert_eq!(bytes_of(a), bytes_of(b));
        assert_eq!(a.id(), b.id());
        check_consistent(b);
    }
    assert!(loaded.active().keyframe(first).is_some());
    let got = problem(Map::load(&path, None));
    assert!(matches!(got, MapFileProblem::Inconsistent(_)), "{got:?}");
    // Version 1: the vocabulary's fingerprint and one map.
    let map = rich_map();
    let payload = postcard::to_allocvec(&(None::<VocabularyFingerprint>, &map)).unwrap();
    let old = written(&dir, &framed_as(1, &payload));
    assert_eq!(
        bytes_of(&Map::load(&old, None).expect("a version-1 file")),
        bytes_of(&map)
    );
    assert_eq!(Atlas::load(&old, None).expect("as an atlas").map_count(), 1);
}

/// Two maps of one file holding the same keyframe id contradict the atlas's unique ids.
#[test]
fn an_atlas_whose_maps_share_an_id_is_refused() {
    let dir = scratch("atlas-ids");
    let map = rich_map();
    let payload =
        postcard::to_allocvec(&(None::<VocabularyFingerprint>, vec![&map, &map])).unwrap();
    let got = match Atlas::load(&written(&dir, &framed(&payload)), None) {
        Err(Error::MapFile { problem, .. }) => problem,
        other => panic!("expected a map-file error, got {other:?}"),
    };
    assert!(
        matches!(&got, MapFileProblem::Inconsistent(m) if m.contains("in two maps")),
        "{got:?}"
    );
}

#[test]
fn ten_thousand_points_load_quickly() {
    let mut map = Map::new();
    for k in 0..50 {
        let kf = map.add_keyframe(&frame(400, k as f64 * 0.1)).unwrap();
        for i in 0..200 {
            let position = Vector3::new(i as f64 * 0.01, k as f64 * 0.01, 3.0);
            map.add_point(position, kf, i).unwrap();
        }
    }
    assert_eq!(map.point_count(), 10_000);
    let path = scratch("large").join("map.bin");
    map.save(&path, None).unwrap();
    let start = Instant::now();
    let loaded = Map::load(&path, None).unwrap();
    let bytes = std::fs::metadata(&path).unwrap().len();
    eprintln!(
        "loaded 10 000 points, 50 keyframes of 400 keypoints ({bytes} bytes) in {:.1} ms",
        start.elapsed().as_secs_f64() * 1e3
    );
    assert_eq!(loaded.point_count(), 10_000);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Any damage to a saved file (a byte changed anywhere, a cut anywhere) is an error.
    #[test]
    fn random_damage_is_an_error_never_a_panic(at in 0.0f64..1.0, xor in 1u8..=255, cut in any::<bool>()) {
        let dir = scratch("proptest");
        let path = dir.join("map.bin");
        rich_map().save(&path, None).unwrap();
        let mut bytes = std::fs::read(&path).unwrap();
        let i = ((bytes.len() as f64) * at) as usize;
        if cut {
            bytes.truncate(i);
        } else {
            bytes[i] ^= xor;
        }
        prop_assert!(Map::load(&written(&dir, &bytes), None).is_err());
    }
}
