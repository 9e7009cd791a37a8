-- What a song's shorter last segment shows of a window: the 37 features of its first
-- 1 .. units − 1 units, little-endian f64, one after another (docs/matching.md, "The last
-- segment"). Libraries stored before it are re-analysed (graph_format 3).
ALTER TABLE windows ADD COLUMN prefix_features BLOB NOT NULL DEFAULT x'';
