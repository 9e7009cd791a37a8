//! The motion graph in SQLite: units (`segments`), unit edges (`edges`) and windows,
//! rebuilt inside the ingest transaction by `graph::assemble`, loaded once at start-up.

use std::collections::{BTreeMap, HashMap};

use serde::Serialize;
use sqlx::{Row, Sqlite, SqlitePool, Transaction};

use super::blob::{blob_to_f64s, f32_blob_to_f64s, f64s_to_blob};
use super::{Library, StoreError, StoredClip};
use crate::graph::{self, GraphParams, MotionGraph, Node, Unit};
use crate::motion::Skeleton;

/// Layout of the stored graph: 1 = 16-beat segments as nodes, 2 = units and windows,
/// 3 = windows with the features of their prefixes, 4 = clips' accents with their reach,
/// down to what a clip shows at a third of its speed (`motion::accents`).
pub const GRAPH_FORMAT: i64 = 4;

/// Run CPU-heavy work from async code without stalling a multi-threaded runtime.
pub(crate) fn blocking<T>(f: impl FnOnce() -> T) -> T {
    match tokio::runtime::Handle::try_current() {
        Ok(h) if h.runtime_flavor() == tokio::runtime::RuntimeFlavor::MultiThread => {
            tokio::task::block_in_place(f)
        }
        _ => f(),
    }
}

fn corrupt(what: impl std::fmt::Display) -> StoreError {
    StoreError::Corrupt(what.to_string())
}

pub(crate) async fn skeleton_of(
    conn: &mut sqlx::SqliteConnection,
    library_id: i64,
) -> Result<(Skeleton, f64), StoreError> {
    let row = sqlx::query("SELECT skeleton_json, unit_m FROM libraries WHERE id = ?")
        .bind(library_id)
        .fetch_one(&mut *conn)
        .await?;
    let json: Option<String> = row.get(0);
    let json = json.ok_or_else(|| corrupt("library has no skeleton"))?;
    let skeleton = serde_json::from_str(&json).map_err(|e| corrupt(format!("skeleton: {e}")))?;
    Ok((skeleton, row.get::<Option<f64>, _>(1).unwrap_or(1.0)))
}

pub(crate) async fn clips_of(
    conn: &mut sqlx::SqliteConnection,
    library_id: i64,
) -> Result<Vec<StoredClip>, StoreError> {
    let rows = sqlx::query(
        "SELECT id, name, style, fps, frame_count, channel_count, frames, beats_json, tempo_bpm, \
         accents_json FROM clips WHERE library_id = ? ORDER BY id",
    )
    .bind(library_id)
    .fetch_all(&mut *conn)
    .await?;
    rows.into_iter()
        .map(|r| {
            let name: String = r.get(1);
            let values = f32_blob_to_f64s(r.get::<&[u8], _>(6))
                .ok_or_else(|| corrupt(format!("frames of clip {name}")))?;
            let frame_count = r.get::<i64, _>(4) as usize;
            let channel_count = r.get::<i64, _>(5) as usize;
            if values.len() != frame_count * channel_count {
                return Err(corrupt(format!(
                    "clip {name}: frame data has the wrong length"
                )));
            }
            let beat_frames = serde_json::from_str(r.get::<&str, _>(7))
                .map_err(|e| corrupt(format!("beats of clip {name}: {e}")))?;
            let accents = serde_json::from_str(r.get::<&str, _>(9))
                .map_err(|e| corrupt(format!("accents of clip {name}: {e}")))?;
            Ok(StoredClip {
                id: r.get(0),
                name,
                style: r.get(2),
                fps: r.get(3),
                frame_count,
                channel_count,
                values,
                beat_frames,
                accents,
                tempo_bpm: r.get(8),
            })
        })
        .collect()
}

