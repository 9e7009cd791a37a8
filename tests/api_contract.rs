//! Real responses checked against openapi.yaml: every operation is exercised, and
//! each answer's status, content type and JSON body must be the ones documented.

mod common;

use std::collections::BTreeSet;
use std::time::Duration;

use common::*;
use serde_json::Value;

fn spec() -> Value {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/openapi.yaml")).unwrap();
    let yaml: serde_yaml::Value = serde_yaml::from_str(&text).expect("openapi.yaml parses");
    serde_json::to_value(yaml).unwrap()
}

fn resolve<'a>(spec: &'a Value, v: &'a Value) -> &'a Value {
    match v.get("$ref").and_then(Value::as_str) {
        Some(r) => {
            let mut cur = spec;
            for part in r.trim_start_matches("#/").split('/') {
                cur = &cur[part];
            }
            assert!(!cur.is_null(), "dangling $ref {r}");
            resolve(spec, cur)
        }
        None => v,
    }
}

/// The JSON Schema subset the spec uses.
fn validate(spec: &Value, schema: &Value, v: &Value, at: &str) -> Result<(), String> {
    let schema = resolve(spec, schema);
    if let Some(t) = schema.get("type") {
        let types: Vec<&str> = match t {
            Value::String(s) => vec![s.as_str()],
            Value::Array(a) => a.iter().filter_map(Value::as_str).collect(),
            _ => vec![],
        };
        let ok = types.iter().any(|t| match *t {
            "object" => v.is_object(),
            "array" => v.is_array(),
            "string" => v.is_string(),
            "integer" => v.is_i64() || v.is_u64(),
            "number" => v.is_number(),
            "boolean" => v.is_boolean(),
            "null" => v.is_null(),
            _ => false,
        });
        if !ok {
            return Err(format!("{at}: {v} is not {types:?}"));
        }
    }
    if let Some(e) = schema.get("enum").and_then(Value::as_array) {
        if !e.contains(v) {
            return Err(format!("{at}: {v} not in {e:?}"));
        }
    }
    if let Some(c) = schema.get("const") {
        if c != v {
            return Err(format!("{at}: {v} != {c}"));
        }
    }
    if let (Some(min), Some(x)) = (schema.get("minimum").and_then(Value::as_f64), v.as_f64()) {
        if x < min {
            return Err(format!("{at}: {x} < {min}"));
        }
    }
    if let (Some(max), Some(x)) = (schema.get("maximum").and_then(Value::as_f64), v.as_f64()) {
        if x > max {
            return Err(format!("{at}: {x} > {max}"));
        }
    }
    if let Some(obj) = v.as_object() {
        for r in schema
            .get("required")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            let r = r.as_str().unwrap();
            if !obj.contains_key(r) {
                return Err(format!("{at}: missing `{r}` in {v}"));
            }
        }
        if let Some(props) = schema.get("properties").and_then(Value::as_object) {
            for (k, sub) in props {
                if let Some(x) = obj.get(k) {
                    validate(spec, sub, x, &format!("{at}.{k}"))?;
                }
            }
        }
    }
    if let (Some(items), Some(arr)) = (schema.get("items"), v.as_array()) {
        for (i, x) in arr.iter().enumerate() {
            validate(spec, items, x, &format!("{at}[{i}]"))?;
        }
    }
    Ok(())
}

fn template_matches(template: &str, path: &str) -> bool {
    let (t, p): (Vec<_>, Vec<_>) = (template.split('/').collect(), path.split('/').collect());
    t.len() == p.len() && t.iter().zip(&p).all(|(a, b)| a.starts_with('{') || a == b)
}

struct Checker {
    spec: Value,
    covered: BTreeSet<(String, String)>,
}

