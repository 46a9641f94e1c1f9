//! EuRoC/ASL listings through `Euroc::open` (a folder): the input as cam0's `data.csv`, as
//! imu0's and as the ground truth's, one at a time in an otherwise empty `mav0`.
#![no_main]

use std::sync::LazyLock;

use libfuzzer_sys::fuzz_target;
use slam_dataset::Euroc;
use slam_fuzz::Scratch;

static SCRATCH: LazyLock<Scratch> = LazyLock::new(|| Scratch::new("euroc"));

fuzz_target!(|data: &[u8]| {
    for listing in [
        "cam0/data.csv",
        "imu0/data.csv",
        "state_groundtruth_estimate0/data.csv",
    ] {
        SCRATCH.write(listing, data);
        if let Ok(euroc) = Euroc::open(SCRATCH.root()) {
            let _ = euroc.events().count();
        }
        SCRATCH.remove(listing);
    }
});