/// Every unit of the library, with the database ids of its rows, in clip order.
async fn units_of(
    conn: &mut sqlx::SqliteConnection,
    library_id: i64,
    clip_index: &HashMap<i64, usize>,
) -> Result<Vec<Unit>, StoreError> {
    let rows = sqlx::query(
        "SELECT id, clip_id, first_beat, start_frame, end_frame, beat_frames_json \
         FROM segments WHERE library_id = ? ORDER BY clip_id, ordinal",
    )
    .bind(library_id)
    .fetch_all(&mut *conn)
    .await?;
    rows.into_iter()
        .map(|r| {
            let id: i64 = r.get(0);
            let clip = *clip_index
                .get(&r.get::<i64, _>(1))
                .ok_or_else(|| corrupt(format!("unit {id} belongs to no clip")))?;
            Ok(Unit {
                segment_id: id,
                clip,
                first_beat: r.get::<i64, _>(2) as usize,
                start_frame: r.get::<i64, _>(3) as usize,
                end_frame: r.get::<i64, _>(4) as usize,
                beat_frames: serde_json::from_str(r.get::<&str, _>(5))
                    .map_err(|e| corrupt(format!("beats of unit {id}: {e}")))?,
            })
        })
        .collect()
}

/// Recompute the unit edges, the windows and which of them are in the graph.
pub async fn rebuild_graph(
    tx: &mut Transaction<'_, Sqlite>,
    library_id: i64,
    params: &GraphParams,
) -> Result<(), StoreError> {
    let (skeleton, unit_m) = skeleton_of(tx, library_id).await?;
    let clips = clips_of(tx, library_id).await?;
    let clip_index: HashMap<i64, usize> =
        clips.iter().enumerate().map(|(i, c)| (c.id, i)).collect();
    let units = units_of(tx, library_id, &clip_index).await?;
    let built = blocking(|| graph::assemble(&skeleton, unit_m, &clips, &units, params))
        .map_err(|e| corrupt(format!("graph of the stored clips: {e}")))?;

    for table in ["edges", "windows"] {
        sqlx::query(&format!("DELETE FROM {table} WHERE library_id = ?"))
            .bind(library_id)
            .execute(&mut **tx)
            .await?;
    }
    sqlx::query("UPDATE segments SET in_graph = 0 WHERE library_id = ?")
        .bind(library_id)
        .execute(&mut **tx)
        .await?;
    // Multi-row inserts: one statement per few hundred rows keeps ingest fast.
    for chunk in built.unit_edges.chunks(150) {
        let mut sql = String::from(
            "INSERT INTO edges (library_id, from_segment, to_segment, kind, cost, theta, dx, dz) VALUES ",
        );
        sql.push_str(&vec!["(?, ?, ?, ?, ?, ?, ?, ?)"; chunk.len()].join(", "));
        let mut q = sqlx::query(&sql);
        for e in chunk {
            q = q
                .bind(library_id)
                .bind(units[e.from].segment_id)
                .bind(units[e.to].segment_id)
                .bind(if e.natural { "natural" } else { "transition" })
                .bind(e.cost)
                .bind(e.alignment.theta)
                .bind(e.alignment.dx)
                .bind(e.alignment.dz);
        }
        q.execute(&mut **tx).await?;
    }
    let members: Vec<i64> = units
        .iter()
        .zip(&built.unit_in_component)
        .filter(|(_, &c)| c)
        .map(|(u, _)| u.segment_id)
        .collect();
    for chunk in members.chunks(500) {
        let sql = format!(
            "UPDATE segments SET in_graph = 1 WHERE id IN ({})",
            vec!["?"; chunk.len()].join(", ")
        );
        let mut q = sqlx::query(&sql);
        for id in chunk {
            q = q.bind(id);
        }
        q.execute(&mut **tx).await?;
    }
    for chunk in built.windows.chunks(100) {
        let mut sql = String::from(
            "INSERT INTO windows (library_id, units_json, beats, style, duration_s, features, \
             prefix_features, in_graph) VALUES ",
        );
        sql.push_str(&vec!["(?, ?, ?, ?, ?, ?, ?, ?)"; chunk.len()].join(", "));
        let mut q = sqlx::query(&sql);
        for w in chunk {
            let ids: Vec<i64> = w.units.iter().map(|&u| units[u].segment_id).collect();
            q = q
                .bind(library_id)
                .bind(serde_json::to_string(&ids).expect("ids serialise"))
                .bind(w.beats as i64)
                .bind(&w.style)
                .bind(w.duration_s)
                .bind(f64s_to_blob(&w.features))
                .bind(prefix_blob(&w.prefix_features, w.features.len()))
                .bind(w.in_graph as i64);
        }
        q.execute(&mut **tx).await?;
    }
    let in_graph = built.windows.iter().filter(|w| w.in_graph).count();
    let stats = serde_json::json!({ "params": params, "units": units.len(),
        "unit_edges": built.unit_edges.len(), "windows": built.windows.len(),
        "graph_nodes": in_graph });
    sqlx::query(
        "UPDATE libraries SET version = version + 1, graph_json = ?, graph_format = ?, \
         updated_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') WHERE id = ?",
    )
    .bind(stats.to_string())
    .bind(GRAPH_FORMAT)
    .bind(library_id)
    .execute(&mut **tx)
    .await?;
    Ok(())
}

