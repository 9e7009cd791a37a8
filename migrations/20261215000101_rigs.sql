-- Characters a dance can be put on (`POST /rigs`): the parsed skeleton with its joint
-- roles, rest pose and unit (JSON of rig::Rig), and a hash of the uploaded file.
CREATE TABLE rigs (
    id           INTEGER PRIMARY KEY AUTOINCREMENT,  -- ids never come back after a delete
    name         TEXT    NOT NULL,
    format       TEXT    NOT NULL CHECK (format IN ('bvh', 'gltf')),
    joint_count  INTEGER NOT NULL,
    content_hash TEXT    NOT NULL,                   -- sha256 of the uploaded bytes
    rig_json     TEXT    NOT NULL,
    created_at   TEXT    NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);
