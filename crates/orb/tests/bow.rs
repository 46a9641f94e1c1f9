//! The bag-of-words module: DBoW2's transform on a hand-made ORB-SLAM2 file, file round
//! trips and corruption, training (clusters recovered, idf, serial = parallel), the tree
//! descent against a naive reference, the database against pairwise scores, and removal.

use slam_orb::bow::{
    self, BowVector, Database, Node, Scoring, TrainConfig, TreeShape, Vocabulary, Weighting,
};
use slam_orb::synthetic::DescriptorRng;
use slam_orb::{BruteForceMatcher, Descriptor, Error};

const LAYOUT: &str = include_str!("../../../tools/fixtures/bow/orbslam2_layout.txt");

/// `n_images` images of `per_image` descriptors drawn around `n_centres` random centres.
fn clustered(
    seed: u64,
    n_centres: usize,
    n_images: usize,
    per_image: usize,
) -> Vec<Vec<Descriptor>> {
    let mut g = DescriptorRng::new(seed | 1);
    let centres: Vec<Descriptor> = (0..n_centres).map(|_| g.descriptor()).collect();
    (0..n_images)
        .map(|_| {
            (0..per_image)
                .map(|_| {
                    let c = (g.next_u64() % n_centres as u64) as usize;
                    g.near(&centres[c], 20)
                })
                .collect()
        })
        .collect()
}

fn config(k: usize, levels: usize, parallel: bool) -> TrainConfig {
    TrainConfig {
        shape: TreeShape {
            k,
            levels,
            ..TreeShape::orb_slam2()
        },
        parallel,
        ..TrainConfig::default()
    }
}

/// ln 2 with C++'s 6 significant digits, as the fixture's node 5 holds it.
fn ln2_as_printed() -> f64 {
    "0.693147".parse().unwrap()
}

#[test]
fn reads_the_orb_slam2_layout_and_writes_it_back_byte_for_byte() {
    let voc = Vocabulary::from_text(LAYOUT).unwrap();
    assert_eq!(
        voc.shape(),
        TreeShape {
            k: 3,
            levels: 2,
            scoring: Scoring::L1,
            weighting: Weighting::TfIdf
        }
    );
    assert_eq!((voc.node_count(), voc.word_count()), (8, 5));
    // words are numbered in node order: nodes 3, 4, 5, 6, 7
    assert_eq!(
        (0..5)
            .map(|w| voc.word_node(w).unwrap())
            .collect::<Vec<_>>(),
        vec![3, 4, 5, 6, 7]
    );
    assert_eq!(voc.word_weight(2), Some(ln2_as_printed()));
    assert_eq!(voc.to_text(), LAYOUT);
}

#[test]
fn transforms_as_dbow2_on_the_hand_made_tree() {
    let voc = Vocabulary::from_text(LAYOUT).unwrap();
    let d = |b: u8| [b; 32];
    // by hand: 0x01 -> node 1 -> node 4 (word 1); 0x07 -> node 3 (a depth-1 word 0);
    // 0xFE -> node 2 -> node 6 (word 3); 0xFF -> node 7 (weight 0: dropped);
    // 0x02 -> node 1 -> node 5 (word 2, one bit from 0x03, two from 0x01)
    let image = [d(0x01), d(0x07), d(0x01), d(0xFE), d(0xFF), d(0x02)];
    assert_eq!(voc.transform_one(&d(0x07)), (0, 0.5));
    assert_eq!(voc.transform_one(&d(0xFF)), (4, 0.0));
    let (bow, fv) = voc.transform(&image, 1);
    let w2 = ln2_as_printed();
    let sum = 0.5 + 2.5 + w2 + 2.07944;
    let expected = [
        (0, 0.5 / sum),
        (1, 2.5 / sum),
        (2, w2 / sum),
        (3, 2.07944 / sum),
    ];
    assert_eq!(bow.len(), 4);
    for (got, want) in bow.entries().iter().zip(expected) {
        assert_eq!(got.0, want.0);
        assert!((got.1 - want.1).abs() < 1e-15, "{got:?} vs {want:?}");
    }
    // level L - 1 = 1: the depth-1 ancestors (node 3 is itself a depth-1 leaf)
    let e: Vec<(u32, Vec<u32>)> = fv.entries().to_vec();
    assert_eq!(e, vec![(1, vec![0, 2, 5]), (2, vec![3]), (3, vec![1])]);
    let (_, leaves) = voc.transform(&image, 0);
    assert_eq!(
        leaves.entries().to_vec(),
        vec![(3, vec![1]), (4, vec![0, 2]), (5, vec![5]), (6, vec![3])]
    );
    let (_, root) = voc.transform(&image, 7);
    assert_eq!(root.entries().to_vec(), vec![(0, vec![0, 1, 2, 3, 5])]);
    // DBoW2's L1 score of the image with itself, and with a disjoint one
    assert!((voc.score(&bow, &bow) - 1.0).abs() < 1e-15);
    let (other, _) = voc.transform(&[d(0xFE)], 1);
    let w3 = 2.07944 / sum;
    // 1 - 0.5 * (|w3 - 1| + (1 - w3)) = w3
    assert!((voc.score(&bow, &other) - w3).abs() < 1e-15);
}