impl Checker {
    async fn check(&mut self, method: &str, resp: reqwest::Response) -> (u16, String) {
        let status = resp.status().as_u16();
        let path = resp.url().path().to_string();
        let ct = resp
            .headers()
            .get("content-type")
            .and_then(|v| v.to_str().ok())
            .unwrap_or("")
            .to_string();
        let media = ct.split(';').next().unwrap().trim().to_string();
        let body = resp.text().await.unwrap();
        let paths = self.spec["paths"].as_object().unwrap();
        let (template, item) = paths
            .iter()
            .find(|(t, _)| template_matches(t, &path))
            .unwrap_or_else(|| panic!("{path} is not in openapi.yaml"));
        let op = &item[method];
        assert!(op.is_object(), "{method} {template} is not in openapi.yaml");
        self.covered.insert((method.to_string(), template.clone()));
        let documented = resolve(&self.spec, &op["responses"][status.to_string()]);
        assert!(
            documented.is_object(),
            "{method} {path} answered {status}, not documented: {body}"
        );
        if let Some(content) = documented.get("content").and_then(Value::as_object) {
            let wildcard = format!("{}/*", media.split('/').next().unwrap_or(""));
            let schema = content
                .get(&media)
                .or_else(|| content.get(&wildcard))
                .unwrap_or_else(|| panic!("{method} {path} {status}: `{media}` not documented"));
            if media.ends_with("json") {
                let v: Value = serde_json::from_str(&body).expect("JSON body");
                if let Some(s) = schema.get("schema") {
                    validate(&self.spec, s, &v, &format!("{method} {path} {status}")).unwrap();
                }
            }
        }
        (status, body)
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn responses_match_the_openapi_document() {
    let spec = spec();
    assert_eq!(spec["openapi"].as_str().unwrap(), "3.1.0");
    let mut c = Checker {
        spec,
        covered: BTreeSet::new(),
    };
    let dir = tempfile::tempdir().unwrap();
    let srv = spawn_engine(
        config(&dir.path().join("db.sqlite"), 1, 1),
        StepEngine::new(4, Duration::from_millis(20)),
    )
    .await;
    let cl = srv.client.clone();
    let u = |p: &str| srv.url(p);

    let (s, body) = c
        .check(
            "post",
            srv.post_music(music_fixture(), &[("seed", "4")]).await,
        )
        .await;
    assert_eq!(s, 202);
    let id = serde_json::from_str::<Value>(&body).unwrap()["job_id"]
        .as_str()
        .unwrap()
        .to_string();
    c.check(
        "get",
        cl.get(u(&format!("/jobs/{id}/result")))
            .send()
            .await
            .unwrap(),
    )
    .await;
    srv.wait_finished(&id, Duration::from_secs(20)).await;
    assert_eq!(
        c.check(
            "get",
            cl.get(u(&format!("/jobs/{id}"))).send().await.unwrap()
        )
        .await
        .0,
        200
    );
    assert_eq!(
        c.check("get", cl.get(u("/jobs?limit=5")).send().await.unwrap())
            .await
            .0,
        200
    );
    assert_eq!(
        c.check(
            "get",
            cl.get(u(&format!("/jobs/{id}/result")))
                .send()
                .await
                .unwrap()
        )
        .await
        .0,
        200
    );
    assert_eq!(
        c.check(
            "get",
            cl.get(u(&format!("/jobs/{id}/result?format=json")))
                .send()
                .await
                .unwrap()
        )
        .await
        .0,
        200
    );
    let png = cl
        .get(u(&format!("/jobs/{id}/result")))
        .header("accept", "image/png")
        .send()
        .await
        .unwrap();
    assert_eq!(c.check("get", png).await.0, 406);
    assert_eq!(
        c.check(
            "get",
            cl.get(u(&format!("/jobs/{id}/report")))
                .send()
                .await
                .unwrap()
        )
        .await
        .0,
        200
    );
    assert_eq!(
        c.check(
            "delete",
            cl.delete(u(&format!("/jobs/{id}"))).send().await.unwrap()
        )
        .await
        .0,
        409
    );
    assert_eq!(
        c.check("get", cl.get(u("/jobs/unknown")).send().await.unwrap())
            .await
            .0,
        404
    );
    assert_eq!(
        c.check("post", srv.post_music(vec![], &[]).await).await.0,
        400
    );
    let wrong = cl
        .post(u("/generate"))
        .header("content-type", "text/csv")
        .body("a,b")
        .send()
        .await
        .unwrap();
    assert_eq!(c.check("post", wrong).await.0, 415);
    let not_audio = cl
        .post(u("/generate"))
        .header("content-type", "audio/wav")
        .body("hello")
        .send()
        .await
        .unwrap();
    assert_eq!(c.check("post", not_audio).await.0, 422);
    assert_eq!(
        c.check("get", cl.get(u("/healthz")).send().await.unwrap())
            .await
            .0,
        200
    );
    assert_eq!(
        c.check("get", cl.get(u("/readyz")).send().await.unwrap())
            .await
            .0,
        200
    );
    assert_eq!(
        c.check("get", cl.get(u("/metrics")).send().await.unwrap())
            .await
            .0,
        200
    );
    let (s, yaml) = c
        .check("get", cl.get(u("/openapi.yaml")).send().await.unwrap())
        .await;
    assert_eq!(s, 200);
    assert!(yaml.starts_with("openapi: 3.1.0"));
    assert_eq!(
        c.check("get", cl.get(u("/graph")).send().await.unwrap())
            .await
            .0,
        200
    );
    c.check("get", cl.get(u("/motions")).send().await.unwrap())
        .await;
    let post = cl
        .post(u("/motions?name=a"))
        .header("content-type", "text/plain")
        .body("HIERARCHY")
        .send()
        .await
        .unwrap();
    assert_eq!(c.check("post", post).await.0, 401);
    assert_eq!(
        c.check("delete", cl.delete(u("/motions/3")).send().await.unwrap())
            .await
            .0,
        401
    );
    assert_eq!(
        c.check("get", cl.get(u("/rigs")).send().await.unwrap())
            .await
            .0,
        200
    );
    let rig = cl
        .post(u("/rigs?name=a"))
        .header("content-type", "text/plain")
        .body("HIERARCHY")
        .send()
        .await
        .unwrap();
    assert_eq!(c.check("post", rig).await.0, 401);

    // The viewer: the page, an asset, the job's audio (whole, one range, a
    // range past the end), a library clip's BVH.
    for (path, range, want) in [
        ("/".to_string(), None, 200),
        ("/assets/main.js".to_string(), None, 200),
        ("/assets/none.js".to_string(), None, 404),
        (format!("/jobs/{id}/audio"), None, 200),
        (format!("/jobs/{id}/audio"), Some("bytes=0-99"), 206),
        (format!("/jobs/{id}/audio"), Some("bytes=99999999-"), 416),
        ("/jobs/unknown/audio".to_string(), None, 404),
        ("/motions/1/bvh".to_string(), None, 404),
    ] {
        let mut req = cl.get(u(&path));
        if let Some(r) = range {
            req = req.header("range", r);
        }
        assert_eq!(
            c.check("get", req.send().await.unwrap()).await.0,
            want,
            "{path} {range:?}"
        );
    }

    // Queue of one, one slow job running: fill the queue and overflow it.
    let cancel_me = srv.submit(music_fixture(), &[]).await;
    srv.wait_state(&cancel_me, "running", Duration::from_secs(20))
        .await;
    srv.submit(music_fixture(), &[]).await;
    assert_eq!(
        c.check("post", srv.post_music(music_fixture(), &[]).await)
            .await
            .0,
        503
    );
    assert_eq!(
        c.check(
            "delete",
            cl.delete(u(&format!("/jobs/{cancel_me}")))
                .send()
                .await
                .unwrap()
        )
        .await
        .0,
        200
    );

    // Every operation of the document was exercised.
    let mut all = BTreeSet::new();
    for (path, item) in c.spec["paths"].as_object().unwrap() {
        for m in ["get", "post", "delete", "put", "patch"] {
            if item.get(m).is_some() {
                all.insert((m.to_string(), path.clone()));
            }
        }
    }
    let missing: Vec<_> = all.difference(&c.covered).collect();
    assert!(missing.is_empty(), "not exercised: {missing:?}");
    srv.stop().await;
}
