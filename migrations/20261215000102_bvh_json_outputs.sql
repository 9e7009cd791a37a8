-- `json` becomes the engine-ready JSON v2; the earlier JSON layout (BVH channels in
-- JSON) is now served as `bvh-json`. Every `json` output stored before this
-- migration has the earlier layout, so it is renamed. The new parent rows are made
-- first, so the chunks' foreign key holds at every step.
INSERT INTO job_outputs (job_id, name, media_type, size, chunks)
    SELECT job_id, 'bvh-json', media_type, size, chunks FROM job_outputs WHERE name = 'json';
UPDATE job_output_chunks SET name = 'bvh-json' WHERE name = 'json';
DELETE FROM job_outputs WHERE name = 'json';
