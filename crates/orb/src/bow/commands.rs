//! The three things a program does with vocabulary files, each as one call with the figures
//! it reports: train one on images' descriptors and save it, convert one between the text and
//! the binary format, and query a set of images against itself. The file format follows the
//! file: loading recognises the binary magic, saving writes text to a `.txt` path and binary
//! otherwise. With the `serde` feature the reports serialize to the keys of the workspace's
//! `vocabulary` example's `--json`.

use std::fmt;
use std::path::{Path, PathBuf};
use std::time::Instant;

use super::database::Database;
use super::train::TrainConfig;
use super::vocabulary::Vocabulary;
use crate::descriptor::Descriptor;
use crate::error::{Error, Result};

/// A vocabulary file's format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum VocabularyFormat {
    /// ORB-SLAM2's `ORBvoc.txt` text.
    Text,
    /// Our binary format (see [`super::MAGIC`]).
    Binary,
}

impl VocabularyFormat {
    /// The format a vocabulary is saved in at `path`: text for a `.txt` file, else binary.
    pub fn for_path(path: &Path) -> Self {
        match path
            .extension()
            .is_some_and(|x| x.eq_ignore_ascii_case("txt"))
        {
            true => Self::Text,
            false => Self::Binary,
        }
    }
}

impl fmt::Display for VocabularyFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Text => "text",
            Self::Binary => "binary",
        })
    }
}

impl Vocabulary {
    /// Loads a vocabulary in either format, recognised by the binary magic.
    pub fn load(path: &Path) -> Result<(Self, VocabularyFormat)> {
        let mut magic = [0u8; 8];
        let n = std::fs::File::open(path)
            .and_then(|mut f| std::io::Read::read(&mut f, &mut magic))
            .map_err(|e| Error::Io {
                path: path.display().to_string(),
                message: e.to_string(),
            })?;
        if super::is_binary(&magic[..n]) {
            Ok((Self::load_binary(path)?, VocabularyFormat::Binary))
        } else {
            Ok((Self::load_text(path)?, VocabularyFormat::Text))
        }
    }

    /// Saves the vocabulary in the format of `path` ([`VocabularyFormat::for_path`]).
    pub fn save(&self, path: &Path) -> Result<VocabularyFormat> {
        let format = VocabularyFormat::for_path(path);
        match format {
            VocabularyFormat::Text => self.save_text(path)?,
            VocabularyFormat::Binary => self.save_binary(path)?,
        }
        Ok(format)
    }
}

/// What [`train_and_save`] trained.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct TrainReport {
    /// Images trained on.
    pub images: usize,
    /// Descriptors of all images.
    pub descriptors: usize,
    /// Words of the vocabulary.
    pub words: usize,
    /// Nodes of the tree.
    pub nodes: usize,
    /// Extracting the descriptors, seconds (the caller's figure).
    pub extract_s: f64,
    /// Training, seconds.
    pub train_s: f64,
    /// The file written.
    pub output: PathBuf,
}

/// Trains a vocabulary on `images` (the descriptors of each image, extracted in `extract_s`
/// seconds) and saves it to `output`.
pub fn train_and_save(
    images: &[Vec<Descriptor>],
    config: &TrainConfig,
    extract_s: f64,
    output: &Path,
) -> Result<TrainReport> {
    let start = Instant::now();
    let voc = Vocabulary::train(images, config)?;
    let train_s = start.elapsed().as_secs_f64();
    voc.save(output)?;
    Ok(TrainReport {
        images: images.len(),
        descriptors: images.iter().map(Vec::len).sum(),
        words: voc.word_count(),
        nodes: voc.node_count(),
        extract_s,
        train_s,
        output: output.to_path_buf(),
    })
}

impl fmt::Display for TrainReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} images, {} descriptors (extracted in {:.1} s) -> {} words, {} nodes, trained in {:.2} s, written to {}",
            self.images,
            self.descriptors,
            self.extract_s,
            self.words,
            self.nodes,
            self.train_s,
            self.output.display()
        )
    }
}

