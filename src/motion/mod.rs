//! Motion capture: BVH in, skeleton and forward kinematics, glitch repair, motion beats and
//! accents, 4-beat units, and the 37 features of a stretch of motion.
//!
//! The types below are the contract the rest of the pipeline builds on
//! (store, graph, synthesis); the functions that fill them live in submodules.

use serde::{Deserialize, Serialize};

pub mod accents;
pub mod analysis;
pub mod beats;
pub mod body;
pub mod bvh;
pub mod ease;
pub mod error;
pub mod features;
pub mod fk;
pub mod flip;
pub mod footlock;
pub mod glitch;
pub mod pole;
pub mod retarget;
pub mod rotation;
pub mod stored;
pub mod units;

pub use accents::Accent;
pub use analysis::{
    analyze, repair_and_analyze, AnalysisOptions, MotionAnalysis, MotionSegment, MotionUnit,
};
pub use bvh::{load_file, parse_bvh};
pub use error::MotionError;
pub use features::{feature_names, segment_features};
pub use stored::StoredClip;

/// One channel of a BVH joint, in file order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Channel {
    Xposition,
    Yposition,
    Zposition,
    Xrotation,
    Yrotation,
    Zrotation,
}

/// A joint of the hierarchy. Joints are stored depth-first, so a parent always
/// comes before its children.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Joint {
    pub name: String,
    pub parent: Option<usize>,
    /// Offset from the parent joint, in file units.
    pub offset: [f64; 3],
    pub channels: Vec<Channel>,
    /// `End Site` offset, when the joint ends a chain.
    pub end_site: Option<[f64; 3]>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Skeleton {
    pub joints: Vec<Joint>,
}

/// A parsed clip: a skeleton and its channel values, frame-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Clip {
    pub skeleton: Skeleton,
    /// Seconds per frame.
    pub frame_time: f64,
    /// `frame_count * channel_count` values, in the order of the joints' channels.
    pub values: Vec<f64>,
}

impl Skeleton {
    /// Number of channel values per frame.
    pub fn channel_count(&self) -> usize {
        self.joints.iter().map(|j| j.channels.len()).sum()
    }

    /// Index of the joint called `name`.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Index of each joint's first value within a frame.
    pub fn channel_starts(&self) -> Vec<usize> {
        let mut next = 0;
        self.joints
            .iter()
            .map(|j| {
                let s = next;
                next += j.channels.len();
                s
            })
            .collect()
    }
}

impl Clip {
    pub fn channel_count(&self) -> usize {
        self.skeleton.channel_count()
    }

    pub fn frame_count(&self) -> usize {
        self.values
            .len()
            .checked_div(self.channel_count())
            .unwrap_or(0)
    }

    /// Frames per second from the header's frame time.
    pub fn fps(&self) -> f64 {
        1.0 / self.frame_time
    }

    /// Channel values of frame `i` (panics if out of range, like slice indexing).
    pub fn frame(&self, i: usize) -> &[f64] {
        let c = self.channel_count();
        &self.values[i * c..(i + 1) * c]
    }

    pub fn frames(&self) -> impl Iterator<Item = &[f64]> {
        self.values.chunks_exact(self.channel_count().max(1))
    }

    pub fn duration_s(&self) -> f64 {
        self.frame_count() as f64 * self.frame_time
    }
}

impl Skeleton {
    /// Human-readable differences in topology (joint names, parents, channel lists); empty
    /// when the two skeletons can share motion data. Offsets may differ.
    pub fn topology_diff(&self, other: &Skeleton) -> Vec<String> {
        let mut out = Vec::new();
        if self.joints.len() != other.joints.len() {
            out.push(format!(
                "{} joints vs {}",
                self.joints.len(),
                other.joints.len()
            ));
        }
        let name = |s: &Skeleton, p: Option<usize>| {
            p.map_or("(none)".to_string(), |i| s.joints[i].name.clone())
        };
        for (i, (a, b)) in self.joints.iter().zip(&other.joints).enumerate() {
            if a.name != b.name {
                out.push(format!("joint {i}: {:?} vs {:?}", a.name, b.name));
                continue;
            }
            if a.parent != b.parent {
                out.push(format!(
                    "joint {:?}: parent {:?} vs {:?}",
                    a.name,
                    name(self, a.parent),
                    name(other, b.parent)
                ));
            }
            if a.channels != b.channels {
                out.push(format!(
                    "joint {:?}: channels {:?} vs {:?}",
                    a.name, a.channels, b.channels
                ));
            }
        }
        out
    }
}
