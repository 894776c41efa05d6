-- herdlab schema, migration 6: the learning curve of an evolution (evaluate_every).
-- mean_values: the controller of the CMA-ES distribution mean after the generation
-- (JSON, eight values); NULL for generations from before.
-- mean_eval_*: every evaluate_every generations the mean is rated on evaluate_trials fresh
-- trials: how many, their mean F and their mean success; NULL for the other generations.
ALTER TABLE generations ADD COLUMN mean_values TEXT;
ALTER TABLE generations ADD COLUMN mean_eval_trials INTEGER;
ALTER TABLE generations ADD COLUMN mean_eval_fitness REAL;
ALTER TABLE generations ADD COLUMN mean_eval_success REAL;
