//! Finding the BVH files named on the command line, with their manifest metadata.

use std::collections::HashMap;
use std::io::Read;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};

use super::ingest::ClipSource;
use super::manifest::{canonical, ClipMeta, Manifest, MANIFEST_NAME};

/// Largest file read from disk (gzipped or not): the BVH boundary caps the text again.
const MAX_FILE_BYTES: u64 = 64 * 1024 * 1024;

fn is_bvh(path: &Path) -> bool {
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    name.ends_with(".bvh") || name.ends_with(".bvh.gz")
}

fn clip_name(path: &Path) -> String {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("clip");
    let lower = name.to_ascii_lowercase();
    for ext in [".bvh.gz", ".bvh"] {
        if lower.ends_with(ext) {
            return name[..name.len() - ext.len()].to_string();
        }
    }
    name.to_string()
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) -> anyhow::Result<()> {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot read folder {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            walk(&p, out)?;
        } else if is_bvh(&p) {
            out.push(p);
        }
    }
    Ok(())
}

/// A folder's manifest as read: its clips' metadata and the licence file it names.
type ReadManifest = (HashMap<PathBuf, ClipMeta>, Option<PathBuf>);

/// Manifests that may describe `path`: in its folder or the two above.
#[derive(Default)]
struct Manifests {
    loaded: HashMap<PathBuf, Option<ReadManifest>>,
}

impl Manifests {
    fn lookup(&mut self, file: &Path) -> anyhow::Result<(ClipMeta, bool)> {
        let file = canonical(file);
        for dir in file.ancestors().skip(1).take(3) {
            let entry = match self.loaded.get(dir) {
                Some(e) => e,
                None => {
                    let m = dir.join(MANIFEST_NAME);
                    let parsed = if m.is_file() {
                        let manifest = Manifest::read(&m)?;
                        let reference = manifest
                            .library
                            .reference_clip
                            .as_ref()
                            .map(|r| canonical(&dir.join(r)));
                        Some((manifest.by_path(dir), reference))
                    } else {
                        None
                    };
                    self.loaded.entry(dir.to_path_buf()).or_insert(parsed)
                }
            };
            if let Some((metas, reference)) = entry {
                if let Some(meta) = metas.get(&file) {
                    return Ok((meta.clone(), reference.as_deref() == Some(file.as_path())));
                }
            }
        }
        Ok((ClipMeta::default(), false))
    }
}

/// Read a whole file, refusing anything larger than `cap` bytes before reading it all.
pub fn read_capped(path: &Path, cap: u64) -> anyhow::Result<Vec<u8>> {
    let file =
        std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let mut bytes = Vec::new();
    file.take(cap + 1)
        .read_to_end(&mut bytes)
        .with_context(|| format!("cannot read {}", path.display()))?;
    if bytes.len() as u64 > cap {
        bail!("{}: file is larger than {} MiB", path.display(), cap >> 20);
    }
    Ok(bytes)
}

/// Exactly the BVH files named (folders: every `.bvh`/`.bvh.gz` below them), read into memory.
pub fn collect_sources(paths: &[PathBuf]) -> anyhow::Result<Vec<ClipSource>> {
    let mut files = Vec::new();
    for p in paths {
        if p.is_dir() {
            let before = files.len();
            walk(p, &mut files)?;
            if files.len() == before {
                bail!("{}: no .bvh or .bvh.gz files in this folder", p.display());
            }
        } else if p.exists() {
            files.push(p.clone());
        } else {
            bail!("{}: no such file or folder", p.display());
        }
    }
    let mut manifests = Manifests::default();
    files
        .iter()
        .map(|f| {
            let (meta, reference) = manifests.lookup(f)?;
            let bytes = read_capped(f, MAX_FILE_BYTES)?;
            Ok(ClipSource {
                name: clip_name(f),
                bytes,
                meta,
                reference,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clip_names_drop_the_extension() {
        assert_eq!(clip_name(Path::new("a/05_02.bvh.gz")), "05_02");
        assert_eq!(clip_name(Path::new("x.BVH")), "x");
        assert!(is_bvh(Path::new("A.Bvh.GZ")) && !is_bvh(Path::new("a.txt")));
    }

    #[test]
    fn bundled_manifest_describes_its_clips() {
        let dir = crate::config::bundled_library_dir();
        let mut m = Manifests::default();
        let (meta, reference) = m.lookup(&dir.join("cmu/05_05.bvh.gz")).unwrap();
        assert_eq!(meta.style.as_deref(), Some("modern"));
        assert_eq!(meta.trim_start, 5);
        assert!(!reference);
        let (meta, _) = m.lookup(&dir.join("cmu/60_08.bvh.gz")).unwrap();
        assert_eq!(meta.style.as_deref(), Some("salsa"));
        assert!(meta.avoid.contains(&[2930, 2958]));
        assert!(
            m.lookup(&dir.join("cmu/05_02.bvh.gz")).unwrap().1,
            "05_02 is the reference clip"
        );
    }

    #[test]
    fn missing_paths_are_an_error() {
        let err = collect_sources(&[PathBuf::from("no/such/file.bvh")]).unwrap_err();
        assert!(err.to_string().contains("no such file"), "{err}");
    }
}
