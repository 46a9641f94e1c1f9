//! Local mapping (with loop closing, if any) inline after each frame, or on its own thread.

use slam_vio::{LocalMapping, LoopStats, MappingStats};

use crate::error::Result;

/// Where local mapping and loop closing run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Execution {
    /// Tracking on the caller's thread, local mapping and loop closing on their own (the
    /// global BA after a loop on a fourth), as ORB-SLAM does.
    #[default]
    Threaded,
    /// Everything on the caller's thread, local mapping and loop closing inline after each
    /// frame: the same input gives the same output, bit for bit.
    Sequential,
}

/// Local mapping as [`Execution`] says.
#[derive(Debug)]
pub(crate) enum Mapping {
    Sequential(Box<LocalMapping>),
    Threaded(slam_vio::LocalMappingThread),
}

impl Mapping {
    pub(crate) fn start(local_mapping: LocalMapping, execution: Execution) -> Result<Self> {
        Ok(match execution {
            Execution::Sequential => Self::Sequential(Box::new(local_mapping)),
            Execution::Threaded => {
                let thread = local_mapping
                    .spawn()
                    .map_err(|e| crate::Error::Rig(format!("cannot start local mapping: {e}")))?;
                Self::Threaded(thread)
            }
        })
    }

    pub(crate) fn after_frame(&mut self) {
        if let Self::Sequential(m) = self {
            m.run();
        }
    }

    /// Maps what is left and returns the statistics of local mapping and loop closing; an
    /// error if its thread panicked.
    pub(crate) fn finish(self) -> Result<(MappingStats, Option<LoopStats>)> {
        let stats = |m: &LocalMapping| {
            let loops = m.loop_closing().map(|l| l.stats().clone());
            (m.stats().clone(), loops)
        };
        match self {
            Self::Sequential(m) => Ok(stats(&m)),
            Self::Threaded(t) => t
                .finish()
                .map(|m| stats(&m))
                .ok_or(crate::Error::Panicked("local mapping")),
        }
    }
}
