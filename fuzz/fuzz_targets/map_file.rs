//! Map files through `Map::load` (a path). The first byte picks what the rest is: even, the
//! whole file as it comes (the header's checks: magic, version, length, checksum); odd, a
//! payload put behind a valid header, so that the fuzzer reaches the postcard decoding and the
//! map's consistency checks, which a random checksum almost never lets through.
#![no_main]

use std::sync::LazyLock;

use libfuzzer_sys::fuzz_target;
use slam_fuzz::{Scratch, map_file_with_payload};
use slam_vio::Map;

static SCRATCH: LazyLock<Scratch> = LazyLock::new(|| Scratch::new("map_file"));

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    let bytes = if mode % 2 == 0 {
        rest.to_vec()
    } else {
        map_file_with_payload(rest)
    };
    let path = SCRATCH.write("map.slammap", &bytes);
    let _ = Map::load(&path, None);
});
