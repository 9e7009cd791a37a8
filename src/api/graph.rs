//! `GET /graph`: size and version of the motion graph in service.

use axum::extract::State;
use axum::Json;
use serde_json::{json, Value};

use super::error::ApiError;
use super::AppState;

pub async fn get_graph(State(state): State<AppState>) -> Result<Json<Value>, ApiError> {
    let lib = state
        .library
        .get()
        .map_err(|why| ApiError::new(why.code, why.message))?;
    let natural = lib
        .graph
        .edges
        .iter()
        .flatten()
        .filter(|e| e.natural)
        .count();
    Ok(Json(json!({
        "library": lib.name,
        "version": lib.version,
        "clips": lib.clips.len(),
        "nodes": lib.graph.nodes.len(),
        "edges": lib.graph.edge_count(),
        "natural_edges": natural,
        "transition_edges": lib.graph.edge_count() - natural,
        "nodes_per_style": crate::store::graph::nodes_per_style(&lib.graph),
    })))
}
