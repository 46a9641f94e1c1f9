//! Bag of words: the transform of 1200 ORB descriptors of a rendered frame on full k = 10
//! trees of depth 6 (a million words, ORBvoc's shape) and 5, single-threaded; a database
//! query over 1000 images; training on 200 000 descriptors (serial and on all cores); and
//! loading the million-word tree from our binary format and from ORB-SLAM2's text.
//!
//! The full trees are synthetic (every node has k children, each its parent's descriptor
//! with fewer random bits flipped the deeper it is), so a descent costs what it costs on
//! ORBvoc.txt: L levels of k distances, the deep levels out of cache.

use criterion::{Criterion, criterion_group, criterion_main};
use slam_orb::bow::{Database, Node, TrainConfig, TreeShape, Vocabulary};
use slam_orb::synthetic::DescriptorRng;
use slam_orb::{Descriptor, OrbConfig, OrbExtractor};

/// A full tree of `k^levels` words in DBoW2's numbering, words weighted like idf values.
fn full_tree(k: usize, levels: usize) -> Vocabulary {
    fn grow(
        nodes: &mut Vec<Node>,
        rng: &mut DescriptorRng,
        parent: u32,
        centre: Descriptor,
        depth: usize,
        shape: TreeShape,
    ) {
        let flips = [64, 40, 24, 16, 10, 6, 4, 3][depth.min(7)];
        let first = nodes.len() as u32 + 1;
        let leaf = depth + 1 == shape.levels;
        let children: Vec<Descriptor> = (0..shape.k).map(|_| rng.near(&centre, flips)).collect();
        for d in &children {
            nodes.push(Node {
                parent,
                descriptor: *d,
                weight: if leaf {
                    1.0 + (rng.next_u64() % 1000) as f64 / 250.0
                } else {
                    0.0
                },
                is_leaf: leaf,
            });
        }
        if !leaf {
            for (j, d) in children.into_iter().enumerate() {
                grow(nodes, rng, first + j as u32, d, depth + 1, shape);
            }
        }
    }
    let shape = TreeShape {
        k,
        levels,
        ..TreeShape::orb_slam2()
    };
    let mut nodes = Vec::new();
    let mut rng = DescriptorRng::new(0x5EED_0FB0);
    let root: Descriptor = std::array::from_fn(|_| rng.next_u64() as u8);
    grow(&mut nodes, &mut rng, 0, root, 0, shape);
    Vocabulary::from_nodes(shape, &nodes).expect("a valid tree")
}

/// ORB descriptors (1200 per image) of `frames` rendered stereo frames, both cameras.
fn rendered_images(frames: usize) -> Vec<Vec<Descriptor>> {
    let scenario = slam_sim::Scenario::preset("indoor-easy", 30.0, 1).expect("preset");
    let sim = slam_sim::Simulation::new(&scenario).expect("simulation");
    let cam = *scenario.imaging.cameras()[0];
    let extractor = OrbExtractor::new(OrbConfig::default()).expect("valid config");
    let stride = sim.camera_stamps.len() / frames;
    let mut out = Vec::new();
    for i in 0..frames {
        let frame = sim.frame(i * stride).expect("a frame");
        for pixels in frame.images {
            let (w, h) = cam.resolution;
            let img = image::GrayImage::from_raw(w, h, pixels).expect("frame size");
            out.push(extractor.extract(&img).descriptors);
        }
    }
    out
}

/// `n` images made from `base` by flipping 3 random bits of every descriptor of the
/// `(j mod base.len())`-th image.
fn variations(base: &[Vec<Descriptor>], n: usize) -> Vec<Vec<Descriptor>> {
    let mut rng = DescriptorRng::new(77);
    (0..n)
        .map(|j| {
            let src = &base[j % base.len()];
            if j < base.len() {
                src.clone()
            } else {
                src.iter().map(|d| rng.near(d, 3)).collect()
            }
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let rendered = rendered_images(40);
    let query: Vec<Descriptor> = rendered[0].iter().copied().cycle().take(1200).collect();

    let l6 = full_tree(10, 6);
    let l5 = full_tree(10, 5);
    for (name, voc) in [("l6", &l6), ("l5", &l5)] {
        c.bench_function(&format!("bow_transform_1200_k10_{name}"), |b| {
            b.iter(|| voc.transform(std::hint::black_box(&query), 4))
        });
    }

    let dir = std::env::temp_dir().join(format!("slam-bow-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let (bin, txt) = (dir.join("l6.bin"), dir.join("l6.txt"));
    l6.save_binary(&bin).expect("write");
    l6.save_text(&txt).expect("write");
    let mut group = c.benchmark_group("bow_load_1m_words");
    group.sample_size(10);
    group.bench_function("binary", |b| {
        b.iter(|| Vocabulary::load_binary(&bin).expect("load"))
    });
    group.bench_function("text", |b| {
        b.iter(|| Vocabulary::load_text(&txt).expect("load"))
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);

    let train_set = variations(&rendered, 167); // 200 400 descriptors
    let n: usize = train_set.iter().map(Vec::len).sum();
    eprintln!("training set: {} images, {n} descriptors", train_set.len());
    let mut group = c.benchmark_group("bow_train_200k_k10_l5");
    group.sample_size(10);
    for (name, parallel) in [("serial", false), ("parallel", true)] {
        let config = TrainConfig {
            parallel,
            ..TrainConfig::default()
        };
        group.bench_function(name, |b| {
            b.iter(|| Vocabulary::train(&train_set, &config).expect("train"))
        });
    }
    group.finish();

    let voc = Vocabulary::train(&rendered, &TrainConfig::default()).expect("train");
    let mut db = Database::new(voc.scoring());
    for d in variations(&rendered, 1000) {
        let (bow, fv) = voc.transform(&d, 4);
        db.add(bow, fv);
    }
    let (q, _) = voc.transform(&rendered[5], 4);
    c.bench_function("bow_query_1000_images", |b| {
        b.iter(|| db.query(std::hint::black_box(&q), 10))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
