-- Uploads and results move out of the jobs row. In SQLite a row's columns after a
-- large value are reached through that value's overflow pages, and an UPDATE
-- rewrites the whole row: with the upload and results inline, every status read
-- and every progress write paid for megabytes. The jobs row keeps only small
-- columns; results are stored in chunks so they can be streamed.

CREATE TABLE job_inputs (
    job_id       TEXT PRIMARY KEY REFERENCES jobs(id) ON DELETE CASCADE,
    content_type TEXT,
    bytes        BLOB NOT NULL
);

-- One row per rendered output of a succeeded job: an output format (bvh, json, ...)
-- or the match report ('report').
CREATE TABLE job_outputs (
    job_id     TEXT    NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
    name       TEXT    NOT NULL,
    media_type TEXT    NOT NULL,
    size       INTEGER NOT NULL,
    chunks     INTEGER NOT NULL,
    PRIMARY KEY (job_id, name)
) WITHOUT ROWID;

CREATE TABLE job_output_chunks (
    job_id TEXT    NOT NULL,
    name   TEXT    NOT NULL,
    seq    INTEGER NOT NULL,
    bytes  BLOB    NOT NULL,
    PRIMARY KEY (job_id, name, seq),
    FOREIGN KEY (job_id, name) REFERENCES job_outputs(job_id, name) ON DELETE CASCADE
);

INSERT INTO job_inputs (job_id, content_type, bytes)
    SELECT id, input_content_type, input FROM jobs WHERE input IS NOT NULL;

INSERT INTO job_outputs (job_id, name, media_type, size, chunks)
    SELECT id, 'bvh', 'text/plain; charset=utf-8', length(CAST(result_bvh AS BLOB)), 1
    FROM jobs WHERE result_bvh IS NOT NULL;
INSERT INTO job_output_chunks (job_id, name, seq, bytes)
    SELECT id, 'bvh', 0, CAST(result_bvh AS BLOB) FROM jobs WHERE result_bvh IS NOT NULL;
INSERT INTO job_outputs (job_id, name, media_type, size, chunks)
    SELECT id, 'json', 'application/json', length(CAST(result_json AS BLOB)), 1
    FROM jobs WHERE result_json IS NOT NULL;
INSERT INTO job_output_chunks (job_id, name, seq, bytes)
    SELECT id, 'json', 0, CAST(result_json AS BLOB) FROM jobs WHERE result_json IS NOT NULL;
INSERT INTO job_outputs (job_id, name, media_type, size, chunks)
    SELECT id, 'report', 'application/json', length(CAST(report_json AS BLOB)), 1
    FROM jobs WHERE report_json IS NOT NULL;
INSERT INTO job_output_chunks (job_id, name, seq, bytes)
    SELECT id, 'report', 0, CAST(report_json AS BLOB) FROM jobs WHERE report_json IS NOT NULL;

ALTER TABLE jobs DROP COLUMN input;
ALTER TABLE jobs DROP COLUMN input_content_type;
ALTER TABLE jobs DROP COLUMN result_bvh;
ALTER TABLE jobs DROP COLUMN result_json;
ALTER TABLE jobs DROP COLUMN report_json;

-- Claims are leases: a server owns a running job while it renews the lease; an
-- expired lease means its server died, and the job is run again (at most twice in
-- all: `attempts` counts the runs started).
ALTER TABLE jobs ADD COLUMN attempts INTEGER NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN lease_owner TEXT;
ALTER TABLE jobs ADD COLUMN lease_expires_ms INTEGER;
-- sha256 of the options and the upload: an Idempotency-Key replay must match it.
ALTER TABLE jobs ADD COLUMN request_hash TEXT;
-- JSON array of strings: what a client should know about a run that succeeded.
ALTER TABLE jobs ADD COLUMN warnings_json TEXT;
CREATE INDEX jobs_running_lease ON jobs(state, lease_expires_ms);
-- GET /jobs pages newest first (ties by id): read in index order, never sorted.
CREATE INDEX jobs_page ON jobs(created_at DESC, id);
CREATE INDEX jobs_state_page ON jobs(state, created_at DESC, id);

-- A scratch table: a write into it tells whether the database can grow.
CREATE TABLE storage_probe (pad BLOB);
