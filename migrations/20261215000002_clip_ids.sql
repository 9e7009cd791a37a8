-- Clip ids must never come back after a delete: a client holding an old id must
-- not delete or read a different clip. That is AUTOINCREMENT.
--
-- Rebuilding `clips` would cascade to its segments (migrations run inside a
-- transaction, where foreign keys cannot be turned off), so the declaration is
-- changed in place, by SQLite's documented procedure for schema changes that do
-- not touch the stored rows: edit the table's SQL with writable_schema, then set
-- a new schema version so every connection (this one too) reads it again. The
-- sequence starts at the largest id in use.
CREATE TABLE clip_id_sequence_seed (id INTEGER PRIMARY KEY AUTOINCREMENT);
DROP TABLE clip_id_sequence_seed;
PRAGMA writable_schema = ON;
UPDATE sqlite_schema
   SET sql = replace(sql, 'id             INTEGER PRIMARY KEY,', 'id             INTEGER PRIMARY KEY AUTOINCREMENT,')
 WHERE type = 'table' AND name = 'clips';
PRAGMA writable_schema = OFF;
INSERT INTO sqlite_sequence (name, seq) SELECT 'clips', COALESCE(MAX(id), 0) FROM clips;
PRAGMA schema_version = 2026121502;