#[test]
fn rejects_malformed_text() {
    let lines: Vec<&str> = LAYOUT.lines().collect();
    let with = |i: usize, l: &str| {
        let mut v = lines.clone();
        v[i] = l;
        v.join("\n")
    };
    let line2: Vec<&str> = lines[2].split_whitespace().collect();
    let cases = [
        String::new(),
        with(0, "3 2 0"),
        with(0, "3 2 9 0"),
        with(0, "1 2 0 0"),
        with(2, &line2[..20].join(" ")),          // truncated line
        with(2, &lines[2].replace("255", "256")), // byte out of range
        with(2, &format!("{} 7", lines[2])),      // extra field
        with(2, &lines[2].replacen("0 0", "9 0", 1)), // parent after the node
        with(1, &lines[1].replacen("0 0", "0 1", 1)), // a leaf with children
        with(7, &lines[7].replacen("2 1", "2 0", 1)), // internal node without children
        with(4, &lines[4].replace(" 1.25", " nan")),
        // node 4 (a child of node 1) and node 3 swap parents: the children of node 1 are
        // then nodes 3 and 5, not consecutive
        with(3, &lines[3].replacen("0 1", "1 1", 1)).replacen(
            lines[4],
            &lines[4].replacen("1 1", "0 1", 1),
            1,
        ),
    ];
    for (i, text) in cases.iter().enumerate() {
        let r = Vocabulary::from_text(text);
        assert!(
            matches!(r, Err(Error::Parse { .. } | Error::InvalidVocabulary(_))),
            "case {i}: {r:?}"
        );
    }
    // a child of node 7 (made internal) would sit at depth 3 > L = 2
    let deep = format!(
        "{}\n7 1 {} 0\n",
        with(7, &lines[7].replacen("2 1", "2 0", 1)),
        "1 ".repeat(32)
    );
    let r = Vocabulary::from_text(&deep);
    assert!(
        matches!(&r, Err(Error::InvalidVocabulary(m)) if m.contains("depth 3")),
        "{r:?}"
    );
}

