//! The `rigs` table: characters a dance can be put on.

use serde::Serialize;
use sha2::{Digest, Sha256};
use sqlx::{Row, SqlitePool};

use super::StoreError;
use crate::rig::Rig;

/// A stored rig as `GET /rigs` lists it.
#[derive(Debug, Clone, Serialize)]
pub struct RigInfo {
    pub id: i64,
    #[serde(flatten)]
    pub summary: serde_json::Value,
    pub created_at: String,
}

/// Stores `rig`, parsed from `upload`; returns its id.
pub async fn insert(pool: &SqlitePool, rig: &Rig, upload: &[u8]) -> Result<i64, StoreError> {
    let json = serde_json::to_string(rig).map_err(|e| StoreError::Corrupt(e.to_string()))?;
    let hash = hex::encode(Sha256::digest(upload));
    let id = sqlx::query_scalar(
        "INSERT INTO rigs (name, format, joint_count, content_hash, rig_json) \
         VALUES (?, ?, ?, ?, ?) RETURNING id",
    )
    .bind(&rig.name)
    .bind(&rig.source_format)
    .bind(rig.skeleton.joints.len() as i64)
    .bind(hash)
    .bind(json)
    .fetch_one(pool)
    .await?;
    Ok(id)
}

fn parse(id: i64, json: &str) -> Result<Rig, StoreError> {
    let mut rig: Rig =
        serde_json::from_str(json).map_err(|e| StoreError::Corrupt(format!("rig {id}: {e}")))?;
    rig.id = Some(id);
    Ok(rig)
}

pub async fn get(pool: &SqlitePool, id: i64) -> Result<Option<Rig>, StoreError> {
    let json: Option<String> = sqlx::query_scalar("SELECT rig_json FROM rigs WHERE id = ?")
        .bind(id)
        .fetch_optional(pool)
        .await?;
    json.map(|j| parse(id, &j)).transpose()
}

/// Every rig, oldest first.
pub async fn list(pool: &SqlitePool) -> Result<Vec<RigInfo>, StoreError> {
    let rows = sqlx::query("SELECT id, rig_json, created_at FROM rigs ORDER BY id")
        .fetch_all(pool)
        .await?;
    rows.iter()
        .map(|r| {
            let id: i64 = r.get("id");
            let rig = parse(id, r.get("rig_json"))?;
            Ok(RigInfo {
                id,
                summary: rig.summary(),
                created_at: r.get("created_at"),
            })
        })
        .collect()
}
