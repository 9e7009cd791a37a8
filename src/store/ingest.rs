//! Adding clips to a library: parse, check topology, retarget onto the library
//! skeleton, analyse, store, rebuild the graph — all in one transaction.

use std::collections::HashSet;

use rayon::prelude::*;
use serde::Serialize;
use sha2::{Digest, Sha256};
use sqlx::{Row, SqlitePool};

use super::blob::f64s_to_f32_blob;
use super::graph::rebuild_graph;
use super::manifest::ClipMeta;
use super::StoreError;
use crate::error_code::ErrorCode;
use crate::graph::GraphParams;
use crate::motion::{self, Clip, MotionError, Skeleton};

/// One clip to add: its name in the library, the BVH bytes (plain or gzipped), metadata.
#[derive(Debug, Clone)]
pub struct ClipSource {
    pub name: String,
    pub bytes: Vec<u8>,
    pub meta: ClipMeta,
    /// Its skeleton becomes the library's when the library has none yet.
    pub reference: bool,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct LibraryTotals {
    pub clips: i64,
    /// 4-beat units (in the graph or not).
    pub units: i64,
    /// Unit edges.
    pub edges: i64,
    /// Windows in the graph: the nodes matching uses.
    pub graph_nodes: i64,
    /// Windows in the graph per style (`mixed`: windows across styles).
    pub nodes_per_style: std::collections::BTreeMap<String, i64>,
    pub version: i64,
}

#[derive(Debug, Clone, Serialize)]
pub struct IngestReport {
    pub library: String,
    pub added: Vec<String>,
    /// Clips whose content was already in the library.
    pub already_present: Vec<String>,
    /// Added clips too short for a steady motion beat: stored, but without units.
    pub without_segments: Vec<String>,
    /// Glitches repaired per added clip (inclusive frame ranges, `motion::glitch`).
    pub repairs: std::collections::BTreeMap<String, Vec<motion::glitch::Repair>>,
    /// Units left out per added clip for a jerk spike the repair could not smooth
    /// (first beat of each).
    pub jerky_units: std::collections::BTreeMap<String, Vec<usize>>,
    pub totals: LibraryTotals,
    /// Parse + retarget + analyse, store, graph rebuild (milliseconds).
    pub timings_ms: std::collections::BTreeMap<&'static str, f64>,
}

#[derive(Debug, thiserror::Error)]
pub enum IngestError {
    #[error("{name}: {source}")]
    Motion { name: String, source: MotionError },
    #[error("{name}: its skeleton differs from library `{library}`'s: {}", diffs.join("; "))]
    Topology {
        name: String,
        library: String,
        diffs: Vec<String>,
    },
    #[error("nothing to ingest: no BVH files given")]
    NothingGiven,
    #[error("the bundled motion library cannot be read: {0}")]
    Bundled(String),
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error("the ingest failed unexpectedly")]
    Internal,
}

impl From<sqlx::Error> for IngestError {
    fn from(e: sqlx::Error) -> Self {
        IngestError::Store(StoreError::Sql(e))
    }
}

impl IngestError {
    pub fn code(&self) -> ErrorCode {
        match self {
            IngestError::Motion { source, .. } => source.code(),
            IngestError::Topology { .. } => ErrorCode::TopologyMismatch,
            IngestError::NothingGiven => ErrorCode::NoInput,
            IngestError::Bundled(_) => ErrorCode::BundledLibraryMissing,
            IngestError::Store(e) => e.code(),
            IngestError::Internal => ErrorCode::InternalError,
        }
    }
}

/// A clip ready to store.
struct Prepared {
    name: String,
    hash: String,
    meta: ClipMeta,
    source_fps: f64,
    clip: Clip,
    retarget_scale: f64,
    analysis: motion::MotionAnalysis,
    repairs: Vec<motion::glitch::Repair>,
}

pub fn content_hash(bytes: &[u8]) -> String {
    hex::encode(Sha256::digest(bytes))
}

/// The library row, if it exists: (id, skeleton, unit_m).
async fn library_row(
    pool: &SqlitePool,
    name: &str,
) -> Result<Option<(i64, Option<Skeleton>, Option<f64>)>, StoreError> {
    let row = sqlx::query("SELECT id, skeleton_json, unit_m FROM libraries WHERE name = ?")
        .bind(name)
        .fetch_optional(pool)
        .await?;
    row.map(|r| {
        let skeleton =
            match r.get::<Option<String>, _>(1) {
                Some(json) => Some(serde_json::from_str(&json).map_err(|e| {
                    StoreError::Corrupt(format!("skeleton of library `{name}`: {e}"))
                })?),
                None => None,
            };
        Ok((r.get(0), skeleton, r.get(2)))
    })
    .transpose()
}

