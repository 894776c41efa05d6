-- herdlab schema, migration 5: what experiments cost, to plan by.
-- wall_seconds: how long the experiment has run (the sum over every process that ran it,
-- up to its last commit), beside its estimate; NULL for experiments from before.
ALTER TABLE experiments ADD COLUMN wall_seconds REAL;
-- this machine's speed against the cost model's reference (jobs/running/cost_model.h), one row per
-- machine and executable: measured once, re-measured by herdlab calibrate
CREATE TABLE calibrations (
  machine      TEXT NOT NULL,
  binary       TEXT NOT NULL,
  measured_at  TEXT NOT NULL,           -- ISO 8601 UTC
  model        TEXT NOT NULL,           -- JSON: bodies, factors, two_worker_efficiency
  PRIMARY KEY (machine, binary)
) WITHOUT ROWID;
