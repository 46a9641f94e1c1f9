//! Ids of keyframes and map points: the map is an arena addressed by them (no reference cycles,
//! no `Rc`), and a frame refers to its matched points by id.

/// Id of a keyframe (never reused).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct KeyFrameId(pub u64);

/// Id of a map point (never reused).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MapPointId(pub u64);

/// Id of a map of the [`Atlas`](crate::map::Atlas) (never reused; the first map is 0). Not
/// written to map files: a loaded map is the first of its run's atlas.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MapId(pub u64);