/// Add `sources` to library `library` and rebuild its graph. Clips already in the
/// library (same content) are skipped; any bad clip fails the whole call and
/// leaves the database as it was.
pub async fn ingest(
    pool: &SqlitePool,
    library: &str,
    sources: Vec<ClipSource>,
    params: &GraphParams,
) -> Result<IngestReport, IngestError> {
    if sources.is_empty() {
        return Err(IngestError::NothingGiven);
    }
    let existing = library_row(pool, library).await?;
    let known: HashSet<String> = match &existing {
        Some((id, ..)) => sqlx::query_scalar("SELECT content_hash FROM clips WHERE library_id = ?")
            .bind(id)
            .fetch_all(pool)
            .await?
            .into_iter()
            .collect(),
        None => HashSet::new(),
    };

    // Skip what is already there (or given twice), keeping the first occurrence.
    let mut seen = known.clone();
    let mut fresh = Vec::new();
    let mut already_present = Vec::new();
    for s in sources {
        // Over the BVH text, so a clip gzipped or not is the same clip; bytes that
        // do not decompress fail in the parser below.
        let hash = match motion::bvh::decompressed(&s.bytes) {
            Ok(text) => content_hash(&text),
            Err(_) => content_hash(&s.bytes),
        };
        if seen.insert(hash.clone()) {
            fresh.push((hash, s));
        } else {
            already_present.push(s.name);
        }
    }

    let (library_skeleton, library_unit) = match &existing {
        Some((_, Some(skel), Some(unit))) => (Some(skel.clone()), Some(*unit)),
        _ => (None, None),
    };
    let library_name = library.to_string();
    let mut timings = std::collections::BTreeMap::new();
    let clock = std::time::Instant::now();
    let (prepared, skeleton, unit_m, height_m) = tokio::task::spawn_blocking(move || {
        prepare(fresh, library_skeleton, library_unit, &library_name)
    })
    .await
    .map_err(|e| {
        // The panic's text is for the log, never for a client.
        tracing::error!(error = %e, "ingest worker failed");
        IngestError::Internal
    })??;

    timings.insert("analysis", clock.elapsed().as_secs_f64() * 1e3);
    let clock = std::time::Instant::now();
    let mut tx = pool.begin().await?;
    let library_id: i64 = match existing {
        Some((id, ..)) => id,
        None => {
            sqlx::query_scalar("INSERT INTO libraries (name) VALUES (?) RETURNING id")
                .bind(library)
                .fetch_one(&mut *tx)
                .await?
        }
    };
    if let Some(skeleton) = &skeleton {
        let json = serde_json::to_string(skeleton).expect("skeleton serialises");
        sqlx::query(
            "UPDATE libraries SET skeleton_json = ?, unit_m = ?, height_m = ? \
             WHERE id = ? AND skeleton_json IS NULL",
        )
        .bind(json)
        .bind(unit_m)
        .bind(height_m)
        .bind(library_id)
        .execute(&mut *tx)
        .await?;
    }
    let mut added = Vec::new();
    let mut without_segments = Vec::new();
    let mut repairs = std::collections::BTreeMap::new();
    let mut jerky_units = std::collections::BTreeMap::new();
    for p in prepared {
        insert_clip(&mut tx, library_id, &p).await?;
        if p.analysis.units.is_empty() {
            without_segments.push(p.name.clone());
        }
        if !p.repairs.is_empty() {
            repairs.insert(p.name.clone(), p.repairs.clone());
        }
        if !p.analysis.jerky_units.is_empty() {
            jerky_units.insert(p.name.clone(), p.analysis.jerky_units.clone());
        }
        added.push(p.name);
    }
    timings.insert("store", clock.elapsed().as_secs_f64() * 1e3);
    let clock = std::time::Instant::now();
    if !added.is_empty() {
        rebuild_graph(&mut tx, library_id, params).await?;
    }
    timings.insert("graph", clock.elapsed().as_secs_f64() * 1e3);
    let totals = super::graph::totals(&mut tx, library_id).await?;
    tx.commit().await?;
    Ok(IngestReport {
        library: library.to_string(),
        added,
        already_present,
        without_segments,
        repairs,
        jerky_units,
        totals,
        timings_ms: timings,
    })
}

type PrepareOutput = (Vec<Prepared>, Option<Skeleton>, f64, f64);

