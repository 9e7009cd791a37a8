//! `POST /rigs`, `GET /rigs` and a dance on a stored rig, over real HTTP with the real
//! pipeline: BVH rigs by multipart and raw body, presets and explicit mappings, refused
//! uploads that store nothing, unknown rigs, and every output format of the result.

mod common;

use std::time::Duration;

use common::*;
use serde_json::{json, Value};

fn rig_bytes(name: &str) -> Vec<u8> {
    std::fs::read(fixture("rigs").join(name)).unwrap()
}

/// The role → joint mapping of the Bandai rig (no preset names its joints).
fn bandai_mapping() -> String {
    String::from_utf8(rig_bytes("bandai_22_joints.mapping.json")).unwrap()
}

async fn list(srv: &TestServer) -> Vec<Value> {
    let body = srv.get_json("/rigs").await;
    body["rigs"].as_array().unwrap().clone()
}

async fn upload_raw(srv: &TestServer, query: &str, body: Vec<u8>) -> reqwest::Response {
    srv.client
        .post(srv.url(&format!("/rigs?{query}")))
        .bearer_auth(ADMIN_TOKEN)
        .header("content-type", "text/plain")
        .body(body)
        .send()
        .await
        .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn rigs_are_stored_listed_and_danced_on() {
    let dir = tempfile::tempdir().unwrap();
    let srv = spawn_real(config(&seeded_database(dir.path()), 1, 4)).await;
    assert!(list(&srv).await.is_empty());

    // Admin only.
    let anon = srv
        .client
        .post(srv.url("/rigs?name=x"))
        .header("content-type", "text/plain")
        .body(rig_bytes("daz_salsa_43_joints.bvh"))
        .send()
        .await
        .unwrap();
    assert_problem(anon, 401, "unauthorized").await;

    // Multipart, named by its file, preset detected.
    let form = reqwest::multipart::Form::new().part(
        "file",
        reqwest::multipart::Part::bytes(rig_bytes("daz_salsa_43_joints.bvh"))
            .file_name("daz_salsa_43_joints.bvh"),
    );
    let resp = srv
        .client
        .post(srv.url("/rigs"))
        .bearer_auth(ADMIN_TOKEN)
        .multipart(form)
        .send()
        .await
        .unwrap();
    assert_eq!(resp.status(), 201);
    let daz: Value = resp.json().await.unwrap();
    assert_eq!(daz["name"], "daz_salsa_43_joints");
    assert_eq!(daz["preset"], "daz");
    assert_eq!(daz["joints"], 43);
    assert_eq!(daz["roles"]["left_hip"], "lThigh");
    assert_eq!(daz["roles"]["spine3"], "chest");

    // A skeleton no preset fits is refused, and nothing is stored.
    let resp = upload_raw(&srv, "name=bandai", rig_bytes("bandai_22_joints.bvh")).await;
    let problem = assert_problem(resp, 422, "invalid_rig").await;
    assert!(
        problem["detail"].as_str().unwrap().contains("pelvis"),
        "{problem}"
    );
    assert_eq!(list(&srv).await.len(), 1);
    // With an explicit mapping it is taken.
    let query = format!("name=bandai&mapping={}", urlencode(&bandai_mapping()));
    let resp = upload_raw(&srv, &query, rig_bytes("bandai_22_joints.bvh")).await;
    assert_eq!(resp.status(), 201);
    let bandai: Value = resp.json().await.unwrap();
    assert_eq!(bandai["preset"], Value::Null);
    assert_eq!(bandai["unit_m"], 0.01);
    assert!(bandai["id"].as_i64().unwrap() > daz["id"].as_i64().unwrap());

    // Bad uploads and options.
    assert_problem(
        upload_raw(&srv, "name=x", b"not a rig".to_vec()).await,
        422,
        "invalid_rig",
    )
    .await;
    assert_problem(
        upload_raw(&srv, "name=x", vec![]).await,
        400,
        "empty_upload",
    )
    .await;
    let bad_preset = upload_raw(
        &srv,
        "name=x&preset=maya",
        rig_bytes("daz_salsa_43_joints.bvh"),
    );
    assert_problem(bad_preset.await, 400, "invalid_option").await;
    let bad_field = upload_raw(&srv, "name=x&scale=2", rig_bytes("daz_salsa_43_joints.bvh"));
    assert_problem(bad_field.await, 400, "unknown_option").await;
    let listed = list(&srv).await;
    assert_eq!(listed.len(), 2);
    assert_eq!(listed[0]["id"], daz["id"]);
    assert_eq!(listed[1]["name"], "bandai");

    // Generating on an unknown rig is refused before a job exists.
    for id in ["999", "abc"] {
        let resp = srv.post_music(music_fixture(), &[("rig", id)]).await;
        assert_problem(resp, 404, "unknown_rig").await;
    }

    // A dance on the DAZ rig, glTF by default.
    let rig_id = daz["id"].to_string();
    let job = srv
        .submit(music_fixture(), &[("rig", &rig_id), ("format", "glb")])
        .await;
    let status = srv.wait_finished(&job, Duration::from_secs(120)).await;
    assert_eq!(status["state"], "succeeded", "{status}");
    assert_eq!(
        status["options"]["rig"],
        json!({ "id": daz["id"], "name": "daz_salsa_43_joints" }),
        "the status names the rig without its skeleton"
    );
    let get = |q: &str| {
        srv.client
            .get(srv.url(&format!("/jobs/{job}/result{q}")))
            .send()
    };
    let glb = get("").await.unwrap();
    assert_eq!(glb.status(), 200);
    assert_eq!(glb.headers()["content-type"], "model/gltf-binary");
    assert_eq!(
        glb.headers()["content-disposition"],
        format!("attachment; filename=\"dance-{job}.glb\"").as_str()
    );
    let bytes = glb.bytes().await.unwrap();
    assert_eq!(&bytes[..4], b"glTF");
    let doc = gltf::Gltf::from_slice(&bytes).unwrap();
    assert_eq!(doc.skins().next().unwrap().joints().count(), 43);

    let bvh = get("?format=bvh").await.unwrap().bytes().await.unwrap();
    let clip = dancegraph::motion::parse_bvh(&bvh).unwrap();
    assert_eq!(clip.skeleton.joints[0].name, "hip");
    assert_eq!(clip.skeleton.joints.len(), 43);
    let v2: Value = get("?format=json").await.unwrap().json().await.unwrap();
    assert_eq!(v2["schema_version"], 2);
    assert_eq!(v2["skeleton"]["joints"].as_array().unwrap().len(), 43);
    assert_eq!(v2["frames"].as_array().unwrap().len(), clip.frame_count());
    let v1: Value = get("?format=bvh-json").await.unwrap().json().await.unwrap();
    assert_eq!(v1["skeleton"]["joints"][0]["name"], "hip");
    let by_accept = srv
        .client
        .get(srv.url(&format!("/jobs/{job}/result")))
        .header("accept", "application/json")
        .send()
        .await
        .unwrap();
    let v: Value = by_accept.json().await.unwrap();
    assert_eq!(v["schema_version"], 2);
    assert_problem(get("?format=fbx").await.unwrap(), 400, "invalid_option").await;
    let report = srv.get_json(&format!("/jobs/{job}/report")).await;
    assert_eq!(report["rig"]["rig"], "daz_salsa_43_joints");
    assert!(
        report["timings_ms"]["output_glb"].as_f64().is_some(),
        "{report}"
    );
    srv.stop().await;
}

fn urlencode(s: &str) -> String {
    s.bytes()
        .map(|b| match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'_' | b'.' => (b as char).to_string(),
            _ => format!("%{b:02X}"),
        })
        .collect()
}
