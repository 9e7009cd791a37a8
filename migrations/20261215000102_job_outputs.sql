-- The rendered files of a finished job, one row per output format (bvh, json,
-- bvh-json, glb): binary formats need a BLOB, and the job row stays small.
CREATE TABLE job_outputs (
    job_id TEXT NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
    format TEXT NOT NULL,
    body   BLOB NOT NULL,
    PRIMARY KEY (job_id, format)
);