/// The CPU-heavy part: parse, retarget and analyse every clip, in parallel.
fn prepare(
    mut fresh: Vec<(String, ClipSource)>,
    library_skeleton: Option<Skeleton>,
    library_unit: Option<f64>,
    library: &str,
) -> Result<PrepareOutput, IngestError> {
    // The reference clip (if any) goes first: its skeleton founds a new library.
    fresh.sort_by_key(|(_, s)| !s.reference);
    let parsed: Vec<(String, ClipSource, Clip)> = fresh
        .into_par_iter()
        .map(|(hash, s)| match motion::parse_bvh(&s.bytes) {
            Ok(clip) => Ok((hash, s, clip)),
            Err(source) => Err(IngestError::Motion {
                name: s.name.clone(),
                source,
            }),
        })
        .collect::<Result<_, _>>()?;
    let Some(first) = parsed.first() else {
        return Ok((Vec::new(), None, library_unit.unwrap_or(0.0), 0.0));
    };
    let skeleton = library_skeleton
        .clone()
        .unwrap_or_else(|| first.2.skeleton.clone());
    let (unit_m, height_m) = match library_unit {
        Some(u) => (u, motion::units::standing_height(&first.2) * u),
        None => {
            let scale = motion::units::unit_m(&first.2).map_err(|source| IngestError::Motion {
                name: first.1.name.clone(),
                source,
            })?;
            (scale.unit_m, scale.height_m)
        }
    };
    let prepared = parsed
        .into_par_iter()
        .map(|(hash, s, clip)| {
            let diffs = skeleton.topology_diff(&clip.skeleton);
            if !diffs.is_empty() {
                return Err(IngestError::Topology {
                    name: s.name,
                    library: library.to_string(),
                    diffs,
                });
            }
            let source_fps = clip.fps();
            let (mut clip, retarget_scale) =
                motion::retarget::retarget(&clip, &skeleton).map_err(|source| {
                    IngestError::Motion {
                        name: s.name.clone(),
                        source,
                    }
                })?;
            let known: Vec<(usize, usize)> = s.meta.avoid.iter().map(|r| (r[0], r[1])).collect();
            let (analysis, repairs) =
                analyse_clip(&mut clip, s.meta.trim_start, &known, unit_m, height_m).map_err(
                    |source| IngestError::Motion {
                        name: s.name.clone(),
                        source,
                    },
                )?;
            Ok(Prepared {
                name: s.name,
                hash,
                meta: s.meta,
                source_fps,
                clip,
                retarget_scale,
                analysis,
                repairs,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((
        prepared,
        library_skeleton.is_none().then_some(skeleton),
        unit_m,
        height_m,
    ))
}

async fn insert_clip(
    tx: &mut sqlx::Transaction<'_, sqlx::Sqlite>,
    library_id: i64,
    p: &Prepared,
) -> Result<(), IngestError> {
    let a = &p.analysis;
    let clip_id: i64 = sqlx::query_scalar(
        "INSERT INTO clips (library_id, name, content_hash, style, description, source_fps, fps, \
         frame_count, channel_count, trim_start, avoid_json, retarget_scale, height_m, tempo_bpm, \
         beats_json, frames, accents_json, repairs_json) \
         VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?) RETURNING id",
    )
    .bind(library_id)
    .bind(&p.name)
    .bind(&p.hash)
    .bind(&p.meta.style)
    .bind(&p.meta.description)
    .bind(p.source_fps)
    .bind(p.clip.fps())
    .bind(p.clip.frame_count() as i64)
    .bind(p.clip.channel_count() as i64)
    .bind(p.meta.trim_start as i64)
    .bind(serde_json::to_string(&p.meta.avoid).expect("ranges serialise"))
    .bind(p.retarget_scale)
    .bind(a.height_m)
    .bind(a.tempo_bpm)
    .bind(serde_json::to_string(&a.beat_frames).expect("beats serialise"))
    .bind(f64s_to_f32_blob(&p.clip.values))
    .bind(serde_json::to_string(&a.accents).expect("accents serialise"))
    .bind(serde_json::to_string(&p.repairs).expect("repairs serialise"))
    .fetch_one(&mut **tx)
    .await?;
    insert_units(tx, library_id, clip_id, &a.units).await
}

/// One `segments` row per 4-beat unit of a clip.
async fn insert_units(
    tx: &mut sqlx::Transaction<'_, sqlx::Sqlite>,
    library_id: i64,
    clip_id: i64,
    units: &[motion::MotionUnit],
) -> Result<(), IngestError> {
    for chunk in units.chunks(100) {
        let mut sql = String::from(
            "INSERT INTO segments (library_id, clip_id, ordinal, start_frame, end_frame, first_beat, \
             beat_frames_json, features) VALUES ",
        );
        sql.push_str(&vec!["(?, ?, ?, ?, ?, ?, ?, ?)"; chunk.len()].join(", "));
        let mut q = sqlx::query(&sql);
        for u in chunk {
            q = q
                .bind(library_id)
                .bind(clip_id)
                .bind(u.first_beat as i64)
                .bind(u.start_frame as i64)
                .bind(u.end_frame as i64)
                .bind(u.first_beat as i64)
                .bind(serde_json::to_string(&u.beat_frames).expect("beats serialise"))
                .bind(Vec::<u8>::new());
        }
        q.execute(&mut **tx).await?;
    }
    Ok(())
}

/// Repair and analyse one retargeted clip. A valid clip too short for a steady beat is
/// kept without units.
pub(crate) fn analyse_clip(
    clip: &mut Clip,
    trim_start: usize,
    known: &[(usize, usize)],
    unit_m: f64,
    height_m: f64,
) -> Result<(motion::MotionAnalysis, Vec<motion::glitch::Repair>), MotionError> {
    let opts = motion::AnalysisOptions {
        trim_start,
        ..motion::AnalysisOptions::default()
    };
    match motion::repair_and_analyze(clip, &opts, known) {
        Err(MotionError::TooShort { what }) => {
            tracing::warn!("no units: {what}");
            Ok((
                motion::MotionAnalysis::without_units(clip, unit_m, height_m),
                Vec::new(),
            ))
        }
        done => done,
    }
}

/// Analyse a stored clip's frames as they are. They were repaired and their feet locked
/// when the clip was ingested; doing either again would change them (foot locking moves
/// a foot that is already planted by a little more), and an upgraded library would then
/// differ from a freshly ingested one.
fn analyse_stored(
    clip: &Clip,
    trim_start: usize,
    unit_m: f64,
    height_m: f64,
) -> Result<motion::MotionAnalysis, MotionError> {
    let opts = motion::AnalysisOptions {
        trim_start,
        ..motion::AnalysisOptions::default()
    };
    match motion::analyze(clip, &opts) {
        Err(MotionError::TooShort { what }) => {
            tracing::warn!("no units: {what}");
            Ok(motion::MotionAnalysis::without_units(
                clip, unit_m, height_m,
            ))
        }
        done => done,
    }
}

/// Re-analyse every clip of a library from its stored frames and rebuild its graph, in
/// one transaction: how a library stored in an older graph layout is brought up to date.
pub async fn reanalyse_library(
    pool: &SqlitePool,
    library_id: i64,
    params: &GraphParams,
) -> Result<(), IngestError> {
    let mut tx = pool.begin().await?;
    let (skeleton, unit_m) = super::graph::skeleton_of(&mut tx, library_id).await?;
    let height_m: f64 =
        sqlx::query_scalar("SELECT COALESCE(height_m, 0) FROM libraries WHERE id = ?")
            .bind(library_id)
            .fetch_one(&mut *tx)
            .await?;
    let clips = super::graph::clips_of(&mut tx, library_id).await?;
    let meta: Vec<i64> =
        sqlx::query("SELECT trim_start FROM clips WHERE library_id = ? ORDER BY id")
            .bind(library_id)
            .fetch_all(&mut *tx)
            .await?
            .into_iter()
            .map(|r| r.get(0))
            .collect();
    let redone = super::graph::blocking(|| {
        clips
            .par_iter()
            .zip(&meta)
            .map(|(c, trim)| {
                let clip = Clip {
                    skeleton: skeleton.clone(),
                    frame_time: 1.0 / c.fps,
                    values: c.values.clone(),
                };
                analyse_stored(&clip, *trim as usize, unit_m, height_m).map_err(|source| {
                    IngestError::Motion {
                        name: c.name.clone(),
                        source,
                    }
                })
            })
            .collect::<Result<Vec<_>, _>>()
    })?;
    sqlx::query("DELETE FROM segments WHERE library_id = ?")
        .bind(library_id)
        .execute(&mut *tx)
        .await?;
    for (c, a) in clips.iter().zip(&redone) {
        // The frames and the repairs found at ingest stay as they are.
        sqlx::query(
            "UPDATE clips SET beats_json = ?, tempo_bpm = ?, accents_json = ? WHERE id = ?",
        )
        .bind(serde_json::to_string(&a.beat_frames).expect("beats serialise"))
        .bind(a.tempo_bpm)
        .bind(serde_json::to_string(&a.accents).expect("accents serialise"))
        .bind(c.id)
        .execute(&mut *tx)
        .await?;
        insert_units(&mut tx, library_id, c.id, &a.units).await?;
    }
    rebuild_graph(&mut tx, library_id, params).await?;
    tx.commit().await?;
    Ok(())
}
