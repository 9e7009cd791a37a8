//! Writing a dance for its users: BVH, the BVH-shaped JSON, JSON v2 and binary glTF
//! (docs/output-formats.md). Every format goes through [`render`], from the same three
//! inputs: the figure that dances ([`Figure`]: the library skeleton or a user's rig), the
//! dance's channel values on it, and the song's time line.

pub mod bvh;
pub mod bvh_json;
mod decimal;
pub mod glb;
pub mod json;
mod poses;

pub use poses::{FramePose, Poses};

use glam::DQuat;
use serde::{Deserialize, Serialize};

use crate::motion::Skeleton;
use crate::store::Library;
use crate::synthesis::Dance;

/// The formats a dance is written in.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    Serialize,
    Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum OutputFormat {
    /// BVH text on the figure's skeleton.
    Bvh,
    /// JSON v2: quaternions, world positions in metres, parents as indices.
    Json,
    /// The BVH's hierarchy and channel values as JSON (the v1 layout).
    BvhJson,
    /// Binary glTF 2.0: skinned capsule mesh plus one animation.
    Glb,
}

impl OutputFormat {
    pub const ALL: [OutputFormat; 4] = [
        OutputFormat::Bvh,
        OutputFormat::Json,
        OutputFormat::BvhJson,
        OutputFormat::Glb,
    ];

    /// Every format, in the order results offer them.
    pub fn all() -> &'static [OutputFormat] {
        &Self::ALL
    }

    /// The name used by `?format=`, `--format` and in storage.
    pub fn name(self) -> &'static str {
        match self {
            OutputFormat::Bvh => "bvh",
            OutputFormat::Json => "json",
            OutputFormat::BvhJson => "bvh-json",
            OutputFormat::Glb => "glb",
        }
    }

    pub fn parse(name: &str) -> Option<OutputFormat> {
        let name = name.trim().to_ascii_lowercase();
        OutputFormat::ALL.into_iter().find(|f| f.name() == name)
    }

    pub fn media_type(self) -> &'static str {
        match self {
            OutputFormat::Bvh => "text/plain; charset=utf-8",
            OutputFormat::Json | OutputFormat::BvhJson => "application/json",
            OutputFormat::Glb => "model/gltf-binary",
        }
    }

    /// File name extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            OutputFormat::Bvh => "bvh",
            OutputFormat::Json => "json",
            OutputFormat::BvhJson => "bvh.json",
            OutputFormat::Glb => "glb",
        }
    }

    /// The format a file name asks for by its extension.
    pub fn from_file_name(name: &str) -> Option<OutputFormat> {
        let lower = name.to_ascii_lowercase();
        // Longest extension first: `dance.bvh.json` is BVH-JSON, not JSON.
        let mut by_length = OutputFormat::ALL;
        by_length.sort_by_key(|f| std::cmp::Reverse(f.extension().len()));
        by_length
            .into_iter()
            .find(|f| lower.ends_with(&format!(".{}", f.extension())))
    }
}

/// What dances: a skeleton, its rest pose and its unit.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    pub skeleton: Skeleton,
    /// Each joint's local rotation in the rest (bind) pose. Identity for BVH skeletons,
    /// whose rest pose is the bare offsets; a glTF rig's node rotations otherwise.
    pub rest: Vec<DQuat>,
    /// Metres per skeleton unit.
    pub unit_m: f64,
}

impl Figure {
    /// A figure whose rest pose is its bare offsets.
    pub fn bvh(skeleton: Skeleton, unit_m: f64) -> Figure {
        let rest = vec![DQuat::IDENTITY; skeleton.joints.len()];
        Figure {
            skeleton,
            rest,
            unit_m,
        }
    }

    /// The library's skeleton in real metres: its unit scaled back from the
    /// standard 1.7 m body the features use to the performers' measured height.
    pub fn library(library: &Library) -> Figure {
        let real = library.unit_m * library.height_m / crate::motion::units::STANDARD_HEIGHT_M;
        let unit_m = if real.is_finite() && real > 0.0 {
            real
        } else {
            library.unit_m
        };
        Figure::bvh(library.skeleton.clone(), unit_m)
    }
}

/// The song the dance is laid on.
#[derive(Debug, Clone, Copy)]
pub struct Timeline<'a> {
    pub beats_s: &'a [f64],
    pub duration_s: f64,
}

/// The dance in `format`, as the bytes of a file.
pub fn render(
    format: OutputFormat,
    figure: &Figure,
    dance: &Dance,
    timeline: &Timeline<'_>,
) -> Vec<u8> {
    match format {
        OutputFormat::Bvh => {
            bvh::write_bvh(&figure.skeleton, dance.fps, &dance.values).into_bytes()
        }
        OutputFormat::BvhJson => {
            bvh_json::write_json(&figure.skeleton, dance, timeline.beats_s).into_bytes()
        }
        OutputFormat::Json => json::write_json_v2(figure, dance, timeline),
        OutputFormat::Glb => glb::write_glb(figure, dance, timeline),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_extensions_pick_formats() {
        for f in OutputFormat::ALL {
            assert_eq!(OutputFormat::parse(f.name()), Some(f));
            let as_json = serde_json::to_value(f).unwrap();
            assert_eq!(as_json, f.name());
        }
        assert_eq!(OutputFormat::parse("fbx"), None);
        let pick = |n| OutputFormat::from_file_name(n);
        assert_eq!(pick("a.GLB"), Some(OutputFormat::Glb));
        assert_eq!(pick("a.json"), Some(OutputFormat::Json));
        assert_eq!(pick("a.bvh.json"), Some(OutputFormat::BvhJson));
        assert_eq!(pick("a.bvh"), Some(OutputFormat::Bvh));
        assert_eq!(pick("a.txt"), None);
    }
}
