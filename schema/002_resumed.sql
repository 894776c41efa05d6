-- herdlab schema, migration 2: when the current process took an experiment up, and how
-- many trials were committed then, so that the ETA after a restart counts only this
-- process's throughput (not the time the experiment lay stopped).
ALTER TABLE experiments ADD COLUMN resumed_at TEXT;
ALTER TABLE experiments ADD COLUMN resumed_done INTEGER;
