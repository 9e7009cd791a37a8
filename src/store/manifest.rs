//! `library.toml`: per-clip metadata that the BVH files cannot carry.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

#[derive(Debug, Clone, Default, Deserialize)]
pub struct Manifest {
    #[serde(default)]
    pub library: LibrarySection,
    #[serde(default, rename = "clip")]
    pub clips: Vec<ClipEntry>,
}

#[derive(Debug, Clone, Default, Deserialize)]
pub struct LibrarySection {
    pub name: Option<String>,
    /// The clip whose skeleton becomes the library's, relative to the manifest.
    pub reference_clip: Option<String>,
}

#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
pub struct ClipMeta {
    #[serde(default)]
    pub style: Option<String>,
    #[serde(default)]
    pub description: Option<String>,
    /// Frames dropped at the start (settling jitter, reference poses).
    #[serde(default)]
    pub trim_start: usize,
    /// Inclusive frame ranges with known pose jumps, repaired at ingest (`motion::glitch`)
    /// along with the jumps found automatically.
    #[serde(default)]
    pub avoid: Vec<[usize; 2]>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct ClipEntry {
    pub file: String,
    #[serde(flatten)]
    pub meta: ClipMeta,
}

pub const MANIFEST_NAME: &str = "library.toml";

impl Manifest {
    pub fn read(path: &Path) -> anyhow::Result<Manifest> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
    }

    /// Metadata by canonical file path, for the manifest that lives in `dir`.
    pub fn by_path(&self, dir: &Path) -> HashMap<PathBuf, ClipMeta> {
        self.clips
            .iter()
            .map(|c| (canonical(&dir.join(&c.file)), c.meta.clone()))
            .collect()
    }
}

pub fn canonical(p: &Path) -> PathBuf {
    p.canonicalize().unwrap_or_else(|_| p.to_path_buf())
}
