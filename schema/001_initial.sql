-- herdlab schema, migration 1. Applied in one transaction; PRAGMA user_version records it.

-- one row per submitted experiment
CREATE TABLE experiments (
  id            INTEGER PRIMARY KEY,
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
  error         TEXT
);
CREATE INDEX experiments_by_hash ON experiments (spec_hash);
CREATE INDEX experiments_by_status ON experiments (status);

-- one row per trial: a cell's trial, or for an evolution a post-evaluation trial (cell = run)
CREATE TABLE trials (
  experiment_id    INTEGER NOT NULL REFERENCES experiments (id) ON DELETE CASCADE,
  cell             INTEGER NOT NULL,
  trial            INTEGER NOT NULL,
  seed             TEXT NOT NULL,       -- 64-bit unsigned, in decimal
  success          REAL NOT NULL,
  completion_time  REAL,                -- NULL: never completed
  fitness          REAL NOT NULL,
  warning          TEXT,
  PRIMARY KEY (experiment_id, cell, trial)
) WITHOUT ROWID;

-- aggregates of a cell, written when its last trial is committed
CREATE TABLE cells (
  experiment_id      INTEGER NOT NULL REFERENCES experiments (id) ON DELETE CASCADE,
  cell               INTEGER NOT NULL,
  vars               TEXT NOT NULL,     -- JSON: controller, scenario, m, n_a, n_p and the kind's variables
  trials             INTEGER NOT NULL,
  mean_success       REAL NOT NULL,
  std_success        REAL NOT NULL,
  completed          INTEGER NOT NULL,
  completion_q1      REAL,
  completion_median  REAL,
  completion_q3      REAL,
  mean_fitness       REAL NOT NULL,
  PRIMARY KEY (experiment_id, cell)
) WITHOUT ROWID;

-- evolution: one row per run and generation, with the optimiser's state after it
CREATE TABLE generations (
  experiment_id  INTEGER NOT NULL REFERENCES experiments (id) ON DELETE CASCADE,
  run            INTEGER NOT NULL,
  generation     INTEGER NOT NULL,      -- 1 .. generations
  best           REAL NOT NULL,
  median         REAL NOT NULL,
  mean           REAL NOT NULL,
  sigma          REAL NOT NULL,
  best_so_far    TEXT NOT NULL,         -- JSON: 8 controller values
  best_so_far_fitness REAL NOT NULL,
  state          TEXT NOT NULL,         -- JSON: CMA-ES state
  PRIMARY KEY (experiment_id, run, generation)
) WITHOUT ROWID;

-- evolution: one row per finished run (its best and its post-evaluation)
CREATE TABLE runs (
  experiment_id  INTEGER NOT NULL REFERENCES experiments (id) ON DELETE CASCADE,
  run            INTEGER NOT NULL,
  outcome        TEXT NOT NULL,         -- JSON: generations, stop_reason, best, post_evaluation
  PRIMARY KEY (experiment_id, run)
) WITHOUT ROWID;

-- named controllers: the presets, stored ones, evolved ones
CREATE TABLE controllers (
  name           TEXT PRIMARY KEY,
  controller     TEXT NOT NULL,         -- JSON: 8 values
  source         TEXT NOT NULL CHECK (source IN ('preset', 'stored', 'evolved')),
  experiment_id  INTEGER REFERENCES experiments (id) ON DELETE SET NULL,
  description    TEXT,
  created_at     TEXT NOT NULL
);
