-- Progress as data (issue 21 item 5), as the SQLite migration of the same name: the stage a
-- running job is in, the step it has reached of how many and what it counts, and the hypervolume after an NSGA-II
-- generation. NULL where the job does not say (not running, or a kind without stages).
ALTER TABLE jobs ADD COLUMN progress_stage TEXT;
ALTER TABLE jobs ADD COLUMN progress_step BIGINT;
ALTER TABLE jobs ADD COLUMN progress_unit TEXT;
ALTER TABLE jobs ADD COLUMN progress_of BIGINT;
ALTER TABLE jobs ADD COLUMN progress_hypervolume DOUBLE PRECISION;
