//! Binary vocabularies (`Vocabulary::from_binary`); one that loads must save to the same
//! vocabulary again.
#![no_main]

use libfuzzer_sys::fuzz_target;
use slam_orb::bow::Vocabulary;

fuzz_target!(|data: &[u8]| {
    let Ok(vocabulary) = Vocabulary::from_binary(data) else {
        return;
    };
    let binary = vocabulary.to_binary();
    let again = Vocabulary::from_binary(&binary).expect("a saved vocabulary loads");
    assert_eq!(again.to_binary(), binary, "binary round trip");
});