/// What [`convert`] converted.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ConvertReport {
    /// The file read.
    pub input: PathBuf,
    /// Its format.
    pub input_format: VocabularyFormat,
    /// The file written.
    pub output: PathBuf,
    /// Its format.
    pub output_format: VocabularyFormat,
    /// Words of the vocabulary.
    pub words: usize,
    /// Nodes of the tree.
    pub nodes: usize,
    /// Loading (with the format check), milliseconds.
    pub load_ms: f64,
    /// Saving, milliseconds.
    pub save_ms: f64,
}

/// Converts the vocabulary at `input` (either format) to the format of `output`.
pub fn convert(input: &Path, output: &Path) -> Result<ConvertReport> {
    let start = Instant::now();
    let (voc, input_format) = Vocabulary::load(input)?;
    let load_ms = start.elapsed().as_secs_f64() * 1e3;
    let start = Instant::now();
    let output_format = voc.save(output)?;
    let save_ms = start.elapsed().as_secs_f64() * 1e3;
    Ok(ConvertReport {
        input: input.to_path_buf(),
        input_format,
        output: output.to_path_buf(),
        output_format,
        words: voc.word_count(),
        nodes: voc.node_count(),
        load_ms,
        save_ms,
    })
}

impl fmt::Display for ConvertReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} ({}, {} words) loaded in {:.1} ms, written as {} to {} in {:.1} ms",
            self.input.display(),
            self.input_format,
            self.words,
            self.load_ms,
            self.output_format,
            self.output.display(),
            self.save_ms
        )
    }
}

/// One image's best matches among the others.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ImageMatches {
    /// The image's name.
    pub image: String,
    /// The best other images, best first.
    pub matches: Vec<ImageMatch>,
}

/// A matching image and its score.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ImageMatch {
    /// The matching image's name.
    pub image: String,
    /// The score of the vocabulary's scoring.
    pub score: f64,
}

/// A set of images queried against itself (serialized: `{"images": [...]}` only).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct SelfQuery {
    /// Each image's matches, in the order given.
    pub images: Vec<ImageMatches>,
    /// Words of the vocabulary.
    #[cfg_attr(feature = "serde", serde(skip))]
    pub words: usize,
    /// The transform of each image's descriptors, milliseconds.
    #[cfg_attr(feature = "serde", serde(skip))]
    pub transform_ms: Vec<f64>,
}

/// Adds every image of `images` (a name and its descriptors) to a database, with feature
/// vectors `levels_up` levels above the words, and queries each for its `top` best matches
/// among the others.
pub fn query_each_other(
    voc: &Vocabulary,
    images: &[(String, Vec<Descriptor>)],
    top: usize,
    levels_up: usize,
) -> SelfQuery {
    let mut db = Database::new(voc.scoring());
    let mut bows = Vec::with_capacity(images.len());
    let mut transform_ms = Vec::with_capacity(images.len());
    for (_, descriptors) in images {
        let start = Instant::now();
        let (bow, features) = voc.transform(descriptors, levels_up);
        transform_ms.push(start.elapsed().as_secs_f64() * 1e3);
        db.add(bow.clone(), features);
        bows.push(bow);
    }
    let matches = bows
        .iter()
        .enumerate()
        .map(|(i, bow)| ImageMatches {
            image: images[i].0.clone(),
            matches: db
                .query_filtered(bow, top, |id| id as usize != i)
                .iter()
                .map(|r| ImageMatch {
                    image: images[r.entry as usize].0.clone(),
                    score: r.score,
                })
                .collect(),
        })
        .collect();
    SelfQuery {
        images: matches,
        words: voc.word_count(),
        transform_ms,
    }
}

impl fmt::Display for SelfQuery {
    /// Each image's best match on a line, then the image count, words and mean transform time.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for i in &self.images {
            match i.matches.first() {
                Some(m) => writeln!(f, "{}  best: {} ({})", i.image, m.image, m.score)?,
                None => writeln!(f, "{}  best: no match", i.image)?,
            }
        }
        let mean = self.transform_ms.iter().sum::<f64>() / self.transform_ms.len() as f64;
        write!(
            f,
            "{} images, {} words, transform {mean:.3} ms per image on average",
            self.images.len(),
            self.words
        )
    }
}
