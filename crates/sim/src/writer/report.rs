//! A preset scenario simulated and written as a dataset in one call, with the figures a program
//! reports about it, and the list of presets. With the `serde` feature both serialize to the
//! keys of the workspace's `simulate` example's `--json`.

use std::fmt;
use std::path::{Path, PathBuf};
use std::time::Instant;

use super::{Summary, write};
use crate::error::Result;
use crate::scenario::{Scenario, Simulation};

/// What [`write_preset`] or [`write_scenario`] simulated and wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct WriteReport {
    /// The preset's name.
    pub scenario: String,
    /// Length of the sequence, seconds.
    pub seconds: f64,
    /// Seed of the scenario.
    pub seed: u64,
    /// The dataset's folder.
    pub out: PathBuf,
    /// What the writer produced.
    pub summary: Summary,
    /// Threads the renders could use (the `parallel` feature renders on rayon's global pool).
    pub threads: usize,
    /// Building the world and sampling trajectory, IMU and GPS, seconds.
    pub setup_seconds: f64,
    /// The whole call, seconds.
    pub total_seconds: f64,
}

impl WriteReport {
    /// Rendering and writing, seconds.
    pub fn write_seconds(&self) -> f64 {
        self.total_seconds - self.setup_seconds
    }

    /// Seconds of sequence per second of the whole call.
    pub fn realtime_factor(&self) -> f64 {
        self.seconds / self.total_seconds
    }
}

/// Simulates the preset `name` for `seconds` with `seed` and writes it under `dir` in the layout
/// of its imaging sensor (see [`write()`]), calling `progress(done, total)` after each frame.
pub fn write_preset(
    name: &str,
    seconds: f64,
    seed: u64,
    dir: &Path,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<WriteReport> {
    write_scenario(&Scenario::preset(name, seconds, seed)?, dir, progress)
}

/// [`write_preset`] of any scenario (a preset with outages added, say).
pub fn write_scenario(
    scenario: &Scenario,
    dir: &Path,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<WriteReport> {
    let start = Instant::now();
    let sim = Simulation::new(scenario)?;
    let setup_seconds = start.elapsed().as_secs_f64();
    let summary = write(&sim, dir, progress)?;
    Ok(WriteReport {
        scenario: scenario.name.clone(),
        seconds: scenario.duration,
        seed: scenario.seed,
        out: dir.to_path_buf(),
        summary,
        threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
        setup_seconds,
        total_seconds: start.elapsed().as_secs_f64(),
    })
}

impl fmt::Display for WriteReport {
    /// The scenario and folder, what was written, and the timings, one line each.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (name, seconds, seed) = (&self.scenario, self.seconds, self.seed);
        writeln!(
            f,
            "{name}: {seconds:.1} s, seed {seed} -> {}",
            self.out.display()
        )?;
        let s = &self.summary;
        writeln!(
            f,
            "  {} frames ({} images), {} IMU samples, {} GPS fixes, {:.1} MB",
            s.frames,
            s.images,
            s.imu_samples,
            s.gps_fixes,
            s.bytes as f64 / 1e6
        )?;
        write!(
            f,
            "  world+IMU+GPS {:.2} s, images {:.2} s, total {:.2} s ({:.2}x real time)",
            self.setup_seconds,
            self.write_seconds(),
            self.total_seconds,
            self.realtime_factor()
        )
    }
}

/// The preset scenarios with their one-line descriptions ([`Scenario::names`],
/// [`Scenario::describe`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Presets;

impl fmt::Display for Presets {
    /// One preset a line: the name in a column of 24, then its description.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, name) in Scenario::names().iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{name:24} {}", Scenario::describe(name).unwrap_or(""))?;
        }
        Ok(())
    }
}

#[cfg(feature = "serde")]
mod serialize {
    use serde::ser::{Serialize, SerializeSeq, SerializeStruct, Serializer};

    use super::{Presets, WriteReport};
    use crate::scenario::Scenario;

    impl Serialize for WriteReport {
        /// The scenario, the folder, the writer's counts and the timings, flat.
        fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
            let s = &self.summary;
            let mut st = serializer.serialize_struct("WriteReport", 14)?;
            st.serialize_field("scenario", &self.scenario)?;
            st.serialize_field("seconds", &self.seconds)?;
            st.serialize_field("seed", &self.seed)?;
            st.serialize_field("out", &self.out.display().to_string())?;
            st.serialize_field("frames", &s.frames)?;
            st.serialize_field("images", &s.images)?;
            st.serialize_field("imu_samples", &s.imu_samples)?;
            st.serialize_field("gps_fixes", &s.gps_fixes)?;
            st.serialize_field("bytes", &s.bytes)?;
            st.serialize_field("threads", &self.threads)?;
            st.serialize_field("setup_seconds", &self.setup_seconds)?;
            st.serialize_field("write_seconds", &self.write_seconds())?;
            st.serialize_field("total_seconds", &self.total_seconds)?;
            st.serialize_field("realtime_factor", &self.realtime_factor())?;
            st.end()
        }
    }

    impl Serialize for Presets {
        /// An array of `{"name", "description"}` objects.
        fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
            #[derive(serde::Serialize)]
            struct Preset {
                name: &'static str,
                description: Option<&'static str>,
            }
            let names = Scenario::names();
            let mut seq = serializer.serialize_seq(Some(names.len()))?;
            for &name in names {
                let description = Scenario::describe(name);
                seq.serialize_element(&Preset { name, description })?;
            }
            seq.end()
        }
    }
}
