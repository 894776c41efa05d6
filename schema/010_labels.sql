-- herdlab schema, migration 10: what a researcher writes on an experiment
-- (PATCH /experiments/{id}): its tags, a JSON array of strings, and a free-text note. The
-- name could already be set at submission; now it can be changed too.
ALTER TABLE experiments ADD COLUMN tags TEXT NOT NULL DEFAULT '[]';
ALTER TABLE experiments ADD COLUMN notes TEXT NOT NULL DEFAULT '';