#[test]
fn trained_vocabulary_round_trips_through_both_formats() {
    let images = clustered(7, 40, 12, 200);
    let voc = Vocabulary::train(&images, &config(5, 3, true)).unwrap();
    let from_text = Vocabulary::from_text(&voc.to_text()).unwrap();
    let from_binary = Vocabulary::from_binary(&voc.to_binary()).unwrap();
    let nodes: Vec<Node> = voc.nodes().collect();
    assert_eq!(from_text.nodes().collect::<Vec<_>>(), nodes);
    assert_eq!(from_binary.nodes().collect::<Vec<_>>(), nodes);
    assert_eq!(from_text.to_text(), voc.to_text());
    let mut g = DescriptorRng::new(99);
    let probe: Vec<Descriptor> = (0..500).map(|_| g.descriptor()).collect();
    for v in [&from_text, &from_binary] {
        for d in [&images[3], &probe] {
            assert_eq!(v.transform(d, 2), voc.transform(d, 2));
        }
    }
    // through files too
    let dir = std::env::temp_dir().join(format!("slam-orb-bow-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    voc.save_binary(dir.join("v.bin")).unwrap();
    voc.save_text(dir.join("v.txt")).unwrap();
    let b = Vocabulary::load_binary(dir.join("v.bin")).unwrap();
    let t = Vocabulary::load_text(dir.join("v.txt")).unwrap();
    assert_eq!(b.transform(&probe, 1), voc.transform(&probe, 1));
    assert_eq!(t.transform(&probe, 1), voc.transform(&probe, 1));
    assert!(matches!(
        Vocabulary::load_binary(dir.join("missing.bin")),
        Err(Error::Io { .. })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn rejects_corrupt_and_truncated_binary() {
    let voc = Vocabulary::from_text(LAYOUT).unwrap();
    let bytes = voc.to_binary();
    for len in [0, 7, 20, 39, 40, bytes.len() / 2, bytes.len() - 1] {
        let r = Vocabulary::from_binary(&bytes[..len]);
        assert!(
            matches!(r, Err(Error::Format { .. })),
            "length {len}: {r:?}"
        );
    }
    let mut longer = bytes.clone();
    longer.push(0);
    assert!(Vocabulary::from_binary(&longer).is_err());
    // every single-byte corruption is caught (checksum, magic or version)
    for i in (0..bytes.len()).step_by(3) {
        let mut b = bytes.clone();
        b[i] ^= 0x10;
        assert!(Vocabulary::from_binary(&b).is_err(), "byte {i}");
    }
    assert!(Vocabulary::from_binary(LAYOUT.as_bytes()).is_err());
}

#[test]
fn training_recovers_separated_clusters_with_their_idf() {
    // 10 centres far apart, 30 images each holding the descriptors of 5 of them: one level
    // of k = 10 must give one word per centre, the centre itself as the majority
    let mut g = DescriptorRng::new(3);
    let centres: Vec<Descriptor> = (0..10).map(|_| g.descriptor()).collect();
    let images: Vec<Vec<Descriptor>> = (0..30)
        .map(|i| {
            (0..5)
                .flat_map(|j| {
                    let c = (i + 2 * j) % 10;
                    (0..20).map(|_| g.near(&centres[c], 6)).collect::<Vec<_>>()
                })
                .collect()
        })
        .collect();
    let voc = Vocabulary::train(&images, &config(10, 1, true)).unwrap();
    assert_eq!(voc.word_count(), 10);
    let mut found: Vec<Descriptor> = voc.nodes().map(|n| n.descriptor).collect();
    found.sort();
    let mut want = centres.clone();
    want.sort();
    assert_eq!(found, want);
    for (c, centre) in centres.iter().enumerate() {
        let images_with = (0..30)
            .filter(|i| (0..5).any(|j| (i + 2 * j) % 10 == c))
            .count();
        let (w, weight) = voc.transform_one(centre);
        assert_eq!(weight, (30.0 / images_with as f64).ln(), "word {w}");
    }
}

#[test]
fn serial_and_parallel_training_agree_and_seeds_matter() {
    let images = clustered(11, 300, 20, 300);
    let par = Vocabulary::train(&images, &config(6, 4, true)).unwrap();
    let ser = Vocabulary::train(&images, &config(6, 4, false)).unwrap();
    assert_eq!(
        par.nodes().collect::<Vec<_>>(),
        ser.nodes().collect::<Vec<_>>()
    );
    let other = Vocabulary::train(
        &images,
        &TrainConfig {
            seed: 5,
            ..config(6, 4, true)
        },
    )
    .unwrap();
    assert_ne!(
        other.nodes().collect::<Vec<_>>(),
        par.nodes().collect::<Vec<_>>()
    );
    // only words carry weights
    assert!(par.nodes().filter(|n| !n.is_leaf).all(|n| n.weight == 0.0));
    assert!(par.word_count() <= 6usize.pow(4));
    assert!(
        Vocabulary::train(&[vec![]], &config(6, 4, true)).is_err(),
        "no descriptors"
    );
}

/// The descent written the plainest way, from the node list: at every node the nearest
/// child (first on ties) until a leaf.
fn reference_word(nodes: &[Node], d: &Descriptor) -> u32 {
    let hamming = |a: &Descriptor, b: &Descriptor| -> u32 {
        a.iter().zip(b).map(|(x, y)| (x ^ y).count_ones()).sum()
    };
    let mut at = 0u32;
    loop {
        let children: Vec<u32> = (0..nodes.len() as u32)
            .filter(|&i| nodes[i as usize].parent == at)
            .map(|i| i + 1)
            .collect();
        if children.is_empty() {
            break;
        }
        at = *children
            .iter()
            .min_by_key(|&&c| hamming(d, &nodes[c as usize - 1].descriptor))
            .unwrap();
    }
    nodes[..at as usize - 1]
        .iter()
        .filter(|n| n.is_leaf)
        .count() as u32
}

#[test]
fn descent_matches_the_naive_reference_and_feature_nodes_are_ancestors() {
    let images = clustered(21, 60, 8, 250);
    let voc = Vocabulary::train(&images, &config(4, 4, true)).unwrap();
    let nodes: Vec<Node> = voc.nodes().collect();
    let mut g = DescriptorRng::new(5);
    let probe: Vec<Descriptor> = (0..300).map(|_| g.descriptor()).collect();
    for d in probe.iter().chain(&images[0]) {
        assert_eq!(voc.transform_one(d).0, reference_word(&nodes, d));
    }
    let depth = |mut n: u32| {
        let mut k = 0;
        while n != 0 {
            n = nodes[n as usize - 1].parent;
            k += 1;
        }
        k
    };
    let (_, fv) = voc.transform(&probe, 2);
    for (node, features) in fv.entries() {
        for &f in features {
            let mut n = voc
                .word_node(voc.transform_one(&probe[f as usize]).0)
                .unwrap();
            while n != *node && depth(n) > 2 {
                n = nodes[n as usize - 1].parent;
            }
            assert_eq!(n, *node, "feature {f}");
        }
    }
}

#[test]
fn database_scores_are_the_pairwise_scores_for_every_scoring() {
    let images = clustered(31, 80, 25, 150);
    for scoring in Scoring::ALL {
        let cfg = TrainConfig {
            shape: TreeShape {
                k: 6,
                levels: 3,
                scoring,
                weighting: Weighting::TfIdf,
            },
            ..TrainConfig::default()
        };
        let voc = Vocabulary::train(&images, &cfg).unwrap();
        let mut db = Database::new(voc.scoring());
        let bows: Vec<BowVector> = images
            .iter()
            .map(|d| {
                let (b, f) = voc.transform(d, 1);
                db.add(b.clone(), f);
                b
            })
            .collect();
        let q = &bows[4];
        let results = db.query(q, 0);
        assert_eq!(results.len(), 25, "{scoring:?}");
        for r in &results {
            let direct = voc.score(q, &bows[r.entry as usize]);
            assert!(
                (r.score - direct).abs() < 1e-9,
                "{scoring:?}: {} vs {direct}",
                r.score
            );
        }
        let sorted = results.windows(2).all(|w| {
            if scoring.higher_is_better() {
                w[0].score >= w[1].score
            } else {
                w[0].score <= w[1].score
            }
        });
        assert!(sorted, "{scoring:?}");
        if scoring != Scoring::DotProduct {
            assert_eq!(results[0].entry, 4, "{scoring:?}: the image itself is best");
        }
    }
}

#[test]
fn database_removal_and_guided_matching() {
    let images = clustered(41, 50, 10, 200);
    let voc = Vocabulary::train(&images, &config(8, 3, true)).unwrap();
    let mut db = Database::new(voc.scoring());
    for d in &images {
        let (b, f) = voc.transform(d, 1);
        db.add(b, f);
    }
    let (q, _) = voc.transform(&images[2], 1);
    assert_eq!(db.query(&q, 3).len(), 3);
    let (word, _) = q.entries()[0];
    assert!(db.inverted(word).iter().any(|e| e.0 == 2));
    assert!(db.remove(2));
    assert!(!db.remove(2) && !db.remove(99));
    assert_eq!(db.len(), 9);
    assert!(db.inverted(word).iter().all(|e| e.0 != 2));
    assert!(db.query(&q, 0).iter().all(|r| r.entry != 2));
    assert!(db.bow_vector(2).is_none());
    assert_eq!(db.ids().count(), 9);
    let filtered = db.query_filtered(&q, 0, |id| id % 2 == 0);
    assert!(filtered.iter().all(|r| r.entry % 2 == 0) && !filtered.is_empty());
    // guided matching of an image with a perturbed copy of itself finds the copies
    let mut g = DescriptorRng::new(8);
    let copy: Vec<Descriptor> = images[5].iter().map(|d| g.near(d, 3)).collect();
    let (_, cf) = voc.transform(&copy, 1);
    let matcher = BruteForceMatcher {
        max_distance: 50,
        cross_check: false,
        ..BruteForceMatcher::default()
    };
    let fv5 = db.feature_vector(5).unwrap();
    let m = fv5.match_descriptors(&images[5], &cf, &copy, &matcher);
    let right = m.iter().filter(|m| m.query_idx == m.train_idx).count();
    assert!(
        m.len() >= 120 && right * 100 >= 95 * m.len(),
        "{right} of {} matched to their copy",
        m.len()
    );
    // two levels up from L = 3: the k = 8 nodes of the first level at most
    assert!(voc.transform(&images[2], 2).1.len() <= 8);
}

#[cfg(feature = "serde")]
#[test]
fn serde_round_trips_vocabulary_and_database() {
    let voc = Vocabulary::from_text(LAYOUT).unwrap();
    let back: Vocabulary = serde_json::from_str(&serde_json::to_string(&voc).unwrap()).unwrap();
    assert_eq!(back.to_text(), LAYOUT);
    let mut db = Database::new(voc.scoring());
    for b in [0x01u8, 0x07, 0xFE] {
        let (bow, fv) = voc.transform(&[[b; 32], [0x02; 32]], 1);
        db.add(bow, fv);
    }
    db.remove(1);
    let back: Database = serde_json::from_str(&serde_json::to_string(&db).unwrap()).unwrap();
    assert_eq!(back, db);
}

#[test]
fn commands_train_convert_and_query_through_files() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("bow_commands");
    std::fs::create_dir_all(&dir).unwrap();
    let mut g = DescriptorRng::new(0xC0FF_EE00_1234_5678);
    let images: Vec<Vec<Descriptor>> = (0..4)
        .map(|_| (0..150).map(|_| g.descriptor()).collect())
        .collect();
    let config = TrainConfig {
        shape: TreeShape {
            k: 4,
            levels: 3,
            ..TreeShape::orb_slam2()
        },
        ..TrainConfig::default()
    };
    let text = dir.join("voc.txt");
    let trained = bow::train_and_save(&images, &config, 0.5, &text).unwrap();
    assert_eq!((trained.images, trained.descriptors), (4, 600));
    assert_eq!(trained.extract_s, 0.5);
    let (voc, format) = Vocabulary::load(&text).unwrap();
    assert_eq!(format, bow::VocabularyFormat::Text);
    assert_eq!(
        (voc.word_count(), voc.node_count()),
        (trained.words, trained.nodes)
    );

    let binary = dir.join("voc.bin");
    let converted = bow::convert(&text, &binary).unwrap();
    assert_eq!(
        (converted.input_format, converted.output_format),
        (bow::VocabularyFormat::Text, bow::VocabularyFormat::Binary)
    );
    let (again, format) = Vocabulary::load(&binary).unwrap();
    assert_eq!(format, bow::VocabularyFormat::Binary);
    assert_eq!(
        again.nodes().collect::<Vec<_>>(),
        voc.nodes().collect::<Vec<_>>()
    );

    // an image and a copy of it: each is the other's best match, never its own
    let named: Vec<(String, Vec<Descriptor>)> = [("a", 0), ("b", 1), ("a2", 0), ("c", 2)]
        .iter()
        .map(|&(n, i)| (n.to_string(), images[i].clone()))
        .collect();
    let query = bow::query_each_other(&voc, &named, 2, 1);
    assert_eq!(query.images.len(), 4);
    assert_eq!(query.transform_ms.len(), 4);
    for (i, m) in query.images.iter().enumerate() {
        assert_eq!(m.image, named[i].0);
        assert!(m.matches.len() <= 2 && m.matches.iter().all(|x| x.image != m.image));
    }
    assert_eq!(query.images[0].matches[0].image, "a2");
    assert_eq!(query.images[2].matches[0].image, "a");
    assert!((query.images[0].matches[0].score - 1.0).abs() < 1e-12);
    assert!(query.to_string().starts_with("a  best: a2 ("));
    assert!(Vocabulary::load(&dir.join("missing.bin")).is_err());
}

#[test]
fn scoring_and_weighting_parse_from_their_command_line_names() {
    let scorings = ["l1", "l2", "chi-square", "kl", "bhattacharyya", "dot"];
    let parsed: Vec<Scoring> = scorings.iter().map(|s| s.parse().unwrap()).collect();
    assert_eq!(
        parsed,
        [
            Scoring::L1,
            Scoring::L2,
            Scoring::ChiSquare,
            Scoring::KullbackLeibler,
            Scoring::Bhattacharyya,
            Scoring::DotProduct
        ]
    );
    let weightings = ["tf-idf", "tf", "idf", "binary"];
    let parsed: Vec<Weighting> = weightings.iter().map(|s| s.parse().unwrap()).collect();
    assert_eq!(
        parsed,
        [
            Weighting::TfIdf,
            Weighting::Tf,
            Weighting::Idf,
            Weighting::Binary
        ]
    );
    assert!("L1".parse::<Scoring>().is_err() && "tfidf".parse::<Weighting>().is_err());
}
