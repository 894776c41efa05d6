-- herdlab schema, migration 7: what the experiment list shows, kept up to date as trials and
-- generations are committed, so that a listing never reads an experiment's trials.
--   stored_trials, success_sum, completed_trials: over the rows of `trials` (for an
--     evolution its post-evaluation trials), kept by the triggers below;
--   best_fitness: the lowest F of any candidate evaluated (an evolution's generations);
--   completion_median: the median completion time over the stored trials (never-completed
--     as +infinity; NULL when it falls among those), computed when the experiment ends;
--     completion_median_of: stored_trials when it was computed (NULL: not computed), so a
--     listing shows it only while it is current.
ALTER TABLE experiments ADD COLUMN stored_trials INTEGER NOT NULL DEFAULT 0;
ALTER TABLE experiments ADD COLUMN success_sum REAL NOT NULL DEFAULT 0;
ALTER TABLE experiments ADD COLUMN completed_trials INTEGER NOT NULL DEFAULT 0;
ALTER TABLE experiments ADD COLUMN best_fitness REAL;
ALTER TABLE experiments ADD COLUMN completion_median REAL;
ALTER TABLE experiments ADD COLUMN completion_median_of INTEGER;

UPDATE experiments SET
  stored_trials = (SELECT count(*) FROM trials t WHERE t.experiment_id = experiments.id),
  success_sum = coalesce((SELECT sum(success) FROM trials t WHERE t.experiment_id = experiments.id), 0),
  completed_trials = (SELECT count(completion_time) FROM trials t WHERE t.experiment_id = experiments.id),
  best_fitness = (SELECT min(best) FROM generations g WHERE g.experiment_id = experiments.id);

CREATE TRIGGER trials_added AFTER INSERT ON trials BEGIN
  UPDATE experiments SET stored_trials = stored_trials + 1, success_sum = success_sum + NEW.success,
    completed_trials = completed_trials + (NEW.completion_time IS NOT NULL)
  WHERE id = NEW.experiment_id;
END;
CREATE TRIGGER trials_removed AFTER DELETE ON trials BEGIN
  UPDATE experiments SET stored_trials = stored_trials - 1, success_sum = success_sum - OLD.success,
    completed_trials = completed_trials - (OLD.completion_time IS NOT NULL)
  WHERE id = OLD.experiment_id;
END;
CREATE TRIGGER generations_added AFTER INSERT ON generations BEGIN
  UPDATE experiments SET best_fitness = min(coalesce(best_fitness, NEW.best), NEW.best)
  WHERE id = NEW.experiment_id;
END;
