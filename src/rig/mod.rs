//! The user's own character: a skeleton (from a BVH hierarchy or a glTF skin), which of
//! its joints plays which body part ([`roles`]), and the dance put on it by world-space
//! retargeting ([`retarget`]). Formulas: docs/output-formats.md.

pub mod accents;
pub mod load;
pub mod retarget;
pub mod roles;

use std::collections::BTreeMap;

use glam::DQuat;
use serde::{Deserialize, Serialize};

use crate::motion::Skeleton;
use crate::output::Figure;
pub use retarget::{retarget, RetargetReport};
pub use roles::{MappingError, Preset, Role};

/// A character skeleton ready to dance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rig {
    /// Its id in the `rigs` table, once stored.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub id: Option<i64>,
    pub name: String,
    /// `bvh` or `gltf`.
    pub source_format: String,
    pub skeleton: Skeleton,
    /// Each joint's local rest rotation `[x, y, z, w]` (identity for BVH rigs).
    pub rest: Vec<[f64; 4]>,
    /// Metres per skeleton unit.
    pub unit_m: f64,
    /// The body part of each joint; joints without one keep their rest pose.
    pub roles: Vec<Option<Role>>,
    /// The naming convention the roles came from (`None`: the explicit mapping alone).
    pub preset: Option<Preset>,
}

/// How to read a rig.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RigOptions {
    /// `None`: detect the convention from the joint names.
    pub preset: Option<Preset>,
    /// Role name → joint name, applied over the preset.
    pub mapping: BTreeMap<String, String>,
    /// Metres per unit, when the file's unit cannot be recognised.
    pub unit_m: Option<f64>,
}

#[derive(Debug, thiserror::Error)]
pub enum RigError {
    #[error("the rig's BVH: {0}")]
    Bvh(#[from] crate::motion::MotionError),
    #[error("the rig's glTF: {0}")]
    Gltf(String),
    #[error("the file is neither BVH (`HIERARCHY`) nor glTF (`.glb`, or `.gltf` JSON)")]
    UnknownFormat,
    #[error("joint roles: {0}")]
    Mapping(#[from] MappingError),
    #[error("{0}")]
    Invalid(String),
}

impl RigError {
    pub fn code(&self) -> crate::error_code::ErrorCode {
        crate::error_code::ErrorCode::InvalidRig
    }
}

impl Rig {
    /// Reads a BVH (text or gzip) or glTF (`.glb` or `.gltf` with embedded data) rig.
    pub fn from_bytes(name: &str, bytes: &[u8], opts: &RigOptions) -> Result<Rig, RigError> {
        let loaded = load::load(bytes)?;
        let preset = match opts.preset {
            Some(p) => Some(p),
            None => Preset::detect(&loaded.skeleton),
        };
        let roles = roles::assign(&loaded.skeleton, preset, &opts.mapping)?;
        let mut skeleton = loaded.skeleton;
        load::complete_channels(&mut skeleton, &roles);
        let unit_m = match opts.unit_m {
            Some(u) if u.is_finite() && u > 0.0 => u,
            Some(u) => {
                return Err(RigError::Invalid(format!(
                    "unit_m must be positive, got {u}"
                )))
            }
            None => loaded
                .unit_m
                .unwrap_or_else(|| load::guess_unit_m(&skeleton, &roles)),
        };
        Ok(Rig {
            id: None,
            name: name.to_string(),
            source_format: loaded.format.to_string(),
            rest: loaded.rest.iter().map(|q| q.to_array()).collect(),
            skeleton,
            unit_m,
            roles,
            preset,
        })
    }

    pub fn figure(&self) -> Figure {
        Figure {
            skeleton: self.skeleton.clone(),
            rest: self
                .rest
                .iter()
                .map(|q| DQuat::from_array(*q).normalize())
                .collect(),
            unit_m: self.unit_m,
        }
    }

    /// Standing height in metres, from the legs (see [`load::guess_unit_m`]).
    pub fn height_m(&self) -> f64 {
        load::leg_height_units(&self.skeleton, &self.roles) * self.unit_m
    }

    /// The short description `GET /rigs` lists.
    pub fn summary(&self) -> serde_json::Value {
        serde_json::json!({
            "name": self.name,
            "format": self.source_format,
            "joints": self.skeleton.joints.len(),
            "mapped_joints": self.roles.iter().flatten().count(),
            "preset": self.preset.map(Preset::name),
            "unit_m": self.unit_m,
            "height_m": self.height_m(),
        })
    }
}
