//! Status reads that bypass the pool (`jobs::reader`) answer exactly what the
//! pool's queries answer, for every filter and page, and step aside where they
//! cannot read (a database without a file).

use dancegraph::jobs::db::{self, JobRow};
use dancegraph::jobs::reader::StatusReader;
use dancegraph::jobs::{JobState, NewJob};

fn job(seed: usize) -> NewJob {
    NewJob {
        options_json: format!(r#"{{"seed":{seed},"format":"bvh"}}"#),
        input: vec![seed as u8; 16],
        input_content_type: Some("audio/wav".into()),
        idempotency_key: None,
    }
}

/// Jobs in every state; several share a creation time, so the id breaks ties.
async fn fill(pool: &sqlx::SqlitePool) -> Vec<String> {
    let mut ids = Vec::new();
    for i in 0..23 {
        let id = format!("{:08x}-job", (i * 7919) % 1000);
        assert!(db::insert(pool, &id, &job(i), "hash", 1000).await.unwrap());
        let (state, code) = match i % 5 {
            0 => ("queued", None),
            1 => ("running", None),
            2 => ("succeeded", None),
            3 => ("failed", Some("no_beats")),
            _ => ("cancelled", None),
        };
        sqlx::query(
            "UPDATE jobs SET state = ?, created_at = ?, error_code = ?, error_message = ?, \
             error_status = ?, warnings_json = ?, progress = ?, attempts = ? WHERE id = ?",
        )
        .bind(state)
        .bind(format!("2026-12-15T06:00:{:02}.000Z", i / 3))
        .bind(code)
        .bind(code.map(|_| "no beats found"))
        .bind(code.map(|_| 422))
        .bind((i % 4 == 0).then_some(r#"["the upload ends early"]"#))
        .bind(i as f64 / 23.0)
        .bind((i % 3) as i64)
        .bind(&id)
        .execute(pool)
        .await
        .unwrap();
        ids.push(id);
    }
    ids
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn direct_reads_answer_what_the_pool_answers() {
    let dir = tempfile::tempdir().unwrap();
    let url = format!("sqlite://{}", dir.path().join("jobs.db").display());
    let pool = dancegraph::store::open(&url).await.unwrap();
    let ids = fill(&pool).await;
    let reader = StatusReader::for_pool(&pool).await;
    assert!(reader.is_direct());

    for id in ids.iter().map(String::as_str).chain(["no-such-job"]) {
        let direct = reader.get(id).expect("a file database is read directly");
        assert_eq!(direct, db::get(&pool, id).await.unwrap(), "{id}");
    }
    let failed = reader.get(&ids[3]).unwrap().unwrap();
    assert_eq!(failed.error_status, Some(422));
    assert_eq!(reader.get(&ids[4]).unwrap().unwrap().warnings.len(), 1);

    let filters = std::iter::once(None).chain(JobState::ALL.into_iter().map(Some));
    for filter in filters {
        for (limit, offset) in [(20, 0), (5, 0), (5, 5), (7, 20), (3, 100)] {
            let direct = reader.list(filter, limit, offset).expect("read directly");
            let pooled = db::list(&pool, filter, limit, offset).await.unwrap();
            assert_eq!(direct, pooled, "{filter:?} limit {limit} offset {offset}");
        }
    }
    // The whole table in one page is in the documented order.
    let (all, total): (Vec<JobRow>, i64) = reader.list(None, 100, 0).unwrap();
    assert_eq!(total, 23);
    let mut sorted = all.clone();
    sorted.sort_by(|a, b| (&b.created_at, &a.id).cmp(&(&a.created_at, &b.id)));
    assert_eq!(all, sorted);
    assert!(all.windows(2).any(|w| w[0].created_at == w[1].created_at));

    // A write is seen by the next read.
    sqlx::query("UPDATE jobs SET state = 'succeeded' WHERE id = ?")
        .bind(&ids[0])
        .execute(&pool)
        .await
        .unwrap();
    assert_eq!(
        reader.get(&ids[0]).unwrap().unwrap().state,
        JobState::Succeeded
    );
}

#[tokio::test]
async fn a_database_without_a_file_is_read_through_the_pool() {
    let pool = dancegraph::store::open("sqlite::memory:").await.unwrap();
    fill(&pool).await;
    let reader = StatusReader::for_pool(&pool).await;
    assert!(!reader.is_direct());
    assert_eq!(reader.get("00000000-job"), None);
    assert_eq!(reader.list(None, 20, 0), None);
}
