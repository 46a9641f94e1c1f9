//! DBoW2 / ORB-SLAM2 text vocabularies (`Vocabulary::from_text`); a vocabulary that loads
//! must survive both formats' round trips unchanged.
#![no_main]

use libfuzzer_sys::fuzz_target;
use slam_orb::bow::Vocabulary;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(vocabulary) = Vocabulary::from_text(text) else {
        return;
    };
    let binary = vocabulary.to_binary();
    let from_binary = Vocabulary::from_binary(&binary).expect("a saved vocabulary loads");
    assert_eq!(from_binary.to_binary(), binary, "binary round trip");
    let from_text = Vocabulary::from_text(&vocabulary.to_text()).expect("a saved text loads");
    assert_eq!(from_text.to_binary(), binary, "text round trip");
});
