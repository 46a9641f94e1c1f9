//! What local mapping and loop closing did since the system last looked: the map compared
//! with what was seen of it. slam-vio knows nothing of the facade's events (it does not
//! depend on `slam`), and its stages may run on their own threads; the map, their one shared
//! product, says it all: keyframe ids are never reused, each loop correction adds a loop edge
//! (never removed: its keyframes are never culled), the IMU initialisation is kept. The
//! atlas's maps are all looked at: a map set aside keeps its keyframes.

use std::collections::BTreeSet;

use slam_optim::lie::LieGroup;
use slam_vio::{Atlas, KeyFrameId, Map};

use super::events::{Event, ImuInitialised, KeyFramePose, LoopClosed, MapsMerged};

/// What has been seen of a map.
#[derive(Debug)]
pub(crate) struct MapWatch {
    keyframes: BTreeSet<KeyFrameId>,
    loops: BTreeSet<(KeyFrameId, KeyFrameId)>,
    /// The atlas's merges seen.
    merges: usize,
    imu_initialised: bool,
}

impl MapWatch {
    /// Has seen `atlas` as it is (a loaded map's keyframes are no news).
    pub(crate) fn new(atlas: &Atlas) -> Self {
        Self {
            keyframes: atlas
                .maps()
                .flat_map(Map::keyframes)
                .map(|k| k.id())
                .collect(),
            loops: atlas.maps().flat_map(Map::loop_edges).collect(),
            merges: atlas.merges().len(),
            imu_initialised: atlas.active().imu_initialisation().is_some(),
        }
    }

    /// What changed in `map` since the last look: keyframes erased, then inserted (by id),
    /// maps merged, loops closed (a merge's link is no loop), the IMU initialised. A keyframe inserted and erased between two looks is
    /// neither.
    pub(crate) fn changes(&mut self, atlas: &Atlas) -> Vec<Event> {
        let mut events = Vec::new();
        let inserted: Vec<KeyFramePose> = atlas
            .maps()
            .flat_map(Map::keyframes)
            .filter(|k| !self.keyframes.contains(&k.id()))
            .map(|k| KeyFramePose {
                id: k.id(),
                frame: k.frame_id(),
                t: k.stamp(),
                t_wc: k.t_cw().inverse(),
            })
            .collect();
        if self.keyframes.len() + inserted.len() != atlas.keyframe_count() {
            self.keyframes.retain(|&id| {
                let kept = atlas.maps().any(|m| m.keyframe(id).is_some());
                if !kept {
                    events.push(Event::KeyFrameErased(id));
                }
                kept
            });
        }
        for keyframe in inserted {
            self.keyframes.insert(keyframe.id);
            events.push(Event::KeyFrameInserted(keyframe));
        }
        for merge in &atlas.merges()[self.merges..] {
            let link = (merge.keyframe, merge.old_keyframe);
            self.loops.insert((link.0.min(link.1), link.0.max(link.1)));
            events.push(Event::MapsMerged(MapsMerged {
                from: merge.from,
                into: merge.into,
                keyframe: merge.keyframe,
                old_keyframe: merge.old_keyframe,
            }));
        }
        self.merges = atlas.merges().len();
        for (old, new) in atlas.maps().flat_map(Map::loop_edges) {
            if self.loops.insert((old, new)) {
                events.push(Event::LoopClosed(LoopClosed {
                    keyframe: new,
                    loop_keyframe: old,
                }));
            }
        }
        let active = atlas.active();
        if let Some(init) = active
            .imu_initialisation()
            .filter(|_| !self.imu_initialised)
        {
            self.imu_initialised = true;
            events.push(Event::ImuInitialised(ImuInitialised {
                t: init.stamp,
                r_wg: init.estimate.r_wg,
                bias: init.estimate.bias,
            }));
        }
        events
    }
}