pub async fn totals(
    conn: &mut sqlx::SqliteConnection,
    library_id: i64,
) -> Result<super::ingest::LibraryTotals, StoreError> {
    let row = sqlx::query(
        "SELECT (SELECT COUNT(*) FROM clips WHERE library_id = ?1), \
                (SELECT COUNT(*) FROM segments WHERE library_id = ?1), \
                (SELECT COUNT(*) FROM edges WHERE library_id = ?1), \
                (SELECT COUNT(*) FROM windows WHERE library_id = ?1 AND in_graph = 1), \
                (SELECT version FROM libraries WHERE id = ?1)",
    )
    .bind(library_id)
    .fetch_one(&mut *conn)
    .await?;
    let per_style = sqlx::query(
        "SELECT COALESCE(style, 'mixed'), COUNT(*) FROM windows \
         WHERE library_id = ? AND in_graph = 1 GROUP BY 1 ORDER BY 1",
    )
    .bind(library_id)
    .fetch_all(&mut *conn)
    .await?
    .into_iter()
    .map(|r| (r.get::<String, _>(0), r.get::<i64, _>(1)))
    .collect();
    Ok(super::ingest::LibraryTotals {
        clips: row.get(0),
        units: row.get(1),
        edges: row.get(2),
        graph_nodes: row.get(3),
        nodes_per_style: per_style,
        version: row.get::<Option<i64>, _>(4).unwrap_or(0),
    })
}

pub async fn library_id(pool: &SqlitePool, name: &str) -> Result<Option<i64>, StoreError> {
    Ok(
        sqlx::query_scalar("SELECT id FROM libraries WHERE name = ?")
            .bind(name)
            .fetch_optional(pool)
            .await?,
    )
}

/// Totals of a library by name.
pub async fn library_totals(
    pool: &SqlitePool,
    name: &str,
) -> Result<super::ingest::LibraryTotals, StoreError> {
    let id = library_id(pool, name)
        .await?
        .ok_or_else(|| StoreError::NoSuchLibrary(name.into()))?;
    let mut conn = pool.acquire().await?;
    totals(&mut conn, id).await
}

/// The unit edges of the library, grouped by source unit.
async fn unit_edges_of(
    conn: &mut sqlx::SqliteConnection,
    library_id: i64,
    unit_of: &HashMap<i64, usize>,
    units: usize,
) -> Result<Vec<Vec<graph::Edge>>, StoreError> {
    let rows = sqlx::query(
        "SELECT from_segment, to_segment, kind, cost, theta, dx, dz FROM edges \
         WHERE library_id = ? ORDER BY from_segment, to_segment",
    )
    .bind(library_id)
    .fetch_all(&mut *conn)
    .await?;
    let mut edges = vec![Vec::new(); units];
    for r in rows {
        let (Some(&a), Some(&b)) = (
            unit_of.get(&r.get::<i64, _>(0)),
            unit_of.get(&r.get::<i64, _>(1)),
        ) else {
            return Err(corrupt("an edge joins units that do not exist"));
        };
        edges[a].push(graph::Edge {
            to: b,
            natural: r.get::<&str, _>(2) == "natural",
            cost: r.get(3),
            theta: r.get(4),
            dx: r.get(5),
            dz: r.get(6),
        });
    }
    Ok(edges)
}

/// A window's prefix features in one blob: each prefix's `dims` values in turn, NaN for
/// a prefix too short to measure (empty in memory).
fn prefix_blob(prefixes: &[Vec<f64>], dims: usize) -> Vec<u8> {
    let flat: Vec<f64> = prefixes
        .iter()
        .flat_map(|p| {
            if p.len() == dims {
                p.clone()
            } else {
                vec![f64::NAN; dims]
            }
        })
        .collect();
    f64s_to_blob(&flat)
}

