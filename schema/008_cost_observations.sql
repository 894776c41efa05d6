-- herdlab schema, migration 8: what finished experiments cost on this machine, against the
-- cost model that estimated them (jobs/running/cost_model.h: CostCorrection). One row per
-- experiment a process finished: the thread CPU time its trials took in that process, and
-- what the model with the calibration of (machine, binary, calibrated_at) gave for the same
-- trials. The median ratio of the last few corrects the next estimates. No foreign key: an
-- observation says something of the machine, and outlives the experiment's deletion.
CREATE TABLE cost_observations (
  id             INTEGER PRIMARY KEY,
  experiment_id  INTEGER NOT NULL,
  machine        TEXT NOT NULL,
  binary         TEXT NOT NULL,
  calibrated_at  TEXT NOT NULL,           -- the calibration's measured_at
  observed_at    TEXT NOT NULL,           -- ISO 8601 UTC
  trials         INTEGER NOT NULL,        -- the trials measured
  cpu_seconds    REAL NOT NULL,           -- their thread CPU time here
  model_seconds  REAL NOT NULL            -- the calibrated model's CPU time for them
);
CREATE INDEX cost_observations_by_calibration ON cost_observations (machine, binary, calibrated_at, id);
