-- herdlab schema, migration 4: what produced each experiment (jobs/provenance.h). Rows
-- stored before have NULL in all four: unknown.
ALTER TABLE experiments ADD COLUMN herdlab_version TEXT;
ALTER TABLE experiments ADD COLUMN git_commit TEXT;
ALTER TABLE experiments ADD COLUMN box2d_version TEXT;
ALTER TABLE experiments ADD COLUMN compiler TEXT;