/// The prefixes of a window of `units` units back from [`prefix_blob`]'s values; None
/// when their count does not fit.
fn prefixes_of(flat: &[f64], dims: usize, units: usize) -> Option<Vec<Vec<f64>>> {
    if dims == 0 || flat.len() != dims * units.saturating_sub(1) {
        return None;
    }
    Some(
        flat.chunks(dims)
            .map(|c| {
                if c.iter().all(|v| v.is_finite()) {
                    c.to_vec()
                } else {
                    Vec::new()
                }
            })
            .collect(),
    )
}

/// The windows in the graph, in id order.
async fn windows_of(
    conn: &mut sqlx::SqliteConnection,
    library_id: i64,
    unit_of: &HashMap<i64, usize>,
) -> Result<Vec<Node>, StoreError> {
    let rows = sqlx::query(
        "SELECT id, units_json, beats, style, duration_s, features, prefix_features FROM windows \
         WHERE library_id = ? AND in_graph = 1 ORDER BY id",
    )
    .bind(library_id)
    .fetch_all(&mut *conn)
    .await?;
    rows.into_iter()
        .map(|r| {
            let id: i64 = r.get(0);
            let ids: Vec<i64> = serde_json::from_str(r.get::<&str, _>(1))
                .map_err(|e| corrupt(format!("units of window {id}: {e}")))?;
            let units = ids
                .iter()
                .map(|s| unit_of.get(s).copied())
                .collect::<Option<Vec<usize>>>()
                .filter(|u| !u.is_empty())
                .ok_or_else(|| corrupt(format!("window {id} names a missing unit")))?;
            let features = blob_to_f64s(r.get::<&[u8], _>(5))
                .ok_or_else(|| corrupt(format!("features of window {id}")))?;
            let prefix_features = blob_to_f64s(r.get::<&[u8], _>(6))
                .and_then(|flat| prefixes_of(&flat, features.len(), units.len()))
                .ok_or_else(|| corrupt(format!("prefix features of window {id}")))?;
            Ok(Node {
                window_id: id,
                units,
                beats: r.get::<i64, _>(2) as usize,
                style: r.get(3),
                duration_s: r.get(4),
                features,
                prefix_features,
            })
        })
        .collect()
}

/// Load a library (skeleton, clips, graph) for generation.
pub async fn load_library(pool: &SqlitePool, name: &str) -> Result<Library, StoreError> {
    let mut conn = pool.acquire().await?;
    let row =
        sqlx::query("SELECT id, version, height_m, graph_format FROM libraries WHERE name = ?")
            .bind(name)
            .fetch_optional(&mut *conn)
            .await?
            .ok_or_else(|| StoreError::NoSuchLibrary(name.into()))?;
    let (id, version): (i64, i64) = (row.get(0), row.get(1));
    let height_m: Option<f64> = row.get(2);
    if row.get::<i64, _>(3) != GRAPH_FORMAT {
        return Err(corrupt(format!(
            "library `{name}` is stored in an older graph layout; reopen the database to upgrade it"
        )));
    }
    let clips = clips_of(&mut conn, id).await?;
    if clips.is_empty() {
        return Err(StoreError::EmptyLibrary(name.into()));
    }
    let (skeleton, unit_m) = skeleton_of(&mut conn, id).await?;
    let clip_index: HashMap<i64, usize> =
        clips.iter().enumerate().map(|(i, c)| (c.id, i)).collect();
    let units = units_of(&mut conn, id, &clip_index).await?;
    let unit_of: HashMap<i64, usize> = units
        .iter()
        .enumerate()
        .map(|(i, u)| (u.segment_id, i))
        .collect();
    let unit_edges = unit_edges_of(&mut conn, id, &unit_of, units.len()).await?;
    let nodes = windows_of(&mut conn, id, &unit_of).await?;
    for n in &nodes {
        for w in n.units.windows(2) {
            if !unit_edges[w[0]].iter().any(|e| e.to == w[1]) {
                return Err(corrupt(format!(
                    "window {} joins units without an edge",
                    n.window_id
                )));
            }
        }
    }
    let edges = MotionGraph::derive_edges(units.len(), &unit_edges, &nodes);
    let unit_fps: Vec<f64> = units.iter().map(|u| clips[u.clip].fps).collect();
    if edges.iter().any(Vec::is_empty) {
        return Err(corrupt("a graph node has no out-edge"));
    }
    drop(conn);
    let music_names = crate::music::correlate_names();
    let motion_names = crate::motion::feature_names();
    let model = super::correlation::load_or_default(
        pool,
        crate::matching::default_model::DEFAULT_MODEL_NAME,
        &music_names,
        &motion_names,
    )
    .await?;
    Ok(Library {
        model,
        id,
        name: name.to_string(),
        version,
        skeleton,
        unit_m,
        height_m: height_m.unwrap_or(0.0),
        clips,
        graph: MotionGraph {
            unit_fps,
            units,
            unit_edges,
            nodes,
            edges,
        },
    })
}

