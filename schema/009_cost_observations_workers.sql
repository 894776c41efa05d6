-- herdlab schema, migration 9: the worker count of each cost observation (migration 8).
-- The calibration times its trials with both cores busy, so what a run on one worker
-- observes (the other core idle) corrects only estimates for one worker, and so on: the
-- correction reads the observations of as many workers. Rows from before have 0, which no
-- pool has, so they correct nothing.
ALTER TABLE cost_observations ADD COLUMN workers INTEGER NOT NULL DEFAULT 0;
DROP INDEX cost_observations_by_calibration;
CREATE INDEX cost_observations_by_calibration ON cost_observations (machine, binary, calibrated_at, workers, id);
