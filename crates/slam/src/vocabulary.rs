//! The bag-of-words vocabulary loop closing uses: a file the user gives (DBoW2 / ORB-SLAM2
//! text such as `ORBvoc.txt`, or slam-orb's binary), or the one built in. The built-in one
//! (k = 10, L = 4) was trained only on slam-sim renders (`tools/fixtures/bow/
//! make_sim_vocabulary.sh`), so it needs no download; a vocabulary trained on real images
//! recognises real places better.

use std::path::Path;
use std::sync::Arc;

use slam_orb::bow::Vocabulary;

use crate::error::Result;

/// The built-in vocabulary's bytes (slam-orb's binary format).
const BUILT_IN: &[u8] = include_bytes!("../assets/sim_k10_l4.bin");

/// The vocabulary of `file` (text or binary, told apart by its first bytes), or the built-in
/// one without a file.
pub fn load_vocabulary(file: Option<&Path>) -> Result<Arc<Vocabulary>> {
    let vocabulary = match file {
        Some(path) => Vocabulary::load(path)
            .map(|(vocabulary, _)| vocabulary)
            .map_err(|e| crate::Error::Rig(format!("vocabulary {}: {e}", path.display())))?,
        None => Vocabulary::from_binary(BUILT_IN)
            .map_err(|e| crate::Error::Rig(format!("the built-in vocabulary: {e}")))?,
    };
    Ok(Arc::new(vocabulary))
}
