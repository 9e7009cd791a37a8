-- The motion graph in two layers (docs/matching.md): `segments` rows are 4-beat units and
-- `edges` the unit edges; windows of units, the nodes matching compares with 16-beat music
-- segments, get a table of their own. Clips keep their accents and the glitches repaired.

ALTER TABLE clips ADD COLUMN accents_json TEXT NOT NULL DEFAULT '[]';
ALTER TABLE clips ADD COLUMN repairs_json TEXT NOT NULL DEFAULT '[]';
-- Layout of the stored graph; a library stored in an older layout is re-analysed from its
-- clips' frames when the database is opened (store::upgrade_graphs).
ALTER TABLE libraries ADD COLUMN graph_format INTEGER NOT NULL DEFAULT 1;

CREATE TABLE windows (
    id          INTEGER PRIMARY KEY,
    library_id  INTEGER NOT NULL REFERENCES libraries(id) ON DELETE CASCADE,
    -- The units (segments ids) in order, each joined to the next by an edge.
    units_json  TEXT    NOT NULL,
    beats       INTEGER NOT NULL,
    -- The style its clips share, NULL when they differ.
    style       TEXT,
    duration_s  REAL    NOT NULL,
    -- The 37 motion features at the clips' own tempo, little-endian f64.
    features    BLOB    NOT NULL,
    -- 1 when it is in the largest strongly connected component of the window graph, or of
    -- its style's windows.
    in_graph    INTEGER NOT NULL DEFAULT 0
);
CREATE INDEX windows_library ON windows(library_id);