/// One clip's metadata, for listings.
#[derive(Debug, Clone, Serialize)]
pub struct ClipInfo {
    pub id: i64,
    pub name: String,
    pub style: Option<String>,
    pub description: Option<String>,
    pub fps: f64,
    pub frame_count: i64,
    pub duration_s: f64,
    pub tempo_bpm: f64,
    /// 4-beat units of the clip (in the graph or not).
    pub units: i64,
    /// Frame ranges repaired at ingest (one-frame pose jumps).
    pub repairs: serde_json::Value,
    pub content_hash: String,
    pub created_at: String,
}

pub async fn list_clips(pool: &SqlitePool, library: &str) -> Result<Vec<ClipInfo>, StoreError> {
    let rows = sqlx::query(
        "SELECT c.id, c.name, c.style, c.description, c.fps, c.frame_count, c.tempo_bpm, \
                (SELECT COUNT(*) FROM segments s WHERE s.clip_id = c.id), c.content_hash, c.created_at, \
                c.repairs_json \
         FROM clips c JOIN libraries l ON l.id = c.library_id WHERE l.name = ? ORDER BY c.id",
    )
    .bind(library)
    .fetch_all(pool)
    .await?;
    Ok(rows
        .into_iter()
        .map(|r| {
            let fps: f64 = r.get(4);
            let frame_count: i64 = r.get(5);
            ClipInfo {
                id: r.get(0),
                name: r.get(1),
                style: r.get(2),
                description: r.get(3),
                fps,
                frame_count,
                duration_s: if fps > 0.0 {
                    frame_count as f64 / fps
                } else {
                    0.0
                },
                tempo_bpm: r.get(6),
                units: r.get(7),
                repairs: serde_json::from_str(r.get::<&str, _>(10))
                    .unwrap_or(serde_json::Value::Null),
                content_hash: r.get(8),
                created_at: r.get(9),
            }
        })
        .collect())
}

/// Remove a clip and rebuild the graph. `Ok(false)` when there is no such clip.
pub async fn delete_clip(
    pool: &SqlitePool,
    library: &str,
    clip_id: i64,
    params: &GraphParams,
) -> Result<bool, StoreError> {
    let Some(lib) = library_id(pool, library).await? else {
        return Ok(false);
    };
    let mut tx = pool.begin().await?;
    let gone = sqlx::query("DELETE FROM clips WHERE id = ? AND library_id = ?")
        .bind(clip_id)
        .bind(lib)
        .execute(&mut *tx)
        .await?
        .rows_affected();
    if gone == 0 {
        return Ok(false);
    }
    rebuild_graph(&mut tx, lib, params).await?;
    tx.commit().await?;
    Ok(true)
}

/// Windows in the graph per style (`"mixed"` for windows across styles).
pub fn nodes_per_style(graph: &MotionGraph) -> BTreeMap<String, usize> {
    graph.nodes_per_style(0..graph.nodes.len())
}

#[cfg(test)]
mod tests {
    use super::{prefix_blob, prefixes_of};
    use crate::store::blob::blob_to_f64s;

    #[test]
    fn prefix_features_survive_the_database_and_a_bad_count_is_refused() {
        let prefixes = vec![vec![1.0, 2.0], Vec::new(), vec![5.0, 6.0]];
        let flat = blob_to_f64s(&prefix_blob(&prefixes, 2)).unwrap();
        assert_eq!(prefixes_of(&flat, 2, 4), Some(prefixes));
        assert_eq!(prefixes_of(&flat, 2, 3), None);
        assert_eq!(prefixes_of(&[], 2, 1), Some(Vec::new()));
        assert_eq!(prefixes_of(&[], 0, 1), None);
    }
}
