-- herdlab schema, migration 3: experiment ids are never reused. Without AUTOINCREMENT,
-- SQLite gives a new row max(id) + 1, so deleting the newest experiment handed its id to
-- the next one (old links, and "evolved-N" controllers' descriptions, then named another
-- experiment). The table is rebuilt with AUTOINCREMENT, every row keeping its id; SQLite
-- then remembers the largest id ever used (sqlite_sequence). Storage::migrate turns
-- foreign keys off around this (dropping the old table must not cascade to the trials).
CREATE TABLE experiments_new (
  id            INTEGER PRIMARY KEY AUTOINCREMENT,
  name          TEXT NOT NULL,
  kind          TEXT NOT NULL CHECK (kind IN ('evolution', 'generalization', 'ratio', 'speed', 'noise', 'evaluation', 'sweep')),
  spec          TEXT NOT NULL,          -- as submitted (JSON)
  resolved      TEXT NOT NULL,          -- every default filled in (JSON)
  spec_hash     TEXT NOT NULL,          -- identifies the resolved spec (herdlab run resumes by it)
  status        TEXT NOT NULL CHECK (status IN ('queued', 'running', 'done', 'failed', 'cancelled')),
  created_at    TEXT NOT NULL,          -- ISO 8601 UTC
  started_at    TEXT,
  finished_at   TEXT,
  trials_total  INTEGER NOT NULL,
  trials_done   INTEGER NOT NULL DEFAULT 0,
  estimate      TEXT,                   -- JSON: trials, simulated_seconds, wall_seconds, workers
  summary       TEXT,                   -- JSON: e.g. the final controller of an evolution
  error         TEXT,
  resumed_at    TEXT,                   -- migration 2
  resumed_done  INTEGER
);
INSERT INTO experiments_new (id, name, kind, spec, resolved, spec_hash, status, created_at, started_at, finished_at,
                             trials_total, trials_done, estimate, summary, error, resumed_at, resumed_done)
  SELECT id, name, kind, spec, resolved, spec_hash, status, created_at, started_at, finished_at,
         trials_total, trials_done, estimate, summary, error, resumed_at, resumed_done FROM experiments;
DROP TABLE experiments;
ALTER TABLE experiments_new RENAME TO experiments;
CREATE INDEX experiments_by_hash ON experiments (spec_hash);
CREATE INDEX experiments_by_status ON experiments (status);
